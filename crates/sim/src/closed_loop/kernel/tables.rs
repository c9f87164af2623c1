//! Flat tables of the fused kernel: distinct follower types and the attack
//! value table.

use std::collections::HashMap;

use nalgebra::DMatrix;
use paboc_plant::{Attack, EuFdi};

use crate::closed_loop::SharedAttack;

/// One distinct follower type: offsets of its matrices in [`TypeTable::data`].
#[derive(Debug, Clone)]
pub(crate) struct TypeK {
    pub(crate) n: usize,
    pub(crate) m: usize,
    /// A (n×n), B (n×m), K (m×n), H (m×l), BᵀP (m×n), BᵀPΠ (m×l), row-major.
    pub(crate) a: usize,
    pub(crate) b: usize,
    pub(crate) k: usize,
    pub(crate) h: usize,
    pub(crate) btp: usize,
    pub(crate) btp_pi: usize,
    pub(crate) q: f64,
    pub(crate) alpha: f64,
    /// Index into the distinct (c, β_min) pairs.
    pub(crate) beta: usize,
}

/// The matrices of one follower type, for [`TypeTable::insert`].
pub(crate) struct TypeSpec<'a> {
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
pub(crate) struct TypeTable {
    pub(crate) types: Vec<TypeK>,
    pub(crate) data: Vec<f64>,
    pub(crate) betas: Vec<(f64, f64)>,
}

/// Finds followers with identical data: the key is the shapes and f64 bit
/// patterns of everything a follower's layer objects are built from.
#[derive(Debug, Default)]
pub(crate) struct Dedup {
    map: HashMap<Vec<u64>, u32>,
    key: Vec<u64>,
}

impl Dedup {
    /// The type index of the follower built from `mats` and `scalars`, and
    /// whether it is new (then the caller builds its objects, in index order).
    pub(crate) fn index(&mut self, mats: &[&DMatrix<f64>], scalars: &[f64]) -> (u32, bool) {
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
    pub(crate) fn insert(&mut self, sp: &TypeSpec<'_>) {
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
#[derive(Clone, Default)]
pub(crate) struct AttackTable {
    /// EU-FDI groups: the signal (components of all its channels) and the
    /// offset of its component 0 in the value buffer; sorted by offset.
    pub(crate) groups: Vec<(EuFdi, usize)>,
    /// Other channels (other classes, sums, user attacks): (offset, signal),
    /// sorted by offset.
    pub(crate) generic: Vec<(usize, SharedAttack)>,
    /// Length of the value buffer.
    pub(crate) len: usize,
}

/// k, κ, onset, end, from-onset of one EU-FDI group under construction.
type GroupParts = (Vec<f64>, Vec<f64>, f64, Option<f64>, bool);

/// Builder of [`AttackTable`]: slots are first given group-local offsets,
/// turned into buffer offsets by [`AttackTableBuilder::finish`].
#[derive(Default)]
pub(crate) struct AttackTableBuilder {
    keys: HashMap<GroupKey, usize>,
    groups: Vec<GroupParts>,
    generic: Vec<(usize, SharedAttack)>,
    generic_len: usize,
}

/// A slot before [`AttackTableBuilder::finish`].
#[derive(Debug, Clone, Copy)]
pub(crate) enum Slot {
    None,
    Group(u32, u32),
    Generic(u32),
}

impl AttackTableBuilder {
    /// An EU-FDI channel k·e^{κτ} on [onset, end) (validated by the caller).
    pub(crate) fn eu_fdi(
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
    pub(crate) fn generic(&mut self, sig: SharedAttack) -> Slot {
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
    pub(crate) fn finish(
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
        let generic: Vec<(usize, SharedAttack)> = self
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
                len,
            },
            to_off,
        ))
    }
}

impl AttackTable {
    /// All attack values at t into `vals` (length `self.len`), optionally on
    /// rayon's threads.
    pub(crate) fn eval_all(&self, t: f64, vals: &mut [f64], parallel: bool) {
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
    pub(crate) fn grouped_components(&self) -> usize {
        self.groups.iter().map(|(s, _)| s.dim()).sum()
    }
}
