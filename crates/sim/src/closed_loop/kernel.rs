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
//!   dispatch per channel, values written contiguously. Other attack classes
//!   and sums keep their own [`AttackSignal`].
//!
//! Products exp(ϑ)·ξ and exp(ρ̂)·r are formed directly (the layer crates'
//! `exp_times` takes the same direct product whenever it is finite); e^{−ϑⱼ}
//! of the follower mask is 1/e^{ϑⱼ} (the e^{ϑⱼ} are then reused for the
//! coupling) whenever e^{ϑⱼ} is a normal number, else e^{−ϑⱼ} is evaluated as
//! before. When any derivative comes out non-finite the caller re-evaluates
//! through the layer crates, which either recover (log-space product) or
//! return their typed error: the kernel never changes a result beyond
//! rounding (≤ 1e-12 relative, `tests/kernel.rs`), only its cost.

use std::collections::HashMap;

use nalgebra::DMatrix;
use paboc_graph::SignedDigraph;
use paboc_plant::{Attack, AttackSignal, EuFdi};

/// One follower's hot record (24 bytes), in follower order.
#[derive(Debug, Clone, Copy)]
pub(super) struct Foll {
    /// d̄ᵢ = Σⱼ|aᵢⱼ| + Σ_r|g_ir|.
    degree: f64,
    /// Offset of xᵢ in the state.
    x_off: u32,
    /// Index into the type table.
    pub(super) ty: u32,
    /// Offsets of γᵃᵢ (mᵢ entries) and γᴼᴸᵢ (l entries) in the attack values
    /// (offset 0 is a block of zeros: unattacked).
    pub(super) act: u32,
    pub(super) obs: u32,
}

/// One distinct follower type: offsets of its matrices in [`TypeTable::data`].
#[derive(Debug, Clone)]
struct TypeK {
    n: usize,
    m: usize,
    /// A (n×n), B (n×m), K (m×n), H (m×l), BᵀP (m×n), BᵀPΠ (m×l), row-major.
    a: usize,
    b: usize,
    k: usize,
    h: usize,
    btp: usize,
    btp_pi: usize,
    q: f64,
    alpha: f64,
    /// Index into the distinct (c, β_min) pairs.
    beta: usize,
}

/// The matrices of one follower type, for [`TypeTable::insert`].
pub(super) struct TypeSpec<'a> {
    pub a: &'a DMatrix<f64>,
    pub b: &'a DMatrix<f64>,
    pub k: &'a DMatrix<f64>,
    pub h: &'a DMatrix<f64>,
    /// BᵀP and BᵀPΠ (resilient only).
    pub btp: Option<(DMatrix<f64>, DMatrix<f64>)>,
    pub q: f64,
    pub alpha: f64,
    pub c: f64,
    pub beta_min: f64,
}

/// Distinct follower types, deduplicated by the bit patterns of their
/// matrices and gains.
#[derive(Debug, Clone, Default)]
pub(super) struct TypeTable {
    types: Vec<TypeK>,
    data: Vec<f64>,
    betas: Vec<(f64, f64)>,
}

/// Finds followers with identical data: the key is the shapes and f64 bit
/// patterns of everything a follower's layer objects are built from.
#[derive(Debug, Default)]
pub(super) struct Dedup {
    map: HashMap<Vec<u64>, u32>,
    key: Vec<u64>,
}

impl Dedup {
    /// The type index of the follower built from `mats` and `scalars`, and
    /// whether it is new (then the caller builds its objects, in index order).
    pub(super) fn index(&mut self, mats: &[&DMatrix<f64>], scalars: &[f64]) -> (u32, bool) {
        self.key.clear();
        for m in mats {
            self.key.push(m.nrows() as u64);
            self.key.push(m.ncols() as u64);
            self.key.extend(m.iter().map(|v| v.to_bits()));
        }
        self.key.extend(scalars.iter().map(|v| v.to_bits()));
        if let Some(&t) = self.map.get(self.key.as_slice()) {
            return (t, false);
        }
        let t = u32::try_from(self.map.len()).unwrap_or(u32::MAX);
        self.map.insert(self.key.clone(), t);
        (t, true)
    }
}

