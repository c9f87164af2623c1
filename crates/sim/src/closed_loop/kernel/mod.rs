//! The fused right-hand-side kernel of [`super::ClosedLoop`].
//!
//! Same equations as the layer crates' `derivative`/`control` calls, evaluated
//! in one pass over flat row-major matrices, with every quantity that depends
//! on t only computed once per distinct t:
//!
//! - the mask gains 1 + φe^{−σt} and the leader offset decay e^{−δt} (one
//!   `exp` per distinct rate: the paper's σˡ = σᶠ = δ share one),
//! - β(t) = max(e^{−cᵢt²}, β_min), once per distinct (cᵢ, β_min),
//! - the attack signals γᵃᵢ(t), γᴼᴸᵢ(t) (a finite-difference Jacobian evaluates
//!   the RHS at the same t for every column or colour, so this cache is hit
//!   there too).
//!
//! Memory layout (what one evaluation streams):
//!
//! - per *distinct follower type* — followers whose A, B, C, K, H, Π, P, qᵢ,
//!   αᵢ, cᵢ agree bit for bit — one block of A, B, K, H, BᵀP, BᵀPΠ
//!   ([`TypeTable`]); a generated scenario with 10⁵ followers of the paper's
//!   three types holds three blocks;
//! - per follower one 24-byte record [`Foll`] (degree d̄ᵢ, offset of xᵢ, type,
//!   offsets of γᵃᵢ and γᴼᴸᵢ), in follower order;
//! - the graph's own CSR lists (not copied);
//! - the EU-FDI channels of all followers that share a window and time origin
//!   as one [`EuFdi`] signal whose components are the channels' components in
//!   follower order ([`AttackTable`]): one `exp` per component, no enum
//!   dispatch per channel, values written contiguously. Other attacks (any
//!   [`paboc_plant::Attack`], user-defined ones included) are evaluated
//!   through their own `eval`.
//!
//! Products exp(ϑ)·ξ and exp(ρ̂)·r are formed directly (the layer crates'
//! `exp_times` takes the same direct product whenever it is finite); e^{−ϑⱼ}
//! of the follower mask is 1/e^{ϑⱼ} (the e^{ϑⱼ} are then reused for the
//! coupling) whenever e^{ϑⱼ} is a normal number, else e^{−ϑⱼ} is evaluated as
//! before. When any derivative comes out non-finite the caller re-evaluates
//! through the layer crates, which either recover (log-space product) or
//! return their typed error: the kernel never changes a result beyond
//! rounding (≤ 1e-12 relative, `tests/kernel.rs`), only its cost.

use nalgebra::DMatrix;
use paboc_graph::SignedDigraph;

mod assemble;
mod body;
mod jacobian;
mod tables;

use body::Ctx;
pub(crate) use tables::Dedup;
use tables::{AttackTable, TypeTable};

/// One follower's hot record (24 bytes), in follower order.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Foll {
    /// d̄ᵢ = Σⱼ|aᵢⱼ| + Σ_r|g_ir|.
    pub(crate) degree: f64,
    /// Offset of xᵢ in the state.
    pub(crate) x_off: u32,
    /// Index into the type table.
    pub(crate) ty: u32,
    /// Offsets of γᵃᵢ (mᵢ entries) and γᴼᴸᵢ (l entries) in the attack values
    /// (offset 0 is a block of zeros: unattacked).
    pub(crate) act: u32,
    pub(crate) obs: u32,
}

/// 0 for a finite value, NaN for ±inf or NaN: summed over every derivative,
/// the total is 0 exactly when all are finite (no second pass over `dy`).
#[inline(always)]
#[allow(clippy::eq_op)]
pub(crate) fn fin(d: f64) -> f64 {
    d - d
}

/// Row-major dot product.
#[inline(always)]
pub(crate) fn dot(row: &[f64], v: &[f64]) -> f64 {
    let mut acc = 0.0;
    for (a, b) in row.iter().zip(v) {
        acc += a * b;
    }
    acc
}

