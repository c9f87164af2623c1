//! The assumption report of a scenario (what `paboc check` prints).
//!
//! Graph part (the paper's Section II): structural balance (Definition 1,
//! Lemma 1) with the bipartition or a negative semicycle (edge directions ignored) as witness; leader
//! reachability (Assumption 1) with the unreachable followers; the corrected
//! Lemma 2 (ΣΦ̄ a nonsingular M-matrix with non-negative inverse, each Φ̄_r's
//! nonsingularity); the corrected Lemma 4 (containment weights W).
//!
//! Regulator part: Assumption 2 (the eigenvalues of S lie on the imaginary
//! axis and are distinct, so the leaders' trajectories stay bounded and do
//! not vanish), Assumption 4 (stabilisability of (Aᵢ, Bᵢ), detectability of
//! (Aᵢ, Cᵢ)) and Assumption 5 (the rank condition of the regulator equations
//! at every eigenvalue of S), each per follower with the witness; then the
//! design itself (regulator equations, Riccati equation, gains, Pᵢ ≻ 0 as the
//! compensator needs) and, up to [`NUMERIC_CHECK_MAX`] followers, the closed
//! loop of both protocols, so that whatever `run` would reject before
//! integrating is rejected here first, with the file location of the matrix.
//! Near violations (a transmission zero close to an eigenvalue of S) are
//! returned as [`AssumptionReport::warnings`].

use std::collections::HashMap;

use nalgebra::DMatrix;
use paboc_graph::{
    ContainmentWeights, MMatrixCertificate, MMatrixReport, Reachability, StructuralBalance,
};
use paboc_regulator::{
    FollowerDesign, RegulatorError, check_detectable, check_rank_condition, check_stabilizable,
    design_follower,
};
use serde::Serialize;

use crate::scenario::{FollowerSpec, Protocol, Scenario};

/// Result of one check: holds, or a message with the witness.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CheckItem {
    /// The assumption or lemma, e.g. "Assumption 4 (stabilizable)".
    pub name: String,
    /// Which agent it concerns (1-based label), if any.
    pub agent: Option<usize>,
    /// Whether it holds.
    pub holds: bool,
    /// What was found (the witness on failure).
    pub detail: String,
}

/// An assumption that holds but nearly fails.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportWarning {
    /// The assumption, e.g. "Assumption 5".
    pub assumption: String,
    /// Which agent it concerns (1-based label).
    pub agent: Option<usize>,
    /// What was found (numbers in compact scientific form).
    pub message: String,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct AssumptionReport {
    /// N.
    pub n_followers: usize,
    /// M.
    pub n_leaders: usize,
    /// Definition 1: the bipartition (two label lists) when balanced.
    pub bipartition: Option<[Vec<usize>; 2]>,
    /// Definition 1: the negative semicycle (edge directions ignored; edges as (from, to, weight), 1-based) when unbalanced.
    pub imbalance_witness: Option<Vec<(usize, usize, f64)>>,
    /// Assumption 1: followers with no path from a leader (1-based).
    pub unreachable: Vec<usize>,
    /// The corrected Lemma 2's dense checks (spectra, SVD, inverse), for
    /// N ≤ [`SPECTRAL_CHECK_MAX`].
    pub m_matrix: Option<MMatrixReport>,
    /// The corrected Lemma 2's sparse-LU certificate, for
    /// [`SPECTRAL_CHECK_MAX`] < N ≤ [`NUMERIC_CHECK_MAX`].
    pub m_matrix_certificate: Option<MMatrixCertificate>,
    /// Lemma 4: W (N × M), rows as arrays, when ΣΦʳ is nonsingular.
    pub containment_weights: Option<Vec<Vec<f64>>>,
    /// Lemma 4: per follower, coefficients (a_r of y_r, b_r of −y_r).
    pub hull_coefficients: Option<Vec<(Vec<f64>, Vec<f64>)>>,
    /// Every check, in order.
    pub items: Vec<CheckItem>,
    /// Near violations (the checks hold).
    pub warnings: Vec<ReportWarning>,
    /// When the attacks pass f64's reach ([`crate::precision`]), within
    /// 10·t_end; a warning too when it falls inside the run.
    pub precision_horizon: Option<crate::precision::PrecisionHorizon>,
}