fn push_row_major(data: &mut Vec<f64>, m: &DMatrix<f64>) -> usize {
    let off = data.len();
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            data.push(m[(r, c)]);
        }
    }
    off
}

impl TypeTable {
    /// Appends one type (its index is the previous [`TypeTable::len`]).
    pub(super) fn insert(&mut self, sp: &TypeSpec<'_>) {
        let (n, m) = (sp.a.nrows(), sp.b.ncols());
        let data = &mut self.data;
        let a = push_row_major(data, sp.a);
        let b = push_row_major(data, sp.b);
        let k = push_row_major(data, sp.k);
        let h = push_row_major(data, sp.h);
        let (btp, btp_pi) = match &sp.btp {
            Some((p, pp)) => (push_row_major(data, p), push_row_major(data, pp)),
            None => (0, 0),
        };
        let key = (sp.c.to_bits(), sp.beta_min.to_bits());
        let beta = match self
            .betas
            .iter()
            .position(|&(c, bm)| (c.to_bits(), bm.to_bits()) == key)
        {
            Some(p) => p,
            None => {
                self.betas.push((sp.c, sp.beta_min));
                self.betas.len() - 1
            }
        };
        self.types.push(TypeK {
            n,
            m,
            a,
            b,
            k,
            h,
            btp,
            btp_pi,
            q: sp.q,
            alpha: sp.alpha,
            beta,
        });
    }
}

/// Key of an EU-FDI group: window onset, end, time origin (bit patterns).
type GroupKey = (u64, Option<u64>, bool);

/// Where the attack values come from.
#[derive(Debug, Clone, Default)]
pub(super) struct AttackTable {
    /// EU-FDI groups: the signal (components of all its channels) and the
    /// offset of its component 0 in the value buffer; sorted by offset.
    groups: Vec<(EuFdi, usize)>,
    /// Other channels (other classes, sums): (offset, signal), sorted by offset.
    generic: Vec<(usize, AttackSignal)>,
    /// Length of the zero block at offset 0.
    zero_len: usize,
    /// Length of the value buffer.
    len: usize,
}

/// k, κ, onset, end, from-onset of one EU-FDI group under construction.
type GroupParts = (Vec<f64>, Vec<f64>, f64, Option<f64>, bool);

/// Builder of [`AttackTable`]: slots are first given group-local offsets,
/// turned into buffer offsets by [`AttackTableBuilder::finish`].
#[derive(Debug, Default)]
pub(super) struct AttackTableBuilder {
    keys: HashMap<GroupKey, usize>,
    groups: Vec<GroupParts>,
    generic: Vec<(usize, AttackSignal)>,
    generic_len: usize,
}

/// A slot before [`AttackTableBuilder::finish`].
#[derive(Debug, Clone, Copy)]
pub(super) enum Slot {
    None,
    Group(u32, u32),
    Generic(u32),
}

impl AttackTableBuilder {
    /// An EU-FDI channel k·e^{κτ} on [onset, end) (validated by the caller).
    pub(super) fn eu_fdi(
        &mut self,
        k: &[f64],
        kappa: &[f64],
        onset: f64,
        end: Option<f64>,
        from_onset: bool,
    ) -> Slot {
        let key = (onset.to_bits(), end.map(f64::to_bits), from_onset);
        let g = *self.keys.entry(key).or_insert_with(|| {
            self.groups
                .push((Vec::new(), Vec::new(), onset, end, from_onset));
            self.groups.len() - 1
        });
        let grp = &mut self.groups[g];
        let local = grp.0.len();
        grp.0.extend_from_slice(k);
        grp.1.extend_from_slice(kappa);
        Slot::Group(g as u32, local as u32)
    }

    /// Any other signal (evaluated through its own `eval`).
    pub(super) fn generic(&mut self, sig: AttackSignal) -> Slot {
        let local = self.generic_len;
        self.generic_len += sig.dim();
        self.generic.push((local, sig));
        Slot::Generic(local as u32)
    }