/// ‖v‖ without intermediate overflow, as the controller crate computes it.
pub(crate) use paboc_numeric::norm2 as norm;

/// e^{−ϑ} from e = e^{ϑ}: the reciprocal when e is normal (≤ 1 ulp apart
/// from exp(−ϑ)), else exp(−ϑ) itself (overflow, underflow, NaN behave as before).
#[inline(always)]
fn exp_neg_from(e: f64, theta: f64) -> f64 {
    if e.is_normal() {
        1.0 / e
    } else {
        (-theta).exp()
    }
}

/// Precomputed flat data and scratch of the fused RHS.
#[derive(Clone)]
pub(crate) struct Kernel {
    resilient: bool,
    n: usize,
    m_leaders: usize,
    l: usize,
    zeta: usize,
    theta: usize,
    rho: usize,
    leaders: usize,
    s: Vec<f64>,
    pub(crate) types: TypeTable,
    pub(crate) foll: Vec<Foll>,
    pub(crate) attacks: AttackTable,
    /// Leader mask (φ, σ, δ, ℘) and follower mask (φ, σ, ℘).
    leader_mask: Option<(f64, f64, f64, Vec<f64>)>,
    follower_mask: Option<(f64, f64, Vec<f64>)>,
    // Per-t cache.
    cache_t: f64,
    cache_ta: f64,
    leader_gain: f64,
    leader_decay: f64,
    follower_gain: f64,
    beta: Vec<f64>,
    gamma: Vec<f64>,
    // Scratch.
    leaders_sent: Vec<f64>,
    /// Masked ζⱼ (also the checked path's buffer).
    pub(crate) followers_sent: Vec<f64>,
    /// e^{ϑⱼ} from the follower-mask pass (resilient with a follower mask).
    exp_theta: Vec<f64>,
    xi: Vec<f64>,
    v: Vec<f64>,
    /// Spread the per-follower loop over rayon's threads for large N.
    pub(crate) parallel: bool,
    /// Scratch of [`Kernel::jacobian`].
    jac_scratch: jacobian::JacScratch,
}

