//! The observer layer alone under an EU-FDI observer-layer attack: the
//! resilient observer (Section III) keeps the containment error ξ bounded while the
//! standard one (eq. 31) lets it grow without bound.
//!
//! Set-up: 3 followers, 2 leaders with the paper's exosystem S = [[0,−2],[1,0]]
//! (exact closed-form leader states), a structurally balanced signed digraph
//! with bipartition {1, 2} / {3}:
//! edges 1 → 2 (+1), 2 → 3 (−1), 3 → 1 (−1); pins 4 → 1 (+1), 5 → 3 (+1)
//! (paper's 1-based labels). Attack on follower 1's observer from t = 8 s:
//! γᴼᴸ₁ = [−3.2e^{0.23t}, 2.1e^{0.45t}] (paper's follower-1 values), q = 1.
//! Fixed-step RK4, dt = 1e-4 s (written here), horizon 20 s.

use nalgebra::DMatrix;
use paboc_graph::SignedDigraph;
use paboc_observer::{
    DistributedObserver, FollowerMask, LeaderMask, NoMask, ResilientObserver, StandardObserver,
    containment_error, mask_all,
};

const N: usize = 3;
const M: usize = 2;
const L: usize = 2;
const ONSET: f64 = 8.0;

fn graph() -> SignedDigraph {
    SignedDigraph::builder(N, M)
        .edge(0, 1, 1.0)
        .edge(1, 2, -1.0)
        .edge(2, 0, -1.0)
        .pin(0, 0, 1.0)
        .pin(1, 2, 1.0)
        .build()
        .unwrap()
}

fn s_matrix() -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0])
}

/// Closed form of ẋ = Sx, S = [[0,−2],[1,0]], ω = √2.
fn leaders(t: f64, out: &mut [f64]) {
    let x0 = [[1.0, 0.0], [0.0, 1.2]];
    let w = 2.0_f64.sqrt();
    let (c, s) = ((w * t).cos(), (w * t).sin());
    for r in 0..M {
        out[r * L] = x0[r][0] * c - w * x0[r][1] * s;
        out[r * L + 1] = x0[r][1] * c + x0[r][0] * s / w;
    }
}

fn attack(i: usize, t: f64, out: &mut [f64; L]) {
    *out = [0.0; L];
    if i == 0 && t >= ONSET {
        *out = [-3.2 * (0.23 * t).exp(), 2.1 * (0.45 * t).exp()];
    }
}

#[derive(Debug)]
struct Summary {
    /// max ‖ξ‖ (true, unmasked) over [7, 8).
    pre: f64,
    /// max ‖ξ‖ over [8, 20].
    post: f64,
    /// max ‖ξ‖ over [18, 20].
    tail: f64,
    /// ‖ξ(12)‖.
    at12: f64,
    /// ‖ξ(20)‖.
    end: f64,
    /// max_i ϑᵢ(20).
    theta_end: f64,
    /// RK4 steps taken.
    steps: usize,
}

const T_END: f64 = 20.0;

/// RK4 step: 1e-4 s, shrunk so that the stiff coupling stays inside RK4's
/// real stability interval [−2.78, 0]: the Jacobian of the coupling is
/// −diag(gᵢ)(ΣΦ ⊗ I) with gᵢ = exp(ϑᵢ) (resilient) or ϑᵢ (standard), and by
/// Gershgorin |λ(ΣΦ)| ≤ 2·max degree = 4 here, so dt·4·max gᵢ ≤ 1.
fn step_size(gain: fn(f64) -> f64, theta: &[f64]) -> f64 {
    let max_theta = theta.iter().copied().fold(0.0, f64::max);
    (1.0 / (4.0 * gain(max_theta))).min(1e-4)
}

