//! Times the sparse Lemma 4 (W) and Lemma 2 certificate on a random balanced
//! graph (mean in-degree about 3): `cargo run --release -p paboc-graph
//! --example sparse_scale -- 10000`. A measurement, not a test.

use paboc_graph::SignedDigraph;
use std::time::Instant;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10_000);
    let m = 5;
    let mut s = 0x1234_5678_u64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let side: Vec<f64> = (0..n)
        .map(|_| if next() % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let mut b = SignedDigraph::builder(n, m);
    let mut seen = std::collections::HashSet::new();
    for i in 1..n {
        let j = (next() % i as u64) as usize;
        seen.insert((j, i));
        b = b.edge(j, i, side[i] * side[j]);
        for _ in 0..2 {
            let k = (next() % n as u64) as usize;
            if k != i && seen.insert((k, i)) {
                b = b.edge(k, i, side[i] * side[k] * 0.5);
            }
        }
    }
    let mut pins = std::collections::HashSet::new();
    for r in 0..m {
        pins.insert((r, 0));
        b = b.pin(r, 0, side[0]);
        for _ in 0..10 {
            let i = (next() % n as u64) as usize;
            if pins.insert((r, i)) {
                b = b.pin(r, i, side[i]);
            }
        }
    }
    let g = b.build().expect("graph");
    let t = Instant::now();
    let cw = g.containment_weights().expect("W");
    let t_w = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let cert = g.m_matrix_certificate();
    let t_c = t.elapsed().as_secs_f64();
    println!(
        "N = {n}: W ({n}x{m}) in {t_w:.3} s (residual {:.2e}, max row sum {:.6}); Lemma 2 certificate in {t_c:.3} s (holds: {})",
        cw.residual(),
        cw.row_abs_sums().iter().copied().fold(0.0, f64::max),
        cert.holds()
    );
}