impl AssumptionReport {
    /// Whether every check holds.
    #[must_use]
    pub fn holds(&self) -> bool {
        self.items.iter().all(|c| c.holds)
    }
}

/// Followers up to which `paboc check` runs the dense analyses of Lemma 2
/// (eigenvalues, singular values and inverse of each Φ̄_r, Φʳ and their sums:
/// O(N²) memory, O(M·N³) time; in a release build 1.6 s at N = 400, 15 s at N = 1000). Above
/// it, up to [`NUMERIC_CHECK_MAX`], Lemma 2 is certified by sparse LU
/// ([`paboc_graph::SignedDigraph::m_matrix_certificate`]).
pub const SPECTRAL_CHECK_MAX: usize = 200;

/// Followers up to which `paboc check` decides Lemmas 2 and 4 numerically
/// (W computed) and builds the closed loop of both protocols. Above it both
/// lemmas are decided from Assumption 1 by theorem (see [`graph_report`]).
pub const NUMERIC_CHECK_MAX: usize = 2000;

/// "holds" / "fails (see Assumption 1)": a verdict decided by theorem from
/// the reachability check.
fn by_reach(reach: &Reachability) -> &'static str {
    if reach.holds() {
        "holds"
    } else {
        "fails (see Assumption 1)"
    }
}