/// State y = [ζ (N·L), ϑ (N)].
fn rhs<O: DistributedObserver>(
    obs: &O,
    g: &SignedDigraph,
    masks: Option<&(FollowerMask, LeaderMask)>,
    t: f64,
    y: &[f64],
    dy: &mut [f64],
) {
    let (zeta, theta) = y.split_at(N * L);
    let (dzeta, dtheta) = dy.split_at_mut(N * L);
    let mut xl = [0.0; M * L];
    leaders(t, &mut xl);
    let (mut fs, mut ls) = ([0.0; N * L], [0.0; M * L]);
    if let Some((hf, hl)) = masks {
        mask_all(hf, t, zeta, theta, &mut fs).unwrap();
        mask_all(hl, t, &xl, &[], &mut ls).unwrap();
    } else {
        mask_all(&NoMask::new(L), t, zeta, &[], &mut fs).unwrap();
        ls = xl;
    }
    for i in 0..N {
        let mut xi = [0.0; L];
        containment_error(g, i, &zeta[i * L..(i + 1) * L], &fs, &ls, &mut xi).unwrap();
        let mut a = [0.0; L];
        attack(i, t, &mut a);
        dtheta[i] = obs
            .derivative(
                &zeta[i * L..(i + 1) * L],
                theta[i],
                &xi,
                &a,
                &mut dzeta[i * L..(i + 1) * L],
            )
            .unwrap_or_else(|e| panic!("t = {t}: {e}"));
    }
}

/// ‖ξ‖ over all followers with the true (unmasked) data.
fn true_xi_norm(g: &SignedDigraph, t: f64, y: &[f64]) -> f64 {
    let mut xl = [0.0; M * L];
    leaders(t, &mut xl);
    let zeta = &y[..N * L];
    let mut acc = 0.0;
    for i in 0..N {
        let mut xi = [0.0; L];
        containment_error(g, i, &zeta[i * L..(i + 1) * L], zeta, &xl, &mut xi).unwrap();
        acc += xi.iter().map(|v| v * v).sum::<f64>();
    }
    acc.sqrt()
}

/// The resilient (gain exp ϑ) and the standard (gain ϑ) observer, q = 1, on the
/// same attacked network.
fn simulate_both(masked: bool) -> (Summary, Summary) {
    let res = simulate(
        &ResilientObserver::new(s_matrix(), 1.0).unwrap(),
        masked,
        f64::exp,
    );
    let std = simulate(
        &StandardObserver::new(s_matrix(), 1.0).unwrap(),
        masked,
        |th| th,
    );
    (res, std)
}

fn simulate<O: DistributedObserver>(obs: &O, masked: bool, gain: fn(f64) -> f64) -> Summary {
    let g = graph();
    // The paper's masks (paper.md tuning).
    let masks = (
        FollowerMask::new(0.5, 0.3, vec![-1.0, 1.0]).unwrap(),
        LeaderMask::new(0.5, 0.3, 0.3, vec![1.0, -1.0]).unwrap(),
    );
    let masks = masked.then_some(&masks);
    let dim = N * L + N;
    let mut y = vec![0.0; dim];
    let (mut k1, mut k2, mut k3, mut k4, mut tmp) = (
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
        vec![0.0; dim],
    );
    let mut s = Summary {
        pre: 0.0,
        post: 0.0,
        tail: 0.0,
        at12: 0.0,
        end: 0.0,
        theta_end: 0.0,
        steps: 0,
    };
    let mut t = 0.0;
    let mut seen12 = false;
    while t < T_END {
        let e = true_xi_norm(&g, t, &y);
        if (7.0..ONSET).contains(&t) {
            s.pre = s.pre.max(e);
        }
        if t >= ONSET {
            s.post = s.post.max(e);
        }
        if t >= 18.0 {
            s.tail = s.tail.max(e);
        }
        if t >= 12.0 && !seen12 {
            s.at12 = e;
            seen12 = true;
        }
        let dt = step_size(gain, &y[N * L..])
            .min(T_END - t)
            .min(if t < ONSET { ONSET - t } else { f64::INFINITY });
        rhs(obs, &g, masks, t, &y, &mut k1);
        for a in 0..dim {
            tmp[a] = y[a] + 0.5 * dt * k1[a];
        }
        rhs(obs, &g, masks, t + 0.5 * dt, &tmp, &mut k2);
        for a in 0..dim {
            tmp[a] = y[a] + 0.5 * dt * k2[a];
        }
        rhs(obs, &g, masks, t + 0.5 * dt, &tmp, &mut k3);
        for a in 0..dim {
            tmp[a] = y[a] + dt * k3[a];
        }
        rhs(obs, &g, masks, t + dt, &tmp, &mut k4);
        for a in 0..dim {
            y[a] += dt / 6.0 * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a]);
        }
        t += dt;
        s.steps += 1;
        assert!(s.steps < 2_000_000, "too many steps");
    }
    s.end = true_xi_norm(&g, 20.0, &y);
    s.post = s.post.max(s.end);
    s.tail = s.tail.max(s.end);
    s.theta_end = y[N * L..].iter().copied().fold(f64::MIN, f64::max);
    s
}

