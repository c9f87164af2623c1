//! Levenberg–Marquardt for a generic residual function, with a
//! central-difference Jacobian and an identifiability report at the optimum.
//!
//! References: D. W. Marquardt, SIAM J. Appl. Math. 11 (1963) (diagonal
//! scaling); J. Nocedal, S. J. Wright, *Numerical Optimization* (2006),
//! §10.3; identifiability from the Jacobian's singular values (the Fisher
//! information of Gaussian residuals is JᵀJ/s²): E. Walter, L. Pronzato,
//! *Identification of Parametric Models* (1997), ch. 2.

use nalgebra::{DMatrix, DVector};

/// Identifiability at a fit's optimum, from the singular values of the
/// residual Jacobian J (n_res × n_params).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Identifiability {
    /// Number of unknowns.
    pub n_params: usize,
    /// Numerical rank: singular values > 10⁻⁸·s_max (the central-difference
    /// Jacobian is accurate to ~10⁻¹⁰ relative, so smaller values are noise).
    pub rank: usize,
    /// Condition number of the Fisher information JᵀJ, (s_max/s_min)²
    /// (∞ when s_min = 0).
    pub fisher_condition: f64,
}

/// The result of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct LmFit {
    /// The parameters at the optimum.
    pub p: Vec<f64>,
    /// ½‖r‖² at the optimum.
    pub cost: f64,
    /// Iterations used (summed over the starts that were run).
    pub iterations: usize,
    /// Identifiability at the optimum.
    pub identifiability: Identifiability,
}

/// A residual function r(p) (written into the slice; returns false when the
/// model cannot be evaluated at p, e.g. non-finite).
pub type Residuals<'a> = dyn Fn(&[f64], &mut [f64]) -> bool + 'a;

fn eval(f: &Residuals<'_>, p: &[f64], r: &mut DVector<f64>) -> f64 {
    if f(p, r.as_mut_slice()) && r.iter().all(|v| v.is_finite()) {
        0.5 * r.norm_squared()
    } else {
        f64::INFINITY
    }
}

fn jacobian(f: &Residuals<'_>, p: &[f64], n_res: usize, jac: &mut DMatrix<f64>) -> bool {
    let mut q = p.to_vec();
    let mut rp = DVector::zeros(n_res);
    let mut rm = DVector::zeros(n_res);
    for i in 0..p.len() {
        let h = 1e-6 * p[i].abs().max(1.0);
        q[i] = p[i] + h;
        let ok_p = eval(f, &q, &mut rp).is_finite();
        q[i] = p[i] - h;
        let ok_m = eval(f, &q, &mut rm).is_finite();
        q[i] = p[i];
        if !(ok_p && ok_m) {
            return false;
        }
        for k in 0..n_res {
            jac[(k, i)] = (rp[k] - rm[k]) / (2.0 * h);
        }
    }
    true
}

/// Identifiability from a Jacobian.
#[must_use]
pub fn identifiability(jac: &DMatrix<f64>) -> Identifiability {
    let n_params = jac.ncols();
    let sv = jac.clone().svd(false, false).singular_values;
    let smax = sv.iter().copied().fold(0.0, f64::max);
    let smin = sv.iter().copied().fold(f64::INFINITY, f64::min);
    let rank = sv.iter().filter(|&&s| s > 1e-8 * smax).count();
    let fisher_condition = if smin > 0.0 && smax.is_finite() {
        (smax / smin).powi(2)
    } else {
        f64::INFINITY
    };
    Identifiability {
        n_params,
        rank,
        fisher_condition,
    }
}

/// One Levenberg–Marquardt descent from `p0`: Marquardt's scaled damping,
/// stops when the relative step is below 10⁻¹², the cost below 10⁻³⁰, or
/// after `max_iter` iterations. Returns (p, cost, iterations).
fn descend(
    f: &Residuals<'_>,
    n_res: usize,
    p0: Vec<f64>,
    max_iter: usize,
) -> (Vec<f64>, f64, usize) {
    let np = p0.len();
    let mut p = p0;
    let mut r = DVector::zeros(n_res);
    let mut cost = eval(f, &p, &mut r);
    let mut jac = DMatrix::zeros(n_res, np);
    let mut lambda = 1e-3;
    let mut it = 0;
    let mut rc = DVector::zeros(n_res);
    while it < max_iter && cost.is_finite() && cost > 1e-30 {
        it += 1;
        if !jacobian(f, &p, n_res, &mut jac) {
            break;
        }
        let jtj = jac.transpose() * &jac;
        let g = jac.transpose() * &r;
        let accepted = damped_step(&jtj, &g, &mut lambda, |step| {
            let cand: Vec<f64> = p.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            let cc = eval(f, &cand, &mut rc);
            if cc < cost {
                let pn = p.iter().map(|v| v * v).sum::<f64>().sqrt();
                let small = step.norm() <= 1e-12 * (1.0 + pn);
                p = cand;
                cost = cc;
                std::mem::swap(&mut r, &mut rc);
                Some(small)
            } else {
                None
            }
        });
        match accepted {
            Some(true) => return (p, cost, it),
            Some(false) => {}
            None => break,
        }
    }
    (p, cost, it)
}