    /// The table and a function from slots to buffer offsets.
    ///
    /// # Errors
    /// A plant-crate error for an invalid window or vector; an offset
    /// overflow (more than 2³² attack components) as [`crate::SimError::Study`].
    pub(super) fn finish(
        self,
        zero_len: usize,
    ) -> Result<(AttackTable, impl Fn(Slot) -> u32), crate::SimError> {
        use paboc_plant::{TimeOrigin, Window};
        let mut bases = Vec::with_capacity(self.groups.len());
        let mut off = zero_len;
        let mut groups = Vec::with_capacity(self.groups.len());
        for (k, kappa, onset, end, from_onset) in self.groups {
            bases.push(off);
            let len = k.len();
            let origin = if from_onset {
                TimeOrigin::Onset
            } else {
                TimeOrigin::Absolute
            };
            let sig = EuFdi::new(k, kappa, Window::new(onset, end)?)?.with_time_origin(origin);
            groups.push((sig, off));
            off += len;
        }
        let generic_base = off;
        let generic: Vec<(usize, AttackSignal)> = self
            .generic
            .into_iter()
            .map(|(o, s)| (o + generic_base, s))
            .collect();
        let len = generic_base + self.generic_len;
        if u32::try_from(len).is_err() {
            return Err(crate::SimError::Study {
                study: "closed loop",
                message: format!("{len} attack components exceed the kernel's 32-bit offsets"),
            });
        }
        let to_off = move |s: Slot| -> u32 {
            match s {
                Slot::None => 0,
                Slot::Group(g, local) => (bases[g as usize] + local as usize) as u32,
                Slot::Generic(local) => (generic_base + local as usize) as u32,
            }
        };
        Ok((
            AttackTable {
                groups,
                generic,
                zero_len,
                len,
            },
            to_off,
        ))
    }
}

impl AttackTable {
    /// γ of the slot at `off` at time t into `out` (its length), through the
    /// plant crate's signals (the checked path). Offset 0: zeros.
    pub(super) fn eval_slot(&self, t: f64, off: u32, out: &mut [f64]) {
        let off = off as usize;
        if off < self.zero_len {
            out.fill(0.0);
            return;
        }
        let g = self.groups.partition_point(|(_, base)| *base <= off);
        if g > 0 {
            let (sig, base) = &self.groups[g - 1];
            if off < base + sig.dim() {
                for (j, o) in out.iter_mut().enumerate() {
                    *o = sig.component(t, off - base + j);
                }
                return;
            }
        }
        match self.generic.binary_search_by_key(&off, |(o, _)| *o) {
            Ok(p) => self.generic[p].1.eval(t, out),
            Err(_) => out.fill(0.0),
        }
    }

    /// All attack values at t into `vals` (length `self.len`), optionally on
    /// rayon's threads.
    fn eval_all(&self, t: f64, vals: &mut [f64], parallel: bool) {
        for (sig, base) in &self.groups {
            let blk = &mut vals[*base..*base + sig.dim()];
            if parallel {
                use rayon::prelude::*;
                let chunk = blk.len().div_ceil(rayon::current_num_threads().max(1) * 4);
                blk.par_chunks_mut(chunk.max(1))
                    .enumerate()
                    .for_each(|(c, o)| {
                        let j0 = c * chunk.max(1);
                        for (jj, o) in o.iter_mut().enumerate() {
                            *o = sig.component(t, j0 + jj);
                        }
                    });
            } else {
                sig.eval(t, blk);
            }
        }
        for (off, sig) in &self.generic {
            sig.eval(t, &mut vals[*off..*off + sig.dim()]);
        }
    }

    /// Number of f64 of attack parameters per component of the groups (k, κ)
    /// and their count, for the traffic estimate.
    fn grouped_components(&self) -> usize {
        self.groups.iter().map(|(s, _)| s.dim()).sum()
    }
}

