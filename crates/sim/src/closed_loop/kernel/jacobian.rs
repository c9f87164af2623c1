//! The analytic Jacobian ∂f/∂y of the fused kernel's right-hand side.
//!
//! Differentiating the equations the kernel evaluates (both protocols, with or
//! without privacy masks), with ζ̃ⱼ = g_F(ζⱼ + ℘ᶠe^{−ϑⱼ}) and
//! x̃_r = g_L(x_r + ℘ˡe^{−δt}) the transmitted data (g = 1 + φe^{−σt}; g = 1,
//! ℘ = 0 without a mask), ξᵢ = Σⱼ aᵢⱼζ̃ⱼ + Σ_r g_ir x̃_r − d̄ᵢζᵢ (eqs. 18, 21)
//! and cᵢ = e^{ϑᵢ} (proposed, eq. 19) or ϑᵢ (standard):
//!
//! - leaders ẋ_r = S x_r: ∂/∂x_r = S;
//! - observer ζ̇ᵢ = Sζᵢ + cᵢξᵢ + γᴼᴸᵢ: ∂/∂ζᵢ = S − cᵢd̄ᵢI, ∂/∂ϑᵢ = cᵢ′ξᵢ,
//!   ∂/∂ζⱼ = cᵢaᵢⱼg_F I, ∂/∂ϑⱼ = −cᵢaᵢⱼg_F℘ᶠe^{−ϑⱼ}, ∂/∂x_r = cᵢg_ir g_L I;
//! - ϑ̇ᵢ = qᵢ‖ξᵢ‖²: ∂/∂· = 2qᵢξᵢᵀ ∂ξᵢ/∂·;
//! - compensator (eqs. 22–24), w = BᵀP(x − Πζ), β = max(e^{−ct²}, β_min),
//!   γ̂ = e^{ρ̂}w/(‖w‖ + β): ∂γ̂/∂w = e^{ρ̂}(I/(‖w‖+β) − wwᵀ/(‖w‖(‖w‖+β)²)),
//!   ∂γ̂/∂ρ̂ = γ̂; ρ̂̇ = α‖w‖: ∂/∂w = αwᵀ/‖w‖ (0 at w = 0, where ‖·‖ has no
//!   derivative); u = Kx + Hζ − γ̂;
//! - plant ẋ = Ax + B(u + γᵃ): ∂/∂x = A + B∂u/∂x, ∂/∂ζ = B∂u/∂ζ,
//!   ∂/∂ρ̂ = B∂u/∂ρ̂.
//!
//! Attacks enter additively in t only and drop out. At w = 0 with β = 0
//! (the literal compensator once e^{−ct²} underflows) ∂γ̂/∂w does not exist
//! (γ̂ is a unit vector field there): that block is left 0, so the Newton
//! matrix of an implicit method sees no stiffness from it; the step-size
//! control still sees the sliding mode through the error estimate.
//! Entries lie inside the closed loop's sparsity pattern
//! (`closed_loop/pattern.rs`); `tests/jacobian.rs` checks every entry
//! against central differences.

use crate::integrate::Jacobian;
use paboc_graph::SignedDigraph;

use super::{Kernel, dot, norm};

/// Per-follower scratch of the Jacobian (sized on first use; no
/// allocation afterwards).
#[derive(Clone, Default)]
pub(crate) struct JacScratch {
    xi: Vec<f64>,
    w: Vec<f64>,
    g: Vec<f64>,
    du_dx: Vec<f64>,
    du_dz: Vec<f64>,
    du_dr: Vec<f64>,
    dr_dx: Vec<f64>,
    dr_dz: Vec<f64>,
    /// e^{−ϑⱼ} per follower (with a follower mask), computed once per call.
    decay: Vec<f64>,
}

fn ensure(v: &mut Vec<f64>, len: usize) {
    if v.len() < len {
        v.resize(len, 0.0);
    }
}