/// Builds the graph part of the report. Lemma 2 (corrected) is checked densely
/// up to [`SPECTRAL_CHECK_MAX`] followers and by sparse-LU certificate up to
/// [`NUMERIC_CHECK_MAX`]; Lemma 4's W is computed up to [`NUMERIC_CHECK_MAX`].
/// Above it both are decided by theorem from the reachability check (their
/// report fields are `None`).
#[must_use]
pub fn graph_report(scenario: &Scenario) -> AssumptionReport {
    let g = &scenario.graph;
    let mut items = Vec::new();
    let balance = g.structural_balance();
    let (bipartition, imbalance_witness) = match &balance {
        StructuralBalance::Balanced(b) => {
            items.push(CheckItem {
                name: "Definition 1 (structural balance)".into(),
                agent: None,
                holds: true,
                detail: format!("balanced, bipartition {b}"),
            });
            (Some([b.positive_side(), b.negative_side()]), None)
        }
        StructuralBalance::Unbalanced(w) => {
            items.push(CheckItem {
                name: "Definition 1 (structural balance)".into(),
                agent: None,
                holds: false,
                detail: format!("not balanced: {w}"),
            });
            (
                None,
                Some(
                    w.edges
                        .iter()
                        .map(|e| (e.from + 1, e.to + 1, e.weight))
                        .collect(),
                ),
            )
        }
    };
    let reach: Reachability = g.reachability();
    items.push(CheckItem {
        name: "Assumption 1 (every follower reachable from a leader)".into(),
        agent: None,
        holds: reach.holds(),
        detail: if reach.holds() {
            "every follower has a directed path from a leader".into()
        } else {
            format!(
                "no directed path from any leader to followers {:?}",
                reach.unreachable_labels()
            )
        },
    });
    let n = g.n_followers();
    let (mut m_matrix, mut m_matrix_certificate) = (None, None);
    // (holds, detail) of the corrected Lemma 2 in each regime; a failure lists its reasons.
    let from_failures = |fails: Vec<String>, holds: String| {
        if fails.is_empty() {
            (true, holds)
        } else {
            (false, fails.join("; "))
        }
    };
    let (holds, detail) = if n <= SPECTRAL_CHECK_MAX {
        let rep = g.m_matrix_report();
        let verdict = from_failures(rep.failures(), "holds".into());
        m_matrix = Some(rep);
        verdict
    } else if n <= NUMERIC_CHECK_MAX {
        let cert = g.m_matrix_certificate();
        let verdict = from_failures(
            cert.failures(),
            format!(
                "holds, certified by sparse LU for N > {SPECTRAL_CHECK_MAX}: x = (ΣΦ̄)⁻¹·1 has \
                 min xᵢ = {} > 0 and ‖ΣΦ̄x − 1‖_∞ = {} ≤ 1/2 (no dense spectra)",
                sci(cert.sum.min_x.unwrap_or(f64::NAN)),
                sci(cert.sum.residual.unwrap_or(f64::NAN))
            ),
        );
        m_matrix_certificate = Some(cert);
        verdict
    } else {
        // The numerical analyses are skipped: decided by theorem from the
        // combinatorial check above instead.
        (
            reach.holds(),
            format!(
                "{}, decided combinatorially for N > {NUMERIC_CHECK_MAX}: ΣΦ̄ is a Z-matrix \
                 with non-negative row sums (Σ_r |g_ir|), a nonsingular M-matrix iff every \
                 follower is reachable from a pinned follower, i.e. Assumption 1 (weakly \
                 chained diagonal dominance); the per-leader analysis is skipped",
                by_reach(&reach)
            ),
        )
    };
    items.push(CheckItem {
        name: "Lemma 2, corrected (ΣΦ̄ = L̄ + ΣḠ_r nonsingular M-matrix, (ΣΦ̄)⁻¹ ≥ 0)".into(),
        agent: None,
        holds,
        detail,
    });
    let weights_result = if n <= NUMERIC_CHECK_MAX {
        // Dense LU up to paboc_graph::SPARSE_LEMMA_MIN followers, sparse LU above.
        let weights_result = g.containment_weights();
        match &weights_result {
            Ok(cw) => items.push(CheckItem {
                name: "Lemma 4, corrected (Σ_r |W_ir| ≤ 1: y* in the hull of ±y_r)".into(),
                agent: None,
                holds: cw.bound_holds(),
                detail: format!(
                    "max row sum Σ_r |W_ir| = {:.6}",
                    cw.row_abs_sums().iter().copied().fold(0.0, f64::max)
                ),
            }),
            Err(e) => items.push(CheckItem {
                name: "Lemma 4, corrected (containment weights)".into(),
                agent: None,
                holds: false,
                detail: format!("no containment equilibrium: {e}"),
            }),
        }
        weights_result.ok()
    } else {
        items.push(CheckItem {
            name: "Lemma 4, corrected (Σ_r |W_ir| ≤ 1: y* in the hull of ±y_r)".into(),
            agent: None,
            holds: reach.holds(),
            detail: format!(
                "{}, by theorem for N > {NUMERIC_CHECK_MAX}: |(ΣΦʳ)⁻¹| ≤ (ΣΦ̄)⁻¹ (Ostrowski) \
                 once ΣΦ̄ is a nonsingular M-matrix; W itself is not computed",
                by_reach(&reach)
            ),
        });
        None
    };
    // The margin argument uses the signature similarity A ~ Ā: only on a
    // balanced graph.
    if let (Some(mask), StructuralBalance::Balanced(_)) = (&scenario.follower_mask, &balance) {
        items.push(follower_mask_margin(g, mask.phi, mask.sigma));
    }
    let weights: Option<ContainmentWeights> = weights_result;
    let rows = |w: &DMatrix<f64>| {
        (0..w.nrows())
            .map(|i| w.row(i).iter().copied().collect())
            .collect()
    };
    AssumptionReport {
        n_followers: g.n_followers(),
        n_leaders: g.n_leaders(),
        bipartition,
        imbalance_witness,
        unreachable: reach.unreachable_labels(),
        m_matrix,
        m_matrix_certificate,
        containment_weights: weights.as_ref().map(|cw| rows(cw.w())),
        hull_coefficients: weights.as_ref().map(|cw| {
            cw.coefficients()
                .iter()
                .map(|c| (c.a.clone(), c.b.clone()))
                .collect()
        }),
        items,
        warnings: Vec::new(),
        precision_horizon: None,
    }
}

