//! The model-fitting eavesdropper for every mask kind: it knows the mask's
//! functional form (and its public hyper-parameters), and fits the secret
//! parameters jointly with the secret initial value by nonlinear least
//! squares ([`super::lm`]), from a seeded multi-start.
//!
//! - Leader r (one pinning link): h(t) = mask(t, e^{St}x_r(0); θ), unknowns
//!   (x_r(0), θ).
//! - Follower j (a global eavesdropper on j's in-links and on one of its
//!   out-links): it re-runs j's observer ζ̇_j = Sζ_j + exp(ϑ_j)ξ̆_j,
//!   ϑ̇_j = q_j‖ξ̆_j‖², ξ̆_j = Σ a_ji h_i + Σ g_jr h_r − d_j ζ_j from the
//!   recorded in-link data (classical RK4 on the record grid, inputs linear
//!   between rows, so the model error is O(dt²)) and fits (ζ_j(0), θ) to
//!   what j sends. It does not see γᴼᴸ, so it only uses data before the
//!   first attack onset.
//!
//! Noise masks: the noise scale b(t) is public, the realisation is not; the
//! fit is weighted least squares with weights 1/b(t) over x(0) (ζ(0)) alone.

use nalgebra::DMatrix;
use paboc_numeric::SplitMix64;

use super::lm::{self, LmFit};
use crate::scenario::{MaskKind, Scenario};

/// What the eavesdropper knows about one agent's mask.
#[derive(Debug, Clone, PartialEq)]
pub enum MaskModel {
    /// Unmasked: the transmission is the state.
    None,
    /// The paper's mask with published parameters (δ unused for followers).
    PaperPublic {
        /// φ.
        phi: f64,
        /// σ.
        sigma: f64,
        /// δ (leaders).
        delta: f64,
        /// ℘.
        offset: Vec<f64>,
    },
    /// The paper's form, parameters unknown: [φ, ln σ, (ln δ,) ℘].
    PaperSecret,
    /// K damped terms per component, unknown [a, ln λ, ω, ψ] each.
    MultiExp {
        /// K.
        terms: usize,
    },
    /// Noise with the public scale b(t) = b₀e^{−λ⌊t/Δ⌋Δ}: no parameter.
    Noise {
        /// Δ.
        grid: f64,
        /// b₀.
        scale: f64,
        /// λ.
        decay: f64,
    },
}

impl MaskModel {
    /// The model of the scenario's leader (`leader`) or follower masks.
    #[must_use]
    pub fn of(s: &Scenario, leader: bool) -> MaskModel {
        match &s.masking.kind {
            MaskKind::Paper => {
                let spec = if leader {
                    &s.leader_mask
                } else {
                    &s.follower_mask
                };
                match spec {
                    None => MaskModel::None,
                    Some(m) => MaskModel::PaperPublic {
                        phi: m.phi,
                        sigma: m.sigma,
                        delta: m.delta.unwrap_or(1.0),
                        offset: m.offset.clone(),
                    },
                }
            }
            MaskKind::PaperSecret => MaskModel::PaperSecret,
            MaskKind::MultiExp { terms, .. } => MaskModel::MultiExp { terms: *terms },
            MaskKind::Noise {
                grid, scale, decay, ..
            } => MaskModel::Noise {
                grid: *grid,
                scale: *scale,
                decay: *decay,
            },
        }
    }

    /// Number of unknown mask parameters for dimension l.
    #[must_use]
    pub fn n_params(&self, l: usize, leader: bool) -> usize {
        match self {
            MaskModel::None | MaskModel::PaperPublic { .. } | MaskModel::Noise { .. } => 0,
            MaskModel::PaperSecret => l + if leader { 3 } else { 2 },
            MaskModel::MultiExp { terms } => 4 * terms * l,
        }
    }

