//! The text reports on stdout: a run's summary, a design's matrices and the
//! assumption report of `paboc check`.

use paboc_sim::check::AssumptionReport;
use paboc_sim::run::RunResult;
use paboc_sim::scenario::Scenario;

pub(crate) fn print_summary(r: &RunResult) {
    let s = &r.summary;
    outln!(
        "{} protocol: {} at t = {:.3} s ({} steps, {} rejected, {} RHS evaluations, {:.3} s wall, {:.4} s of it integration)",
        s.protocol_name(),
        s.status.describe(),
        s.t_reached,
        s.integrator.stats.steps,
        s.integrator.stats.rejected,
        s.integrator.stats.rhs_evals,
        s.wall_time_s,
        s.wall_integration_s
    );
    for p in &s.phases {
        let fmt = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |x| format!("{x:.4e}"));
        outln!(
            "  [{:>5.2}, {:>5.2}] s: max dist to hull {}, max ‖e^s_y‖ {}",
            p.t0,
            p.t1,
            fmt(p.max_dist),
            fmt(p.max_esy_norm)
        );
    }
}

pub(crate) fn print_matrix(name: &str, m: &nalgebra::DMatrix<f64>) {
    let rows: Vec<String> = (0..m.nrows())
        .map(|i| {
            format!(
                "[{}]",
                (0..m.ncols())
                    .map(|j| format!("{:8.4}", m[(i, j)]))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    outln!("{name} = [{}]", rows.join(", "));
}

pub(crate) fn print_report(s: &Scenario, r: &AssumptionReport) {
    outln!(
        "scenario {} ({}): N = {} followers, M = {} leaders",
        s.name,
        s.file,
        r.n_followers,
        r.n_leaders
    );
    for item in &r.items {
        let who = item
            .agent
            .map_or_else(String::new, |a| format!(" [follower {a}]"));
        outln!(
            "  [{}] {}{}: {}",
            if item.holds { " ok " } else { "FAIL" },
            item.name,
            who,
            item.detail
        );
    }
    // Per leader: (label, Φ̄_r nonsingular, followers not reachable from r, 0-based).
    let per_leader: Vec<(usize, bool, &[usize])> = match (&r.m_matrix, &r.m_matrix_certificate) {
        (Some(m), _) => m
            .leaders
            .iter()
            .map(|l| (l.label, l.abs_nonsingular(), &l.unreachable_from_leader[..]))
            .collect(),
        (None, Some(c)) => c
            .leaders
            .iter()
            .map(|l| {
                let certified = l.certificate.as_ref().is_some_and(|x| x.certifies());
                (l.label, certified, &l.unreachable_from_leader[..])
            })
            .collect(),
        (None, None) => Vec::new(),
    };
    if !per_leader.is_empty() {
        outln!("  Lemma 2, per leader (Φ̄_r = L̄/M + Ḡ_r):");
    }
    for (label, nonsingular, unreachable) in per_leader {
        let unreachable: Vec<usize> = unreachable.iter().map(|i| i + 1).collect();
        outln!(
            "    leader {}: Φ̄ {} {}",
            label,
            if nonsingular {
                "nonsingular"
            } else {
                "singular"
            },
            if unreachable.is_empty() {
                String::new()
            } else {
                format!("(followers {unreachable:?} not reachable from leader {label} alone)")
            }
        );
    }
    if let (Some(w), Some(coef)) = (&r.containment_weights, &r.hull_coefficients) {
        let n = r.n_followers;
        let labels: Vec<String> = (0..r.n_leaders)
            .map(|k| format!("{:>9}", format!("y_{}", n + k + 1)))
            .collect();
        outln!("  Lemma 4, corrected: y*_i = Σ_r W_ir y_r, W =");
        outln!("             {}", labels.join(" "));
        for (i, row) in w.iter().enumerate() {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:9.4}")).collect();
            let sum: f64 = row.iter().map(|v| v.abs()).sum();
            outln!(
                "    follower {}: {}   Σ|W| = {sum:.4}",
                i + 1,
                cells.join(" ")
            );
        }
        outln!("  hull coefficients (a_r of y_r, b_r of −y_r; each row ≥ 0, sums to 1):");
        for (i, (a, b)) in coef.iter().enumerate() {
            let fa: Vec<String> = a.iter().map(|v| format!("{v:.4}")).collect();
            let fb: Vec<String> = b.iter().map(|v| format!("{v:.4}")).collect();
            outln!(
                "    follower {}: a = [{}], b = [{}]",
                i + 1,
                fa.join(", "),
                fb.join(", ")
            );
        }
    }
    match &r.precision_horizon {
        Some(h) => outln!(
            "  precision horizon: t ≈ {:.1} s (follower {} {} attack: ε·{} passes {} of the hull radius {})",
            h.t,
            h.follower,
            h.layer,
            paboc_sim::check::sci(h.attack_bound),
            paboc_sim::check::sci(paboc_sim::precision::PRECISION_THRESHOLD),
            paboc_sim::check::sci(h.hull_radius)
        ),
        None => outln!("  precision horizon: none within 10·t_end"),
    }
    for w in &r.warnings {
        let who = w
            .agent
            .map_or_else(String::new, |a| format!(" [follower {a}]"));
        outln!("  [WARN] {}{who}: {}", w.assumption, w.message);
    }
    outln!(
        "{}",
        if r.holds() {
            "all checks hold"
        } else {
            "some checks FAILED"
        }
    );
}
