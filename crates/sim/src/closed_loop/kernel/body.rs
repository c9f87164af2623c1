//! The per-follower body of the fused kernel, specialised at compile time for
//! the common dimensions.

use paboc_graph::SignedDigraph;

use super::tables::TypeK;
use super::{Foll, GATHER_CHUNK, dot, fin, norm};

/// Read-only view of the kernel for one evaluation.
pub(crate) struct Ctx<'a> {
    pub(crate) resilient: bool,
    pub(crate) l: usize,
    pub(crate) s: &'a [f64],
    pub(crate) types: &'a [TypeK],
    pub(crate) data: &'a [f64],
    pub(crate) foll: &'a [Foll],
    pub(crate) graph: &'a SignedDigraph,
    pub(crate) followers_sent: &'a [f64],
    pub(crate) leaders_sent: &'a [f64],
    pub(crate) gamma: &'a [f64],
    pub(crate) beta: &'a [f64],
    pub(crate) exp_theta: &'a [f64],
    pub(crate) zetas: &'a [f64],
    pub(crate) thetas: &'a [f64],
    pub(crate) rhos: &'a [f64],
    pub(crate) y: &'a [f64],
}

impl Ctx<'_> {
    /// Followers `range`: `dx` starts at the first one's xᵢ, `dzeta`,
    /// `dtheta`, `drho` at its ζᵢ, ϑᵢ, ρ̂ᵢ. Returns Σ (d − d) over the
    /// derivatives written (0 when all are finite).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn agents_block(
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