    /// Residual weight at t: 1/b(t) for noise, 1 otherwise.
    #[must_use]
    pub fn weight(&self, t: f64) -> f64 {
        match self {
            MaskModel::Noise { grid, scale, decay } => {
                let n = (t / grid * (1.0 + 1e-15)).floor().max(0.0);
                1.0 / (scale * (-decay * n * grid).exp())
            }
            _ => 1.0,
        }
    }

    /// Predicted transmission h(t, x) with side input ϑ (followers) under
    /// parameters `p` (length [`MaskModel::n_params`]); the noise model
    /// predicts its mean x.
    pub fn eval(&self, p: &[f64], t: f64, x: &[f64], theta: f64, leader: bool, out: &mut [f64]) {
        let l = x.len();
        match self {
            MaskModel::None | MaskModel::Noise { .. } => out.copy_from_slice(x),
            MaskModel::PaperPublic {
                phi,
                sigma,
                delta,
                offset,
            } => {
                let g = 1.0 + phi * (-sigma * t).exp();
                let e = if leader {
                    (-delta * t).exp()
                } else {
                    (-theta).exp()
                };
                for k in 0..l {
                    out[k] = g * (x[k] + offset[k] * e);
                }
            }
            MaskModel::PaperSecret => {
                let g = 1.0 + p[0] * (-p[1].exp() * t).exp();
                let (e, wp) = if leader {
                    ((-p[2].exp() * t).exp(), &p[3..3 + l])
                } else {
                    ((-theta).exp(), &p[2..2 + l])
                };
                for k in 0..l {
                    out[k] = g * (x[k] + wp[k] * e);
                }
            }
            MaskModel::MultiExp { terms } => {
                for k in 0..l {
                    let mut d = 0.0;
                    for m in 0..*terms {
                        let q = &p[4 * (k * terms + m)..4 * (k * terms + m) + 4];
                        d += q[0] * (-q[1].exp() * t).exp() * (q[2] * t + q[3]).cos();
                    }
                    out[k] = x[k] + d;
                }
            }
        }
    }

    /// A seeded random start of the mask parameters; `first` gives the
    /// deterministic first start (offsets from the first sample's gap).
    fn start(
        &self,
        rng: &mut SplitMix64,
        l: usize,
        leader: bool,
        gap0: &[f64],
        first: bool,
    ) -> Vec<f64> {
        match self {
            MaskModel::None | MaskModel::PaperPublic { .. } | MaskModel::Noise { .. } => Vec::new(),
            MaskModel::PaperSecret => {
                let (phi, sigma, delta) = if first {
                    (0.3, 0.3, 0.3)
                } else {
                    (
                        rng.range(0.05, 1.5),
                        rng.range(0.05, 1.0),
                        rng.range(0.05, 1.0),
                    )
                };
                let mut p = vec![phi, sigma.ln()];
                if leader {
                    p.push(delta.ln());
                }
                p.extend(gap0.iter().map(|g| g / (1.0 + phi)));
                p
            }
            MaskModel::MultiExp { terms } => {
                let mut p = Vec::with_capacity(4 * terms * l);
                for k in 0..l {
                    for _ in 0..*terms {
                        let a = if first {
                            gap0[k] / *terms as f64
                        } else {
                            rng.range(-1.5, 1.5)
                        };
                        p.extend([
                            a,
                            rng.range(0.1, 1.0).ln(),
                            rng.range(0.0, 2.5),
                            if first {
                                0.0
                            } else {
                                rng.range(0.0, std::f64::consts::TAU)
                            },
                        ]);
                    }
                }
                p
            }
        }
    }
}

/// A fitted secret: the estimate of the initial value and the fit.
#[derive(Debug, Clone, PartialEq)]
pub struct SecretFit {
    /// x̂_r(0) or ζ̂_j(0).
    pub x0: Vec<f64>,
    /// The least-squares fit (its p starts with x̂(0)).
    pub fit: LmFit,
}