impl Kernel {
    /// Adds ∂f/∂y at `(t, y)` into `jac` (zeroed by the caller). Returns
    /// `false` when some entry is not finite (the caller then falls back to
    /// finite differences through the checked path).
    pub(crate) fn jacobian(
        &mut self,
        graph: &SignedDigraph,
        t: f64,
        t_attack: f64,
        y: &[f64],
        jac: &mut Jacobian,
    ) -> bool {
        self.refresh(t, t_attack);
        let l = self.l;
        let mut sc = std::mem::take(&mut self.jac_scratch);
        let max_n = self.types.types.iter().map(|t| t.n).max().unwrap_or(0);
        let max_m = self.types.types.iter().map(|t| t.m).max().unwrap_or(0);
        ensure(&mut sc.xi, l);
        ensure(&mut sc.w, max_m);
        ensure(&mut sc.g, max_m * max_m);
        ensure(&mut sc.du_dx, max_m * max_n);
        ensure(&mut sc.du_dz, max_m * l);
        ensure(&mut sc.du_dr, max_m);
        ensure(&mut sc.dr_dx, max_n);
        ensure(&mut sc.dr_dz, l);

        // Leaders.
        for r in 0..self.m_leaders {
            let o = self.leaders + r * l;
            for a in 0..l {
                for b in 0..l {
                    let v = self.s[a * l + b];
                    if v != 0.0 {
                        jac.add(o + a, o + b, v);
                    }
                }
            }
        }
        let (gl, lw) = match &self.leader_mask {
            Some((_, _, _, wp)) => (self.leader_gain, Some(wp.as_slice())),
            None => (1.0, None),
        };
        let (gf, fw) = match &self.follower_mask {
            Some((_, _, wp)) => (self.follower_gain, Some(wp.as_slice())),
            None => (1.0, None),
        };
        let lead_sent = |r: usize, a: usize| -> f64 {
            let x = y[self.leaders + r * l + a];
            match lw {
                Some(wp) => gl * (x + wp[a] * self.leader_decay),
                None => x,
            }
        };
        if fw.is_some() {
            ensure(&mut sc.decay, self.n);
            for (j, d) in sc.decay[..self.n].iter_mut().enumerate() {
                *d = (-y[self.theta + j]).exp();
            }
        }
        let decay = &sc.decay;
        let foll_sent = |j: usize, a: usize| -> f64 {
            let z = y[self.zeta + j * l + a];
            match fw {
                Some(wp) => gf * (z + wp[a] * decay[j]),
                None => z,
            }
        };

        for i in 0..self.n {
            let fr = self.foll[i];
            let ty = &self.types.types[fr.ty as usize];
            let (n, m) = (ty.n, ty.m);
            let zo = self.zeta + i * l;
            let th = self.theta + i;
            let ro = self.rho + i;
            let xo = fr.x_off as usize;
            let theta = y[th];
            // ξᵢ.
            let xi = &mut sc.xi[..l];
            for (a, o) in xi.iter_mut().enumerate() {
                let mut acc = 0.0;
                for &(j, aij) in graph.in_neighbours(i) {
                    acc += aij * foll_sent(j, a);
                }
                for &(r, g) in graph.pinning_of(i) {
                    acc += g * lead_sent(r, a);
                }
                *o = acc - fr.degree * y[zo + a];
            }
            let (c, dc) = if self.resilient {
                let e = theta.exp();
                (e, e)
            } else {
                (theta, 1.0)
            };
            let q2 = 2.0 * ty.q;
            // Observer rows ζ̇ᵢ and ϑ̇ᵢ.
            for a in 0..l {
                for b in 0..l {
                    let v = self.s[a * l + b];
                    if v != 0.0 {
                        jac.add(zo + a, zo + b, v);
                    }
                }
                jac.add(zo + a, zo + a, -c * fr.degree);
                jac.add(zo + a, th, dc * xi[a]);
                jac.add(th, zo + a, -q2 * fr.degree * xi[a]);
            }
            for &(j, aij) in graph.in_neighbours(i) {
                let zj = self.zeta + j * l;
                for a in 0..l {
                    jac.add(zo + a, zj + a, c * aij * gf);
                    jac.add(th, zj + a, q2 * aij * gf * xi[a]);
                }
                if let Some(wp) = fw {
                    let d = -gf * decay[j];
                    let mut acc = 0.0;
                    for a in 0..l {
                        jac.add(zo + a, self.theta + j, c * aij * d * wp[a]);
                        acc += xi[a] * wp[a];
                    }
                    jac.add(th, self.theta + j, q2 * aij * d * acc);
                }
            }
            for &(r, g) in graph.pinning_of(i) {
                let xr = self.leaders + r * l;
                for a in 0..l {
                    jac.add(zo + a, xr + a, c * g * gl);
                    jac.add(th, xr + a, q2 * g * gl * xi[a]);
                }
            }

            // Controller: ∂u/∂x, ∂u/∂ζ, ∂u/∂ρ̂ (row-major m×n, m×l, m).
            let data = &self.types.data;
            let kmat = &data[ty.k..ty.k + m * n];
            let hmat = &data[ty.h..ty.h + m * l];
            let x = &y[xo..xo + n];
            let zeta = &y[zo..zo + l];
            let du_dx = &mut sc.du_dx[..m * n];
            let du_dz = &mut sc.du_dz[..m * l];
            let du_dr = &mut sc.du_dr[..m];
            du_dx.copy_from_slice(kmat);
            du_dz.copy_from_slice(hmat);
            du_dr.fill(0.0);
            if self.resilient {
                let btp = &data[ty.btp..ty.btp + m * n];
                let btp_pi = &data[ty.btp_pi..ty.btp_pi + m * l];
                let w = &mut sc.w[..m];
                for (k, o) in w.iter_mut().enumerate() {
                    *o = dot(&btp[k * n..(k + 1) * n], x) - dot(&btp_pi[k * l..(k + 1) * l], zeta);
                }
                let nv = norm(w);
                let beta = self.beta[ty.beta];
                let denom = nv + beta;
                let eg = y[ro].exp();
                // G = ∂γ̂/∂w.
                let g = &mut sc.g[..m * m];
                g.fill(0.0);
                if denom > 0.0 {
                    for a in 0..m {
                        g[a * m + a] = eg / denom;
                        if nv > 0.0 {
                            for b in 0..m {
                                g[a * m + b] -= eg * w[a] * w[b] / (nv * denom * denom);
                            }
                        }
                    }
                    for (o, &wk) in du_dr.iter_mut().zip(w.iter()) {
                        *o = -eg * wk / denom;
                    }
                }
                for a in 0..m {
                    for b in 0..m {
                        let gab = g[a * m + b];
                        if gab == 0.0 {
                            continue;
                        }
                        for col in 0..n {
                            du_dx[a * n + col] -= gab * btp[b * n + col];
                        }
                        for col in 0..l {
                            du_dz[a * l + col] += gab * btp_pi[b * l + col];
                        }
                    }
                }
                // ρ̂̇ = α‖w‖.
                if nv > 0.0 {
                    let dr_dx = &mut sc.dr_dx[..n];
                    let dr_dz = &mut sc.dr_dz[..l];
                    dr_dx.fill(0.0);
                    dr_dz.fill(0.0);
                    for (k, &wk) in w.iter().enumerate() {
                        let s = ty.alpha * wk / nv;
                        for col in 0..n {
                            dr_dx[col] += s * btp[k * n + col];
                        }
                        for col in 0..l {
                            dr_dz[col] -= s * btp_pi[k * l + col];
                        }
                    }
                    for (col, &v) in dr_dx.iter().enumerate() {
                        jac.add(ro, xo + col, v);
                    }
                    for (col, &v) in dr_dz.iter().enumerate() {
                        jac.add(ro, zo + col, v);
                    }
                }
            }
            // Plant: A + B∂u/∂x, B∂u/∂ζ, B∂u/∂ρ̂.
            let amat = &data[ty.a..ty.a + n * n];
            let bmat = &data[ty.b..ty.b + n * m];
            for row in 0..n {
                let br = &bmat[row * m..(row + 1) * m];
                for col in 0..n {
                    let mut v = amat[row * n + col];
                    for (k, &b) in br.iter().enumerate() {
                        v += b * du_dx[k * n + col];
                    }
                    jac.add(xo + row, xo + col, v);
                }
                for col in 0..l {
                    let mut v = 0.0;
                    for (k, &b) in br.iter().enumerate() {
                        v += b * du_dz[k * l + col];
                    }
                    jac.add(xo + row, zo + col, v);
                }
                if self.resilient {
                    let v = dot(br, du_dr);
                    jac.add(xo + row, ro, v);
                }
            }
        }
        self.jac_scratch = sc;
        jac.is_finite()
    }
}
