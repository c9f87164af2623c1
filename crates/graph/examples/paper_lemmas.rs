//! Prints the numbers behind docs/lemmas.md: the printed Lemmas 2 and 4 on the
//! paper's graph (scenarios/paper.toml), and the corrected statements.
//!
//! Run with `cargo run -p paboc-graph --example paper_lemmas`.

use paboc_graph::{GraphError, SignedDigraph};

fn main() -> Result<(), GraphError> {
    // Followers 1..6 = indices 0..5; leaders 7, 8, 9 = indices 0, 1, 2.
    let g = SignedDigraph::builder(6, 3)
        .edge(0, 1, 1.0)
        .edge(1, 2, -1.0)
        .edge(2, 3, 1.0)
        .edge(1, 4, 1.0)
        .edge(4, 5, -1.0)
        .edge(5, 0, -1.0)
        .edge(5, 3, 1.0)
        .pin(0, 0, 1.0)
        .pin(0, 4, 1.0)
        .pin(1, 2, -1.0)
        .pin(2, 5, -1.0)
        .pin(2, 1, 1.0)
        .build()?;
    println!("balance: {}", g.structural_balance());
    if let Some(b) = g.structural_balance().bipartition() {
        for a in b.pinning_agreement(&g) {
            println!(
                "leader {} pinning agrees with bipartition: {}",
                g.leader_label(a.leader),
                a.agrees
            );
        }
    }
    println!("reachability: {}", g.reachability());
    let rep = g.m_matrix_report();
    for l in &rep.leaders {
        println!("--- leader {} ---", l.label);
        println!("Phi^{} (signed) = {:.4}", l.label, g.phi(l.leader));
        let s = &l.phi.signed;
        println!(
            "  signed: Z-pattern {}, max off-diagonal {:?}, min Re eig {:?}, sv ratio {:?}, nonsingular {}, min inverse entry {:?}",
            s.z_pattern,
            s.max_off_diagonal,
            s.min_real_eigenvalue,
            s.singular_value_ratio,
            s.nonsingular,
            s.min_inverse_entry
        );
        let a = &l.phi.abs;
        println!(
            "  abs: Z-pattern {}, min Re eig {:?}, sv ratio {:?}, nonsingular {}, unreachable from leader {:?}, agrees {}",
            a.z_pattern,
            a.min_real_eigenvalue,
            a.singular_value_ratio,
            a.nonsingular,
            l.unreachable_from_leader
                .iter()
                .map(|i| i + 1)
                .collect::<Vec<_>>(),
            l.nonsingularity_agrees
        );
        println!(
            "  gauge similar {:?}, spectrum distance {:?} (tol {:e})",
            l.phi.gauge_similar, l.phi.spectrum_distance, l.phi.spectrum_tolerance
        );
        println!("  eigenvalues {:?}", s.eigenvalues);
    }
    println!("--- sums ---");
    println!("sum Phi (signed) = {:.4}", g.phi_sum());
    let inv = g.phi_sum().try_inverse().expect("nonsingular");
    println!("(sum Phi)^-1 = {:.6}", inv);
    println!(
        "(sum Phi_abs)^-1 = {:.6}",
        g.phi_abs_sum().try_inverse().expect("nonsingular")
    );
    println!(
        "signed sum: min inverse entry {:?}; abs sum: M-matrix {}, min inverse entry {:?}, min Re eig {:?}",
        rep.sum.signed.min_inverse_entry,
        rep.sum.abs.is_nonsingular_m_matrix(),
        rep.sum.abs.min_inverse_entry,
        rep.sum.abs.min_real_eigenvalue
    );
    println!("spectrum distance {:?}", rep.sum.spectrum_distance);
    println!("sum eigenvalues {:?}", rep.sum.abs.eigenvalues);
    println!(
        "corrected Lemma 2 holds: {}; printed Lemma 2 holds: {}",
        rep.holds(),
        rep.printed_lemma_2_holds()
    );
    let cw = g.containment_weights()?;
    println!("W = {:.6}", cw.w());
    println!("row sums |W|: {:?}", cw.row_abs_sums());
    println!("printed weights of y_r: {:.6}", cw.printed_positive());
    println!("printed weights of -y_r: {:.6}", cw.printed_negative());
    println!("printed row sums: {:?}", cw.printed_row_sums());
    println!("printed Lemma 4 holds: {}", cw.printed_lemma_4_holds());
    println!(
        "residual {:e} (tol {:e}), condition bound {}, bound tol {:e}",
        cw.residual(),
        cw.residual_tolerance(),
        cw.condition_bound(),
        cw.bound_tolerance()
    );
    for c in cw.coefficients() {
        println!(
            "follower {}: a = {:?}, b = {:?}, slack {:e}",
            c.follower + 1,
            c.a,
            c.b,
            c.slack
        );
    }
    Ok(())
}