/// Fits a leader's (x_r(0), θ) to samples h(t_k) (rows of `data`, length l)
/// with transition matrices `phis[k] = e^{St_k}`, from `1 + restarts` starts
/// (the first at x̂(0) = e^{−St_K}h(t_K), i.e. `simple`).
#[must_use]
pub fn fit_leader(
    model: &MaskModel,
    phis: &[DMatrix<f64>],
    times: &[f64],
    data: &[Vec<f64>],
    simple: &[f64],
    restarts: usize,
    seed: u64,
    max_iter: usize,
) -> Option<SecretFit> {
    let l = simple.len();
    let n_res = times.len() * l;
    let weights: Vec<f64> = times.iter().map(|&t| model.weight(t)).collect();
    let f = |p: &[f64], r: &mut [f64]| {
        let (x0, q) = p.split_at(l);
        let mut x = vec![0.0; l];
        let mut h = vec![0.0; l];
        for (k, (&t, phi)) in times.iter().zip(phis).enumerate() {
            for a in 0..l {
                x[a] = (0..l).map(|b| phi[(a, b)] * x0[b]).sum();
            }
            model.eval(q, t, &x, 0.0, true, &mut h);
            for a in 0..l {
                r[k * l + a] = (h[a] - data[k][a]) * weights[k];
            }
        }
        true
    };
    let mut rng = SplitMix64::new(seed);
    let gap0: Vec<f64> = (0..l)
        .map(|a| data[0][a] - (0..l).map(|b| phis[0][(a, b)] * simple[b]).sum::<f64>())
        .collect();
    let scale = simple.iter().map(|v| v * v).sum::<f64>().sqrt().max(1.0);
    let starts: Vec<Vec<f64>> = (0..=restarts)
        .map(|k| {
            let mut p: Vec<f64> = if k == 0 {
                simple.to_vec()
            } else {
                simple
                    .iter()
                    .map(|v| v + scale * (rng.unit() - 0.5))
                    .collect()
            };
            p.extend(model.start(&mut rng, l, true, &gap0, k == 0));
            p
        })
        .collect();
    let fit = lm::fit(&f, n_res, starts, max_iter)?;
    Some(SecretFit {
        x0: fit.p[..l].to_vec(),
        fit,
    })
}

/// What a global eavesdropper records around follower j: the row times,
/// u(t_k) = Σ_i a_ji h_i(t_k) + Σ_r g_jr h_r(t_k) (its in-link data
/// combined with the public weights), j's own transmissions h_j(t_k), and
/// the public d_j = Σ|a_ji| + Σ|g_jr|, q_j and S.
#[derive(Debug, Clone)]
pub struct FollowerRecord {
    /// Row times (ascending, from 0).
    pub times: Vec<f64>,
    /// u(t_k), one l-vector per row.
    pub input: Vec<Vec<f64>>,
    /// h_j(t_k).
    pub sent: Vec<Vec<f64>>,
    /// d_j.
    pub degree: f64,
    /// q_j.
    pub q: f64,
    /// S.
    pub s: DMatrix<f64>,
}

