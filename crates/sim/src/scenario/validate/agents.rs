//! The exosystem (S, R), the default gains and the followers and leaders
//! with their labels (followers 1..N, leaders N+1..N+M).

use nalgebra::{DMatrix, DVector};
use toml::Spanned;

use super::{Ctx, FollowerSpec, LeaderSpec};
use crate::scenario::ScenarioError;
use crate::scenario::raw::{self, RawMatrix};

/// The `[follower_type.NAME]` tables and the context their spans refer to.
pub(super) struct Types<'a> {
    pub(super) ctx: &'a Ctx<'a>,
    pub(super) types: &'a std::collections::BTreeMap<String, Spanned<raw::RawFollowerType>>,
}

/// The `[gains]` defaults (q, α, c) and β_min.
pub(super) struct Gains {
    pub(super) q: f64,
    pub(super) alpha: f64,
    pub(super) c: f64,
    pub(super) beta_min: f64,
}

impl Ctx<'_> {
    /// S (square, l × l) and R (z × l).
    pub(super) fn exosystem(
        &self,
        exo: &raw::RawExosystem,
    ) -> Result<(DMatrix<f64>, DMatrix<f64>), ScenarioError> {
        let s = self.matrix(&exo.s, "exosystem.S", None, None)?;
        if s.nrows() != s.ncols() {
            return Err(self.err(
                exo.s.span(),
                "exosystem.S",
                format!("matrix is {}×{}, expected square", s.nrows(), s.ncols()),
            ));
        }
        let l = s.nrows();
        let r = self.matrix(&exo.r, "exosystem.R", None, Some(l))?;
        Ok((s, r))
    }

    /// The `[gains]` table: defaults for the per-follower gains, and β_min.
    pub(super) fn gains(&self, gains: Option<&raw::RawGains>) -> Result<Gains, ScenarioError> {
        let default_q = match gains.and_then(|g| g.q.as_ref()) {
            Some(v) => self.positive(v, "gains.q")?,
            None => 1.0,
        };
        let default_alpha = match gains.and_then(|g| g.alpha.as_ref()) {
            Some(v) => self.positive(v, "gains.alpha")?,
            None => 1.0,
        };
        let default_c = match gains.and_then(|g| g.c.as_ref()) {
            Some(v) => self.positive(v, "gains.c")?,
            None => 0.1,
        };
        let beta_min = match gains.and_then(|g| g.beta_min.as_ref()) {
            Some(v) => {
                let b = self.finite(v, "gains.beta_min")?;
                if b < 0.0 {
                    return Err(self.err(
                        v.span(),
                        "gains.beta_min",
                        format!("is {b}: must be ≥ 0"),
                    ));
                }
                b
            }
            None => 0.0,
        };
        Ok(Gains {
            q: default_q,
            alpha: default_alpha,
            c: default_c,
            beta_min,
        })
    }

    /// The followers, ordered by id (ids 1..N, each once); `z` is the output
    /// dimension. `raw.follower` is not empty.
    pub(super) fn followers(
        &self,
        raw: &raw::RawScenario,
        gains: &Gains,
        z: usize,
    ) -> Result<Vec<FollowerSpec>, ScenarioError> {
        let n = raw.follower.len();
        let mut seen = vec![false; n];
        let types = Types {
            ctx: self,
            types: &raw.follower_type,
        };
        let mut followers = Vec::with_capacity(n);
        for (k, f) in raw.follower.iter().enumerate() {
            followers.push(self.follower(k, f, &types, gains, z, &mut seen)?);
        }
        // Ids 1..N are each given once: sorting puts them in label order.
        followers.sort_unstable_by_key(|f| f.id);
        Ok(followers)
    }

    /// The `k`-th follower entry (0-based, in file order) of N =
    /// `seen.len()`, whose id is then marked in `seen`; `types` are the
    /// `[follower_type.NAME]` tables with the context their spans refer to.
    pub(super) fn follower(
        &self,
        k: usize,
        f: &Spanned<raw::RawFollower>,
        types: &Types<'_>,
        gains: &Gains,
        z: usize,
        seen: &mut [bool],
    ) -> Result<FollowerSpec, ScenarioError> {
        let n = seen.len();
        let fr = f.get_ref();
        let id = *fr.id.get_ref();
        let label = format!("follower[{}]", k + 1);
        if id < 1 || id as usize > n {
            return Err(self.err(
                fr.id.span(),
                format!("{label}.id"),
                format!("is {id}: follower ids must be 1..{n} (N = {n} followers)"),
            ));
        }
        let idx = (id - 1) as usize;
        if seen[idx] {
            return Err(self.err(
                fr.id.span(),
                format!("{label}.id"),
                format!("follower {id} given twice"),
            ));
        }
        let ty: Option<&raw::RawFollowerType> = match &fr.type_name {
            Some(t) => Some(
                types
                    .types
                    .get(t.get_ref())
                    .map(Spanned::get_ref)
                    .ok_or_else(|| {
                        let known: Vec<&str> = types.types.keys().map(String::as_str).collect();
                        self.err(
                            t.span(),
                            format!("{label}.type"),
                            format!(
                                "unknown follower type `{}` (known: {})",
                                t.get_ref(),
                                known.join(", ")
                            ),
                        )
                    })?,
            ),
            None => None,
        };
        // Each matrix: the follower's own, else its type's; with its field
        // path and the context its span refers to.
        let type_name = fr.type_name.as_ref().map_or("", |t| t.get_ref().as_str());
        let pick = |own: &'_ Option<Spanned<RawMatrix>>,
                    of_type: Option<&'_ Option<Spanned<RawMatrix>>>,
                    name: &str| {
            match (own, of_type) {
                (Some(m), _) => Ok((m.clone(), format!("{label}.{name}"), false)),
                (None, Some(Some(m))) => {
                    Ok((m.clone(), format!("follower_type.{type_name}.{name}"), true))
                }
                _ => Err(self.err(
                    f.span(),
                    format!("{label}.{name}"),
                    format!(
                        "follower {id} has no matrix {name} (give it, or a `type` that has it)"
                    ),
                )),
            }
        };
        let ctx_of = |of_type: bool| if of_type { types.ctx } else { self };
        let (a_raw, a_field, a_ty) = pick(&fr.a, ty.map(|t| &t.a), "A")?;
        let a_ctx = ctx_of(a_ty);
        let a = a_ctx.matrix(&a_raw, &a_field, None, None)?;
        let ns = a.nrows();
        if a.ncols() != ns {
            return Err(a_ctx.err(
                a_raw.span(),
                a_field,
                format!("matrix is {}×{}, expected square", ns, a.ncols()),
            ));
        }
        let (b_raw, b_field, b_ty) = pick(&fr.b, ty.map(|t| &t.b), "B")?;
        let b_ctx = ctx_of(b_ty);
        let b = b_ctx.matrix(&b_raw, &b_field, Some(ns), None)?;
        let m = b.ncols();
        let (c_raw, c_field, c_ty) = pick(&fr.c, ty.map(|t| &t.c), "C")?;
        let c_ctx = ctx_of(c_ty);
        let c = c_ctx.matrix(&c_raw, &c_field, Some(z), Some(ns))?;
        let (q_raw, q_field, q_ty) = pick(&fr.q, ty.map(|t| &t.q), "Q")?;
        let q_ctx = ctx_of(q_ty);
        let q = q_ctx.matrix(&q_raw, &q_field, Some(ns), Some(ns))?;
        let (u_raw, u_field, u_ty) = pick(&fr.u, ty.map(|t| &t.u), "U")?;
        let u_ctx = ctx_of(u_ty);
        let u = u_ctx.matrix(&u_raw, &u_field, Some(m), Some(m))?;
        let x0 = DVector::from_vec(self.vector(&fr.x0, &format!("{label}.x0"), ns)?);
        let q_gain = match &fr.q_gain {
            Some(v) => self.positive(v, &format!("{label}.q_gain"))?,
            None => gains.q,
        };
        let alpha = match &fr.alpha {
            Some(v) => self.positive(v, &format!("{label}.alpha"))?,
            None => gains.alpha,
        };
        let c_gain = match &fr.c_gain {
            Some(v) => self.positive(v, &format!("{label}.c_gain"))?,
            None => gains.c,
        };
        seen[idx] = true;
        Ok(FollowerSpec {
            id: id as usize,
            type_name: fr.type_name.as_ref().map(|t| t.get_ref().clone()),
            a,
            b,
            c,
            q,
            u,
            x0,
            q_gain,
            alpha,
            c_gain,
            origins: [
                a_ctx.origin(a_raw.span(), a_field),
                b_ctx.origin(b_raw.span(), b_field),
                c_ctx.origin(c_raw.span(), c_field),
                q_ctx.origin(q_raw.span(), q_field),
                u_ctx.origin(u_raw.span(), u_field),
            ],
        })
    }

    /// The leaders, ordered by id (ids N+1..N+M, each once); `l` is the
    /// exosystem dimension.
    pub(super) fn leaders(
        &self,
        raw_leaders: &[Spanned<raw::RawLeader>],
        n: usize,
        l: usize,
    ) -> Result<Vec<LeaderSpec>, ScenarioError> {
        let m_leaders = raw_leaders.len();
        if m_leaders == 0 {
            return Err(self.err(
                0..0,
                "leader",
                "no [[leader]] given: at least one is needed",
            ));
        }
        let mut leaders: Vec<Option<LeaderSpec>> = vec![None; m_leaders];
        for (k, ld) in raw_leaders.iter().enumerate() {
            let lr = ld.get_ref();
            let id = *lr.id.get_ref();
            let label = format!("leader[{}]", k + 1);
            let lo = n as i64 + 1;
            let hi = (n + m_leaders) as i64;
            if id < lo || id > hi {
                return Err(self.err(
                    lr.id.span(),
                    format!("{label}.id"),
                    format!("is {id}: leader ids must be {lo}..{hi} (the paper numbers leaders after the N = {n} followers)"),
                ));
            }
            let idx = (id - lo) as usize;
            if leaders[idx].is_some() {
                return Err(self.err(
                    lr.id.span(),
                    format!("{label}.id"),
                    format!("leader {id} given twice"),
                ));
            }
            let x0 = DVector::from_vec(self.vector(&lr.x0, &format!("{label}.x0"), l)?);
            leaders[idx] = Some(LeaderSpec {
                id: id as usize,
                x0,
            });
        }
        let leaders: Vec<LeaderSpec> = leaders.into_iter().flatten().collect();
        Ok(leaders)
    }
}