/// One Levenberg–Marquardt damping search with Marquardt's scaling: up to 30
/// trial steps δ solving (JᵀJ + λ·diag(max(JᵀJ_dd, 10⁻¹²)))·δ = −g, λ ×10
/// when the matrix is not positive definite, ×4 after a rejected step
/// (giving up above 10¹⁶) and ÷3 (floor 10⁻¹⁵) after an accepted one.
/// `try_step(δ)` evaluates p + δ and, when that lowers the cost, takes it and
/// returns `Some(small)` (`small`: the step met the caller's relative-step
/// stop); `None` rejects it. Returns `try_step`'s answer for the accepted step,
/// `None` when no step was accepted.
pub(super) fn damped_step(
    jtj: &DMatrix<f64>,
    g: &DVector<f64>,
    lambda: &mut f64,
    mut try_step: impl FnMut(&DVector<f64>) -> Option<bool>,
) -> Option<bool> {
    for _ in 0..30 {
        let mut a = jtj.clone();
        for d in 0..jtj.nrows() {
            a[(d, d)] += *lambda * jtj[(d, d)].max(1e-12);
        }
        let Some(ch) = a.cholesky() else {
            *lambda *= 10.0;
            continue;
        };
        let step = -ch.solve(g);
        if let Some(small) = try_step(&step) {
            *lambda = (*lambda / 3.0).max(1e-15);
            return Some(small);
        }
        *lambda *= 4.0;
        if *lambda > 1e16 {
            break;
        }
    }
    None
}

/// Multi-start fit: one descent from each start (the caller seeds them),
/// the lowest cost wins; identifiability is evaluated at the winner.
/// `None` when no start gives a finite cost.
#[must_use]
pub fn fit(
    f: &Residuals<'_>,
    n_res: usize,
    starts: Vec<Vec<f64>>,
    max_iter: usize,
) -> Option<LmFit> {
    let mut best: Option<(Vec<f64>, f64)> = None;
    let mut iterations = 0;
    for p0 in starts {
        let (p, cost, it) = descend(f, n_res, p0, max_iter);
        iterations += it;
        if cost.is_finite() && best.as_ref().is_none_or(|b| cost < b.1) {
            best = Some((p, cost));
        }
    }
    let (p, cost) = best?;
    let mut jac = DMatrix::zeros(n_res, p.len());
    let identifiability = if jacobian(f, &p, n_res, &mut jac) {
        identifiability(&jac)
    } else {
        Identifiability {
            n_params: p.len(),
            rank: 0,
            fisher_condition: f64::INFINITY,
        }
    };
    Some(LmFit {
        p,
        cost,
        iterations,
        identifiability,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential_and_reports_rank() {
        // y = 2 e^{−0.7 t}: identifiable (rank 2).
        let ts: Vec<f64> = (0..50).map(|k| k as f64 * 0.1).collect();
        let ys: Vec<f64> = ts.iter().map(|t| 2.0 * (-0.7 * t).exp()).collect();
        let f = |p: &[f64], r: &mut [f64]| {
            for (k, (t, y)) in ts.iter().zip(&ys).enumerate() {
                r[k] = p[0] * (-p[1] * t).exp() - y;
            }
            true
        };
        let fit = fit(&f, ts.len(), vec![vec![1.0, 0.2]], 200).expect("fit");
        assert!((fit.p[0] - 2.0).abs() < 1e-8 && (fit.p[1] - 0.7).abs() < 1e-8);
        assert_eq!(fit.identifiability.rank, 2);
        // y = (a + b) e^{−t}: a and b are not separately identifiable (rank 1).
        let g = |p: &[f64], r: &mut [f64]| {
            for (k, (t, y)) in ts.iter().zip(&ys).enumerate() {
                r[k] = (p[0] + p[1]) * (-t).exp() - y;
            }
            true
        };
        let fit = super::fit(&g, ts.len(), vec![vec![1.0, 0.5]], 200).expect("fit");
        assert_eq!(fit.identifiability.rank, 1);
        assert!(fit.identifiability.fisher_condition > 1e12);
    }
}