/// 0 for a finite value, NaN for ±inf or NaN: summed over every derivative,
/// the total is 0 exactly when all are finite (no second pass over `dy`).
#[inline(always)]
#[allow(clippy::eq_op)]
fn fin(d: f64) -> f64 {
    d - d
}

/// Row-major dot product.
#[inline(always)]
fn dot(row: &[f64], v: &[f64]) -> f64 {
    let mut acc = 0.0;
    for (a, b) in row.iter().zip(v) {
        acc += a * b;
    }
    acc
}

/// ‖v‖ without intermediate overflow, as the controller crate computes it.
#[inline]
fn norm(v: &[f64]) -> f64 {
    let max = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if max == 0.0 || !max.is_finite() {
        return max;
    }
    max * v.iter().map(|x| (x / max) * (x / max)).sum::<f64>().sqrt()
}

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
#[derive(Debug, Clone)]
pub(super) struct Kernel {
    resilient: bool,
    n: usize,
    m_leaders: usize,
    l: usize,
    zeta: usize,
    theta: usize,
    rho: usize,
    leaders: usize,
    s: Vec<f64>,
    pub(super) types: TypeTable,
    pub(super) foll: Vec<Foll>,
    pub(super) attacks: AttackTable,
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
    pub(super) followers_sent: Vec<f64>,
    /// e^{ϑⱼ} from the follower-mask pass (resilient with a follower mask).
    exp_theta: Vec<f64>,
    xi: Vec<f64>,
    v: Vec<f64>,
    /// Spread the per-follower loop over rayon's threads for large N.
    pub(super) parallel: bool,
}