impl FollowerRecord {
    /// Simulates ζ_j, ϑ_j from ζ_j(0) over the rows and writes the model's
    /// transmissions for rows `rows` (indices into `times`, ascending) into
    /// `out` (l per row); false when the state leaves f64 or exp(ϑ) > 10⁸.
    fn predict(&self, model: &MaskModel, p: &[f64], rows: &[usize], out: &mut [f64]) -> bool {
        let l = self.s.nrows();
        let (z0, q) = p.split_at(l);
        let mut z = z0.to_vec();
        let mut th = 0.0;
        let mut h = vec![0.0; l];
        let rhs = |z: &[f64], th: f64, u: &[f64], dz: &mut [f64]| -> f64 {
            let eth = th.exp();
            let mut xi2 = 0.0;
            for a in 0..l {
                let xi = u[a] - self.degree * z[a];
                xi2 += xi * xi;
                dz[a] = (0..l).map(|b| self.s[(a, b)] * z[b]).sum::<f64>() + eth * xi;
            }
            self.q * xi2
        };
        let last = rows.last().copied().unwrap_or(0);
        let mut next = 0;
        let (mut k1, mut k2, mut k3, mut k4) =
            (vec![0.0; l], vec![0.0; l], vec![0.0; l], vec![0.0; l]);
        let mut tmp = vec![0.0; l];
        let mut umid = vec![0.0; l];
        for k in 0..=last {
            if next < rows.len() && rows[next] == k {
                model.eval(q, self.times[k], &z, th, false, &mut h);
                out[next * l..(next + 1) * l].copy_from_slice(&h);
                next += 1;
            }
            if k == last {
                break;
            }
            let dt = self.times[k + 1] - self.times[k];
            let (u0, u1) = (&self.input[k], &self.input[k + 1]);
            for a in 0..l {
                umid[a] = 0.5 * (u0[a] + u1[a]);
            }
            let t1 = rhs(&z, th, u0, &mut k1);
            for a in 0..l {
                tmp[a] = z[a] + 0.5 * dt * k1[a];
            }
            let t2 = rhs(&tmp, th + 0.5 * dt * t1, &umid, &mut k2);
            for a in 0..l {
                tmp[a] = z[a] + 0.5 * dt * k2[a];
            }
            let t3 = rhs(&tmp, th + 0.5 * dt * t2, &umid, &mut k3);
            for a in 0..l {
                tmp[a] = z[a] + dt * k3[a];
            }
            let t4 = rhs(&tmp, th + dt * t3, u1, &mut k4);
            for a in 0..l {
                z[a] += dt / 6.0 * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a]);
            }
            th += dt / 6.0 * (t1 + 2.0 * t2 + 2.0 * t3 + t4);
            if !(th < 18.42 && z.iter().all(|v| v.is_finite())) {
                return false;
            }
        }
        true
    }
}

/// Fits follower j's (ζ_j(0), θ) to its transmissions at rows `rows` of the
/// record, from `1 + restarts` seeded starts (the first at ζ̂(0) =
/// h_j(0)/2, mask parameters at their deterministic first start; no start
/// uses the true value or the paper's convention ζ_j(0) = 0).
#[must_use]
pub fn fit_follower(
    model: &MaskModel,
    rec: &FollowerRecord,
    rows: &[usize],
    restarts: usize,
    seed: u64,
    max_iter: usize,
) -> Option<SecretFit> {
    let l = rec.s.nrows();
    let n_res = rows.len() * l;
    let weights: Vec<f64> = rows.iter().map(|&k| model.weight(rec.times[k])).collect();
    let f = |p: &[f64], r: &mut [f64]| {
        if !rec.predict(model, p, rows, r) {
            return false;
        }
        for (i, &k) in rows.iter().enumerate() {
            for a in 0..l {
                r[i * l + a] = (r[i * l + a] - rec.sent[k][a]) * weights[i];
            }
        }
        true
    };
    let mut rng = SplitMix64::new(seed);
    let h0 = &rec.sent[rows[0]];
    let scale = rec
        .input
        .iter()
        .flat_map(|u| u.iter())
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(1.0);
    let starts: Vec<Vec<f64>> = (0..=restarts)
        .map(|k| {
            let mut p: Vec<f64> = if k == 0 {
                h0.iter().map(|v| 0.5 * v).collect()
            } else {
                (0..l).map(|_| scale * (rng.unit() - 0.5)).collect()
            };
            let gap0: Vec<f64> = (0..l).map(|a| h0[a] - p[a]).collect();
            p.extend(model.start(&mut rng, l, false, &gap0, k == 0));
            p
        })
        .collect();
    let fit = lm::fit(&f, n_res, starts, max_iter)?;
    Some(SecretFit {
        x0: fit.p[..l].to_vec(),
        fit,
    })
}