/// Measured (RK4 as above): unmasked ‖ξ‖ max 9.28 in the onset transient
/// (γᴼᴸ₁ jumps from 0 to ‖[−3.2e^{1.84}, 2.1e^{3.6}]‖ ≈ 78 at t = 8), then
/// ‖ξ(12)‖ = 0.722, ‖ξ(20)‖ = 0.709, max over [18, 20] 0.710, ϑ₁(20) = 10.14
/// (exp(ϑ₁) grows like the attack, e^{0.45t}, and ξ₁ settles where
/// q‖ξ₁‖² ≈ 0.45). Masked: transient max 6.39, ‖ξ(12)‖ = 0.640,
/// ‖ξ(20)‖ = 0.620.
fn check_resilient_bounded(s: &Summary) {
    assert!(s.post < 15.0, "resilient: max ‖ξ‖ after onset {}", s.post);
    assert!(
        s.tail < 1.0,
        "resilient: max ‖ξ‖ over [18, 20] = {}",
        s.tail
    );
    assert!(
        s.end < 1.1 * s.at12,
        "resilient: ‖ξ‖ grows from {} (t = 12) to {} (t = 20)",
        s.at12,
        s.end
    );
}

/// Measured: unmasked ‖ξ(12)‖ = 5.37, ‖ξ(20)‖ = 17.3 (growth rate
/// ln(17.3/5.37)/8 ≈ 0.146 /s; the heuristic balance ϑ ~ e^{0.3t},
/// ξ ~ e^{0.15t} predicts 0.15), ϑ₁(20) ≈ 988; masked the same to 3 digits.
fn check_standard_diverges(s: &Summary) {
    let rate = (s.end / s.at12).ln() / 8.0;
    assert!(s.end > 10.0, "standard: ‖ξ(20)‖ = {}", s.end);
    assert!(
        rate > 0.1,
        "standard: ‖ξ‖ growth rate over [12, 20] = {rate} /s"
    );
}

#[test]
fn resilient_bounded_standard_diverges_unmasked() {
    let (res, std) = simulate_both(false);
    eprintln!("unmasked resilient: {res:?}\nunmasked standard:  {std:?}");
    // Attack-free phase, max ‖ξ‖ over [7, 8): measured 8.6e-3 (resilient) and
    // 0.124 (standard, still converging: its gain ϑ stays near 1.5).
    assert!(
        res.pre < 0.02 && std.pre < 0.25,
        "pre-attack ‖ξ‖: {} / {}",
        res.pre,
        std.pre
    );
    check_resilient_bounded(&res);
    check_standard_diverges(&std);
}

#[test]
fn resilient_bounded_standard_diverges_masked() {
    let (res, std) = simulate_both(true);
    eprintln!("masked resilient: {res:?}\nmasked standard:  {std:?}");
    check_resilient_bounded(&res);
    check_standard_diverges(&std);
}