impl Kernel {
    /// `ty`, `slots` per follower: type index and (γᵃ, γᴼᴸ) offsets.
    ///
    /// # Errors
    /// [`crate::SimError::Study`] when the state is too large for 32-bit offsets.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn new(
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
        })
    }

    /// Forgets the per-t cache (the attack time cap changed).
    pub(super) fn invalidate(&mut self) {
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
    pub(super) fn rhs(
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
    pub(super) fn traffic_bytes(&self, graph: &SignedDigraph) -> usize {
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
const GATHER_CHUNK: usize = 64;

/// Below this many followers the RHS stays on one thread.
const PARALLEL_MIN: usize = 4096;

/// Read-only view of the kernel for one evaluation.
struct Ctx<'a> {
    resilient: bool,
    l: usize,
    s: &'a [f64],
    types: &'a [TypeK],
    data: &'a [f64],
    foll: &'a [Foll],
    graph: &'a SignedDigraph,
    followers_sent: &'a [f64],
    leaders_sent: &'a [f64],
    gamma: &'a [f64],
    beta: &'a [f64],
    exp_theta: &'a [f64],
    zetas: &'a [f64],
    thetas: &'a [f64],
    rhos: &'a [f64],
    y: &'a [f64],
}

impl Ctx<'_> {
    /// Followers `range`: `dx` starts at the first one's xᵢ, `dzeta`,
    /// `dtheta`, `drho` at its ζᵢ, ϑᵢ, ρ̂ᵢ. Returns Σ (d − d) over the
    /// derivatives written (0 when all are finite).
    #[allow(clippy::too_many_arguments)]
    fn agents_block(
        &self,
        range: std::ops::Range<usize>,
        dx_blk: &mut [f64],
        dzeta_blk: &mut [f64],
        dtheta_blk: &mut [f64],
        drho_blk: &mut [f64],
        xbuf: &mut [f64],
        v: &mut [f64],
    ) -> f64 {
        let l = self.l;
        let base_x = self.foll[range.start].x_off as usize;
        let first = range.start;
        let mut chk = 0.0;
        let (start, end) = (range.start, range.end);
        let ch = (xbuf.len() / l).clamp(1, GATHER_CHUNK);
        let mut c0 = start;
        while c0 < end {
            let c1 = (c0 + ch).min(end);
            // ξ̆ᵢ (eqs. 18, 21) for a chunk of followers first: a short loop of
            // independent gathers from random in-neighbours, so their cache
            // misses overlap instead of waiting behind the long per-follower body.
            for i in c0..c1 {
                let xi = &mut xbuf[(i - c0) * l..(i - c0 + 1) * l];
                xi.fill(0.0);
                for &(j, a) in self.graph.in_neighbours(i) {
                    for (o, &f) in xi.iter_mut().zip(&self.followers_sent[j * l..(j + 1) * l]) {
                        *o += a * f;
                    }
                }
                for &(r, g) in self.graph.pinning_of(i) {
                    for (o, &x) in xi.iter_mut().zip(&self.leaders_sent[r * l..(r + 1) * l]) {
                        *o += g * x;
                    }
                }
                let deg = self.foll[i].degree;
                for (o, &z) in xi.iter_mut().zip(&self.zetas[i * l..(i + 1) * l]) {
                    *o -= deg * z;
                }
            }
            chk += self.agents_body(
                c0..c1,
                first,
                base_x,
                &xbuf[..(c1 - c0) * l],
                &mut *dx_blk,
                &mut *dzeta_blk,
                &mut *dtheta_blk,
                &mut *drho_blk,
                &mut *v,
            );
            c0 = c1;
        }
        chk
    }

    /// The per-follower body for followers `range` with their ξ̆ in `xis`,
    /// specialised at compile time for the common dimensions.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn agents_body(
        &self,
        range: std::ops::Range<usize>,
        first: usize,
        base_x: usize,
        xis: &[f64],
        dx_blk: &mut [f64],
        dzeta_blk: &mut [f64],
        dtheta_blk: &mut [f64],
        drho_blk: &mut [f64],
        v: &mut [f64],
    ) -> f64 {
        let l = self.l;
        let mut chk = 0.0;
        let c0 = range.start;
        for i in range {
            let xi = &xis[(i - c0) * l..(i - c0 + 1) * l];
            let ty = &self.types[self.foll[i].ty as usize];
            let o = Out {
                dx: dx_blk,
                dzeta: dzeta_blk,
                dtheta: dtheta_blk,
                drho: drho_blk,
            };
            chk += match (ty.n, ty.m, l) {
                (2, 2, 2) => self.follower(Fixed::<2, 2, 2>, i, first, base_x, xi, o, v),
                (3, 2, 2) => self.follower(Fixed::<3, 2, 2>, i, first, base_x, xi, o, v),
                (n, m, l) => self.follower(Dyn { n, m, l }, i, first, base_x, xi, o, v),
            };
        }
        chk
    }

    /// One follower: observer, controller, plant. Returns Σ (d − d).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn follower<D: Dims>(
        &self,
        dims: D,
        i: usize,
        first: usize,
        base_x: usize,
        xi: &[f64],
        out: Out<'_>,
        v: &mut [f64],
    ) -> f64 {
        let l = dims.l();
        let s = &self.s[..l * l];
        let data = self.data;
        let have_et = !self.exp_theta.is_empty();
        let mut chk = 0.0;
        let fr = &self.foll[i];
        let ty = &self.types[fr.ty as usize];
        let li = i - first;
        let zeta = &self.zetas[i * l..(i + 1) * l];
        let xi = &xi[..l];
        let theta = self.thetas[i];
        let (dx_blk, dzeta_blk, dtheta_blk, drho_blk) = (out.dx, out.dzeta, out.dtheta, out.drho);
        // Observer.
        let go = &self.gamma[fr.obs as usize..fr.obs as usize + l];
        let dzeta = &mut dzeta_blk[li * l..(li + 1) * l];
        let coupling = if !self.resilient {
            theta
        } else if have_et {
            self.exp_theta[i]
        } else {
            theta.exp()
        };
        for (((d, srow), &g), &x) in dzeta
            .iter_mut()
            .zip(s.chunks_exact(l))
            .zip(go)
            .zip(xi.iter())
        {
            *d = (dot(srow, zeta) + g) + coupling * x;
            chk += fin(*d);
        }
        let dth = ty.q * xi.iter().map(|x| x * x).sum::<f64>();
        dtheta_blk[li] = dth;
        chk += fin(dth);

        // Controller and plant.
        let (n, m) = (dims.n(), dims.m());
        let x_off = fr.x_off as usize;
        let x = &self.y[x_off..x_off + n];
        let kmat = &data[ty.k..ty.k + m * n];
        let hmat = &data[ty.h..ty.h + m * l];
        let ga = &self.gamma[fr.act as usize..fr.act as usize + m];
        let u = &mut v[..m];
        if self.resilient {
            let btp = &data[ty.btp..ty.btp + m * n];
            let btp_pi = &data[ty.btp_pi..ty.btp_pi + m * l];
            for ((o, r1), r2) in u
                .iter_mut()
                .zip(btp.chunks_exact(n))
                .zip(btp_pi.chunks_exact(l))
            {
                let mut acc = 0.0;
                for (a, b) in r1.iter().zip(x) {
                    acc += a * b;
                }
                for (a, b) in r2.iter().zip(zeta) {
                    acc -= a * b;
                }
                *o = acc;
            }
            let nv = norm(u);
            let denom = nv + self.beta[ty.beta];
            let eg = self.rhos[i].exp();
            for ((o, kr), hr) in u
                .iter_mut()
                .zip(kmat.chunks_exact(n))
                .zip(hmat.chunks_exact(l))
            {
                let ratio = if *o == 0.0 { 0.0 } else { *o / denom };
                let gh = if ratio == 0.0 { 0.0 } else { eg * ratio };
                *o = (dot(kr, x) + dot(hr, zeta)) - gh;
            }
            let dr = ty.alpha * nv;
            drho_blk[li] = dr;
            chk += fin(dr);
        } else {
            for ((o, kr), hr) in u
                .iter_mut()
                .zip(kmat.chunks_exact(n))
                .zip(hmat.chunks_exact(l))
            {
                *o = dot(kr, x) + dot(hr, zeta);
            }
            drho_blk[li] = 0.0;
        }
        let amat = &data[ty.a..ty.a + n * n];
        let bmat = &data[ty.b..ty.b + n * m];
        let dx = &mut dx_blk[x_off - base_x..x_off - base_x + n];
        for ((d, ar), br) in dx
            .iter_mut()
            .zip(amat.chunks_exact(n))
            .zip(bmat.chunks_exact(m))
        {
            let mut acc = dot(ar, x);
            for ((b, &uk), &gk) in br.iter().zip(u.iter()).zip(ga) {
                acc += b * (uk + gk);
            }
            *d = acc;
            chk += fin(acc);
        }
        chk
    }
}