/// The follower mask's scaling against the observer's gain margin
/// (docs/masks.md, "Follower mask and observer stability"): the masked
/// observer's coupling D̄ + ΣḠ_r − c(t)·A, c(t) = 1 + φe^{−σt}, is a nonsingular
/// M-matrix from t = 0 on iff 1 + φ < c* = 1/ρ((D̄ + ΣḠ)⁻¹Ā)
/// ([`paboc_graph::GainMargin`], bracket to relative width 1e-9). Not a
/// condition the paper states: on graphs with few pinned followers c* can be
/// below 1 + φ, and the exp(ϑ) observer then blows up in finite time before
/// the mask has decayed.
#[must_use]
pub fn follower_mask_margin(g: &paboc_graph::SignedDigraph, phi: f64, sigma: f64) -> CheckItem {
    let name = "Follower mask within the observer's gain margin (1 + φᶠ < c* = 1/ρ((D̄ + ΣḠ)⁻¹Ā))"
        .to_owned();
    let m = g.gain_margin(1e-9, 100_000);
    let c0 = 1.0 + phi;
    let bracket = if m.upper.is_infinite() && m.lower.is_infinite() {
        "c* = ∞ (the follower links form no directed cycle)".to_owned()
    } else {
        format!("c* ∈ [{:.6}, {:.6}]", m.lower, m.upper)
    };
    if !m.isolated.is_empty() {
        let labels: Vec<usize> = m.isolated.iter().map(|i| i + 1).collect();
        return CheckItem {
            name,
            agent: None,
            holds: false,
            detail: format!("followers {labels:?} have neither an in-neighbour nor a pin"),
        };
    }
    if m.admits(c0) {
        return CheckItem {
            name,
            agent: None,
            holds: true,
            detail: format!("1 + φᶠ = {c0} < {bracket}"),
        };
    }
    // c(t) = 1 + φe^{−σt} is below the bracket's lower end (certainly inside
    // the margin) from t = ln(φ/(lower − 1))/σ on; here 1 + φ ≥ lower, so t ≥ 0.
    let until = if m.lower > 1.0 {
        format!(
            "; the mask factor is inside the margin only from t ≈ {:.3} s on",
            (phi / (m.lower - 1.0)).ln() / sigma
        )
    } else {
        "; c* ≤ 1: even the unmasked coupling is not an M-matrix".to_owned()
    };
    let verdict = if m.rejects(c0) {
        "D̄ + ΣḠ − (1 + φᶠ)·Ā is not a nonsingular M-matrix: the masked exp(ϑ) observer is unstable at t = 0 and can blow up in finite time"
    } else {
        "inconclusive (1 + φᶠ inside the bracket)"
    };
    CheckItem {
        name,
        agent: None,
        holds: false,
        detail: format!("1 + φᶠ = {c0}, {bracket}: {verdict}{until}"),
    }
}