impl Kernel {
    /// `ty`, `slots` per follower: type index and (γᵃ, γᴼᴸ) offsets.
    ///
    /// # Errors
    /// [`crate::SimError::Study`] when the state is too large for 32-bit offsets.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        resilient: bool,
        layout: &super::Layout,
        s: &DMatrix<f64>,
        graph: &SignedDigraph,
        types: TypeTable,
        ty: &[u32],
        slots: &[(u32, u32)],
        attacks: AttackTable,
        leader_mask: Option<(f64, f64, f64, Vec<f64>)>,
        follower_mask: Option<(f64, f64, Vec<f64>)>,
    ) -> Result<Kernel, crate::SimError> {
        let l = layout.l;
        let n = layout.n_followers;
        if u32::try_from(layout.dim).is_err() {
            return Err(crate::SimError::Study {
                study: "closed loop",
                message: format!(
                    "state dimension {} exceeds the kernel's 32-bit offsets",
                    layout.dim
                ),
            });
        }
        let max_m = types.types.iter().map(|t| t.m).max().unwrap_or(0);
        let foll: Vec<Foll> = (0..n)
            .map(|i| {
                let degree = graph
                    .in_neighbours(i)
                    .iter()
                    .map(|&(_, a)| f64::abs(a))
                    .chain(graph.pinning_of(i).iter().map(|&(_, g)| f64::abs(g)))
                    .fold(0.0, |d, a| d + a);
                Foll {
                    degree,
                    x_off: layout.x[i] as u32,
                    ty: ty[i],
                    act: slots[i].0,
                    obs: slots[i].1,
                }
            })
            .collect();
        let mut sv = Vec::with_capacity(l * l);
        for r in 0..l {
            for c in 0..l {
                sv.push(s[(r, c)]);
            }
        }
        let masked_followers = follower_mask.is_some();
        Ok(Kernel {
            resilient,
            n,
            m_leaders: layout.n_leaders,
            l,
            zeta: layout.zeta,
            theta: layout.theta,
            rho: layout.rho,
            leaders: layout.leaders,
            s: sv,
            beta: vec![0.0; types.betas.len()],
            types,
            foll,
            gamma: vec![0.0; attacks.len],
            attacks,
            leader_mask,
            follower_mask,
            cache_t: f64::NAN,
            cache_ta: f64::NAN,
            leader_gain: 1.0,
            leader_decay: 0.0,
            follower_gain: 1.0,
            leaders_sent: vec![0.0; layout.n_leaders * l],
            followers_sent: if masked_followers {
                vec![0.0; n * l]
            } else {
                Vec::new()
            },
            exp_theta: if masked_followers && resilient {
                vec![0.0; n]
            } else {
                Vec::new()
            },
            xi: vec![0.0; GATHER_CHUNK * l],
            v: vec![0.0; max_m],
            parallel: true,
            jac_scratch: jacobian::JacScratch::default(),
        })
    }

    /// Forgets the per-t cache (the attack time cap changed).
    pub(crate) fn invalidate(&mut self) {
        self.cache_t = f64::NAN;
    }

    fn use_rayon(&self) -> bool {
        self.parallel && self.n >= PARALLEL_MIN
    }

    fn refresh(&mut self, t: f64, t_attack: f64) {
        if t == self.cache_t && t_attack == self.cache_ta {
            return;
        }
        // e^{−rate·t}, once per distinct rate.
        let mut memo: [(f64, f64); 3] = [(f64::NAN, 0.0); 3];
        let mut decay = |rate: f64| -> f64 {
            for &(r, v) in &memo {
                if r.to_bits() == rate.to_bits() {
                    return v;
                }
            }
            let v = (-rate * t).exp();
            memo.rotate_right(1);
            memo[0] = (rate, v);
            v
        };
        if let Some((phi, sigma, delta, _)) = &self.leader_mask {
            self.leader_gain = 1.0 + phi * decay(*sigma);
            self.leader_decay = decay(*delta);
        }
        if let Some((phi, sigma, _)) = &self.follower_mask {
            self.follower_gain = 1.0 + phi * decay(*sigma);
        }
        if self.resilient {
            for (b, &(c, bm)) in self.beta.iter_mut().zip(&self.types.betas) {
                *b = (-c * t * t).exp().max(bm);
            }
        }
        let par = self.use_rayon();
        self.attacks.eval_all(t_attack, &mut self.gamma, par);
        self.cache_t = t;
        self.cache_ta = t_attack;
    }

    /// Evaluates the closed loop's derivative; returns `false` when some
    /// entry of `dy` is not finite (the caller then takes the checked path).
    pub(crate) fn rhs(
        &mut self,
        graph: &SignedDigraph,
        t: f64,
        t_attack: f64,
        y: &[f64],
        dy: &mut [f64],
    ) -> bool {
        self.refresh(t, t_attack);
        let l = self.l;
        let s = &self.s;
        let par = self.use_rayon();
        // Sum of d − d over every derivative: 0 if all are finite, NaN otherwise.
        let mut chk = 0.0;

        // Leaders and their transmissions.
        let lead = &y[self.leaders..self.leaders + self.m_leaders * l];
        let dlead = &mut dy[self.leaders..self.leaders + self.m_leaders * l];
        for (xr, dxr) in lead.chunks_exact(l).zip(dlead.chunks_exact_mut(l)) {
            for (d, srow) in dxr.iter_mut().zip(s.chunks_exact(l)) {
                *d = dot(srow, xr);
                chk += fin(*d);
            }
        }
        let leaders_sent: &[f64] = match &self.leader_mask {
            Some((_, _, _, wp)) => {
                let (g, dec) = (self.leader_gain, self.leader_decay);
                for (o, x) in self
                    .leaders_sent
                    .chunks_exact_mut(l)
                    .zip(lead.chunks_exact(l))
                {
                    for ((o, &xk), &wk) in o.iter_mut().zip(x).zip(wp) {
                        *o = g * (xk + wk * dec);
                    }
                }
                &self.leaders_sent
            }
            None => lead,
        };
        let zetas = &y[self.zeta..self.zeta + self.n * l];
        let thetas = &y[self.theta..self.theta + self.n];
        let rhos = &y[self.rho..self.rho + self.n];
        let resilient = self.resilient;
        let followers_sent: &[f64] = match &self.follower_mask {
            Some((_, _, wp)) => {
                let g = self.follower_gain;
                let mask = |o: &mut [f64], et: &mut [f64], z: &[f64], th: &[f64]| {
                    if resilient {
                        for (((o, z), &th), e) in o
                            .chunks_exact_mut(l)
                            .zip(z.chunks_exact(l))
                            .zip(th)
                            .zip(et.iter_mut())
                        {
                            *e = th.exp();
                            let dec = exp_neg_from(*e, th);
                            for ((o, &zk), &wk) in o.iter_mut().zip(z).zip(wp) {
                                *o = g * (zk + wk * dec);
                            }
                        }
                    } else {
                        for ((o, z), &th) in o.chunks_exact_mut(l).zip(z.chunks_exact(l)).zip(th) {
                            let dec = (-th).exp();
                            for ((o, &zk), &wk) in o.iter_mut().zip(z).zip(wp) {
                                *o = g * (zk + wk * dec);
                            }
                        }
                    }
                };
                let et_len = if resilient { self.n } else { 0 };
                if par {
                    use rayon::prelude::*;
                    let chunk = self.n.div_ceil(rayon::current_num_threads().max(1) * 4);
                    if resilient {
                        self.followers_sent
                            .par_chunks_mut(chunk * l)
                            .zip(self.exp_theta.par_chunks_mut(chunk))
                            .zip(zetas.par_chunks(chunk * l))
                            .zip(thetas.par_chunks(chunk))
                            .for_each(|(((o, et), z), th)| mask(o, et, z, th));
                    } else {
                        self.followers_sent
                            .par_chunks_mut(chunk * l)
                            .zip(zetas.par_chunks(chunk * l))
                            .zip(thetas.par_chunks(chunk))
                            .for_each(|((o, z), th)| mask(o, &mut [], z, th));
                    }
                } else {
                    mask(
                        &mut self.followers_sent,
                        &mut self.exp_theta[..et_len],
                        zetas,
                        thetas,
                    );
                }
                &self.followers_sent
            }
            None => zetas,
        };

        let (dx_all, rest) = dy.split_at_mut(self.zeta);
        let (dzeta_all, rest) = rest.split_at_mut(self.n * l);
        let (dtheta_all, rest) = rest.split_at_mut(self.n);
        let drho_all = &mut rest[..self.n];
        let ctx = Ctx {
            resilient,
            l,
            s: &self.s,
            types: &self.types.types,
            data: &self.types.data,
            foll: &self.foll,
            graph,
            followers_sent,
            leaders_sent,
            gamma: &self.gamma,
            beta: &self.beta,
            exp_theta: &self.exp_theta,
            zetas,
            thetas,
            rhos,
            y,
        };
        let max_m = self.v.len();
        if par && l <= 32 && max_m <= 32 {
            // Contiguous blocks of followers; each writes only its own slices.
            // A fixed array of jobs on the stack: no allocation per RHS.
            const MAX_BLOCKS: usize = 256;
            type Job<'a> = (
                usize,
                usize,
                &'a mut [f64],
                &'a mut [f64],
                &'a mut [f64],
                &'a mut [f64],
            );
            let nblocks = (rayon::current_num_threads().max(1) * 4).min(MAX_BLOCKS);
            let per = self.n.div_ceil(nblocks);
            let mut jobs: [Option<Job<'_>>; MAX_BLOCKS] = std::array::from_fn(|_| None);
            let mut n_jobs = 0;
            let (mut dx_r, mut dz_r, mut dt_r, mut dr_r) =
                (dx_all, dzeta_all, dtheta_all, drho_all);
            let mut a0 = 0;
            while a0 < self.n {
                let a1 = (a0 + per).min(self.n);
                let last = &self.foll[a1 - 1];
                let x_len = last.x_off as usize + self.types.types[last.ty as usize].n
                    - self.foll[a0].x_off as usize;
                let (dx, r1) = std::mem::take(&mut dx_r).split_at_mut(x_len);
                let (dz, r2) = std::mem::take(&mut dz_r).split_at_mut((a1 - a0) * l);
                let (dt, r3) = std::mem::take(&mut dt_r).split_at_mut(a1 - a0);
                let (dr, r4) = std::mem::take(&mut dr_r).split_at_mut(a1 - a0);
                dx_r = r1;
                dz_r = r2;
                dt_r = r3;
                dr_r = r4;
                jobs[n_jobs] = Some((a0, a1, dx, dz, dt, dr));
                n_jobs += 1;
                a0 = a1;
            }
            use rayon::prelude::*;
            chk += jobs[..n_jobs]
                .par_iter_mut()
                .map(|job| {
                    let Some((a0, a1, dx, dz, dt, dr)) = job.take() else {
                        return 0.0;
                    };
                    let mut xbuf = [0.0; GATHER_CHUNK * 32];
                    let mut u = [0.0; 32];
                    ctx.agents_block(a0..a1, dx, dz, dt, dr, &mut xbuf, &mut u)
                })
                .sum::<f64>();
        } else {
            chk += ctx.agents_block(
                0..self.n,
                dx_all,
                dzeta_all,
                dtheta_all,
                drho_all,
                &mut self.xi,
                &mut self.v,
            );
        }
        chk == 0.0
    }

    /// Estimated bytes one evaluation at a new t moves to and from memory:
    /// every array the kernel reads counted once, every array it writes
    /// twice (write-allocate), gathers from in-neighbours not counted beyond
    /// the arrays themselves (a lower bound on the traffic).
    pub(crate) fn traffic_bytes(&self, graph: &SignedDigraph) -> usize {
        let f = 8usize;
        let n = self.n;
        let l = self.l;
        let dim = self.leaders + self.m_leaders * l;
        let edges: usize = (0..n).map(|i| graph.in_neighbours(i).len()).sum();
        let pins: usize = (0..n).map(|i| graph.pinning_of(i).len()).sum();
        let mut bytes = 0;
        // State read, derivative written.
        bytes += dim * f + 2 * dim * f;
        // Follower records, graph CSR (offsets and (index, weight) pairs).
        bytes += n * std::mem::size_of::<Foll>();
        bytes += 2 * (n + 1) * std::mem::size_of::<usize>() + (edges + pins) * 16;
        // Attack parameters (k, κ) read, values written then read.
        bytes += self.attacks.grouped_components() * 2 * f;
        bytes += self.attacks.len * f * 3;
        // Masked ζ and e^{ϑ}: written (2x), read back (1x); ζ and ϑ read
        // a second time by the mask pass.
        if self.follower_mask.is_some() {
            bytes += (n * l + self.exp_theta.len()) * f * 3;
            bytes += (n * l + n) * f;
        }
        // Shared type blocks (once).
        bytes += self.types.data.len() * f;
        bytes
    }
}

/// Followers whose ξ̆ are gathered ahead of their per-follower body.
pub(crate) const GATHER_CHUNK: usize = 64;

/// Below this many followers the RHS stays on one thread.
const PARALLEL_MIN: usize = 4096;