/// The output slices of one block of followers.
struct Out<'a> {
    dx: &'a mut [f64],
    dzeta: &'a mut [f64],
    dtheta: &'a mut [f64],
    drho: &'a mut [f64],
}

/// Dimensions (nᵢ, mᵢ, l) of one follower: compile-time for the common
/// cases (the loops unroll), run-time otherwise.
trait Dims: Copy {
    fn n(self) -> usize;
    fn m(self) -> usize;
    fn l(self) -> usize;
}

#[derive(Clone, Copy)]
struct Fixed<const N: usize, const M: usize, const L: usize>;

impl<const N: usize, const M: usize, const L: usize> Dims for Fixed<N, M, L> {
    #[inline(always)]
    fn n(self) -> usize {
        N
    }
    #[inline(always)]
    fn m(self) -> usize {
        M
    }
    #[inline(always)]
    fn l(self) -> usize {
        L
    }
}

#[derive(Clone, Copy)]
struct Dyn {
    n: usize,
    m: usize,
    l: usize,
}

impl Dims for Dyn {
    #[inline(always)]
    fn n(self) -> usize {
        self.n
    }
    #[inline(always)]
    fn m(self) -> usize {
        self.m
    }
    #[inline(always)]
    fn l(self) -> usize {
        self.l
    }
}