/// The checks of one follower plant (A, B, C, Q, U), shared by every
/// follower with bit-identical matrices.
struct PlantChecks {
    /// (name, holds, detail) of Assumptions 4 (twice), 5 and the design.
    items: Vec<(&'static str, bool, String)>,
    warnings: Vec<String>,
    design: Option<FollowerDesign>,
}

/// Bit pattern of a follower's plant and weights (the dedup key).
fn plant_key(f: &FollowerSpec) -> Vec<u64> {
    let mut key = Vec::new();
    for m in [&f.a, &f.b, &f.c, &f.q, &f.u] {
        key.push(m.nrows() as u64);
        key.push(m.ncols() as u64);
        key.extend(m.iter().map(|v| v.to_bits()));
    }
    key
}

const DESIGN: &str =
    "Design (Lemma 3 regulator equations, Riccati equation, gains; Pᵢ ≻ 0 for the compensator)";

/// The scenario field (with its file location) a regulator error points at.
fn blame(scenario: &Scenario, f: &FollowerSpec, e: &RegulatorError) -> String {
    let which = match e {
        RegulatorError::NotPositiveDefinite { name: "U", .. }
        | RegulatorError::IllConditioned { name: "U", .. }
        | RegulatorError::NotSymmetric { name: "U", .. } => "U",
        RegulatorError::NotPositiveSemidefinite { .. }
        | RegulatorError::NotSymmetric { name: "Q", .. }
        | RegulatorError::HamiltonianAxisEigenvalue { .. } => "Q",
        RegulatorError::NotStabilizable { .. } => "B",
        RegulatorError::NotDetectable { .. } | RegulatorError::RankCondition { .. } => "C",
        _ => "A",
    };
    f.location(which, &scenario.file)
}

fn plant_checks(scenario: &Scenario, f: &FollowerSpec) -> PlantChecks {
    let text = |r: Result<(), RegulatorError>, ok: &str| match r {
        Ok(()) => (true, ok.to_owned()),
        Err(e) => (false, e.to_string()),
    };
    let mut items = Vec::new();
    let (h, d) = text(check_stabilizable(&f.a, &f.b), "stabilizable");
    items.push(("Assumption 4 ((Aᵢ, Bᵢ) stabilizable)", h, d));
    let (h, d) = text(check_detectable(&f.a, &f.c), "detectable");
    items.push(("Assumption 4 ((Aᵢ, Cᵢ) detectable)", h, d));
    let (h, d) = text(
        check_rank_condition(&f.a, &f.b, &f.c, &scenario.s),
        "holds at every eigenvalue of S",
    );
    items.push((
        "Assumption 5 (rank [[Aᵢ − λI, Bᵢ], [Cᵢ, 0]] = nᵢ + z at every eigenvalue λ of S)",
        h,
        d,
    ));
    let mut warnings = Vec::new();
    let mut design = None;
    match design_follower(&f.a, &f.b, &f.c, &scenario.s, &scenario.r, &f.q, &f.u) {
        Ok(dz) => {
            warnings = dz.warnings.iter().map(|w| w.message.clone()).collect();
            let p = (&dz.p + dz.p.transpose()) * 0.5;
            if p.clone().cholesky().is_none() {
                let eig = p.symmetric_eigenvalues();
                let min = eig.iter().copied().fold(f64::INFINITY, f64::min);
                items.push((
                    DESIGN,
                    false,
                    format!(
                        "{}: the Riccati solution P is not positive definite (smallest eigenvalue {}), which the attack compensator needs; choose Q positive definite",
                        f.location("Q", &scenario.file),
                        sci(min)
                    ),
                ));
            } else {
                items.push((
                    DESIGN,
                    true,
                    format!(
                        "designed: spectral abscissa of A + BK {}, Riccati residual {}, regulator residual {}",
                        sci(dz.closed_loop_abscissa),
                        sci(dz.riccati_residual),
                        sci(dz.regulator_residual)
                    ),
                ));
                design = Some(dz);
            }
        }
        Err(e) => items.push((DESIGN, false, format!("{}: {e}", blame(scenario, f, &e)))),
    }
    PlantChecks {
        items,
        warnings,
        design,
    }
}

/// A number in compact scientific form (`1.3e-16`, `-2.5e3`, `0`).
#[must_use]
pub fn sci(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let s = format!("{x:.3e}");
    match s.split_once('e') {
        Some((mant, exp)) if mant.contains('.') => {
            format!("{}e{exp}", mant.trim_end_matches('0').trim_end_matches('.'))
        }
        _ => s,
    }
}

/// Builds the whole report: the graph part, Assumption 2, then per follower
/// Assumptions 4 and 5 and the design (each distinct plant checked once), and,
/// when every design succeeded and N ≤ [`NUMERIC_CHECK_MAX`], the closed loop
/// of both protocols as `run` builds it.
#[must_use]
pub fn assumption_report(scenario: &Scenario) -> AssumptionReport {
    let mut report = graph_report(scenario);
    report.items.push(assumption_2(&scenario.s));
    let mut cache: HashMap<Vec<u64>, PlantChecks> = HashMap::new();
    let mut designs: Vec<FollowerDesign> = Vec::new();
    let mut all_designed = true;
    for f in &scenario.followers {
        let pc = cache
            .entry(plant_key(f))
            .or_insert_with(|| plant_checks(scenario, f));
        for (name, holds, detail) in &pc.items {
            report.items.push(CheckItem {
                name: (*name).to_owned(),
                agent: Some(f.id),
                holds: *holds,
                detail: detail.clone(),
            });
        }
        for w in &pc.warnings {
            report.warnings.push(ReportWarning {
                assumption: "Assumption 5".to_owned(),
                agent: Some(f.id),
                message: w.clone(),
            });
        }
        match (
            &pc.design,
            all_designed && scenario.n_followers() <= NUMERIC_CHECK_MAX,
        ) {
            (Some(d), true) => designs.push(d.clone()),
            _ => all_designed = false,
        }
    }
    report.precision_horizon = crate::precision::precision_horizon(scenario);
    if let Some(w) = precision_warning(report.precision_horizon.as_ref(), scenario.simulation.t_end)
    {
        report.warnings.push(w);
    }
    if all_designed && scenario.n_followers() <= NUMERIC_CHECK_MAX {
        for protocol in [Protocol::Standard, Protocol::Proposed] {
            let r = scenario.closed_loop_with_designs(&designs, protocol);
            let which = match protocol {
                Protocol::Standard => "standard",
                Protocol::Proposed => "proposed",
            };
            report.items.push(CheckItem {
                name: format!("Closed loop of the {which} protocol (what `run` builds)"),
                agent: None,
                holds: r.is_ok(),
                detail: match r {
                    Ok(_) => "builds".to_owned(),
                    Err(e) => e.to_string(),
                },
            });
        }
    }
    report
}

/// The warning that a run to `t_end` will stop with `precision_lost`, if
/// the horizon falls before `t_end`.
#[must_use]
pub fn precision_warning(
    h: Option<&crate::precision::PrecisionHorizon>,
    t_end: f64,
) -> Option<ReportWarning> {
    let h = h.filter(|h| h.t < t_end)?;
    Some(ReportWarning {
        assumption: "f64 precision".to_owned(),
        agent: Some(h.follower),
        message: format!(
            "the {} attack on follower {} reaches {} at t ≈ {:.1} s < t_end = {} s, where ε·|γ| passes {} of the hull radius {}: a run stops there with status precision_lost",
            h.layer,
            h.follower,
            sci(h.attack_bound),
            h.t,
            t_end,
            sci(crate::precision::PRECISION_THRESHOLD),
            sci(h.hull_radius)
        ),
    })
}

/// Assumption 2: the eigenvalues of S lie on the imaginary axis and are
/// distinct (tolerance 1e-9·max(1, ‖S‖)).
#[must_use]
pub fn assumption_2(s: &DMatrix<f64>) -> CheckItem {
    let name = "Assumption 2 (eigenvalues of S on the imaginary axis, distinct)".to_owned();
    let scale = s.norm().max(1.0);
    let tol = 1e-9 * scale;
    let Some(schur) = nalgebra::Schur::try_new(s.clone(), f64::EPSILON, 10_000) else {
        return CheckItem {
            name,
            agent: None,
            holds: false,
            detail: "the Schur iteration on S did not converge".into(),
        };
    };
    let eig: Vec<(f64, f64)> = schur
        .complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect();
    let fmt = |(re, im): (f64, f64)| {
        format!(
            "{re:.6} {} {:.6}j",
            if im < 0.0 { '-' } else { '+' },
            im.abs()
        )
    };
    if let Some(&e) = eig.iter().find(|e| e.0.abs() > tol) {
        return CheckItem {
            name,
            agent: None,
            holds: false,
            detail: format!("eigenvalue {} of S has non-zero real part", fmt(e)),
        };
    }
    for a in 0..eig.len() {
        for b in a + 1..eig.len() {
            let d = ((eig[a].0 - eig[b].0).powi(2) + (eig[a].1 - eig[b].1).powi(2)).sqrt();
            if d <= 1e-6 * scale {
                return CheckItem {
                    name,
                    agent: None,
                    holds: false,
                    detail: format!("eigenvalue {} of S is repeated", fmt(eig[a])),
                };
            }
        }
    }
    CheckItem {
        name,
        agent: None,
        holds: true,
        detail: format!(
            "eigenvalues {}",
            eig.iter().map(|&e| fmt(e)).collect::<Vec<_>>().join(", ")
        ),
    }
}
