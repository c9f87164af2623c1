//! An iterative [`LinearSolver`] for large sparse iteration matrices: restarted GMRES(m),
//! right-preconditioned with an incomplete LU factorisation without fill (ILU(0)).
//!
//! For `M = shift·I − J` on the Jacobian's sparsity pattern (plus the diagonal),
//! [`IluGmres::factor`] computes `M ≈ L̃Ũ` keeping only the entries of M's own pattern
//! (Saad's IKJ variant, row by row on a CSR copy), and [`IluGmres::solve_in_place`] runs
//! GMRES on `M Ũ⁻¹L̃⁻¹ z = b`, `x = Ũ⁻¹L̃⁻¹ z`, with modified Gram–Schmidt and Givens rotations,
//! until the residual `‖b − Mx‖` (the Givens recurrence's value; the true residual is
//! recomputed at each restart) is `≤ tol·‖b‖` (default `tol = 10⁻¹⁰`, restart length 20, at most 400
//! iterations). The preconditioned basis vectors `Ũ⁻¹L̃⁻¹vⱼ` are kept, so the update
//! `x += Σ yⱼ Ũ⁻¹L̃⁻¹vⱼ` needs no further sweep. [`LinearSolver::solve_in_place_to`] (BDF's
//! inexact Newton solves) runs the same iteration on the weighted system
//! `D M D⁻¹ (Dx) = Db`, `D = diag(weights)`, and also stops once the weighted RMS residual
//! `‖D(b − Mx)‖/√n` is below the caller's tolerance (flexible-GMRES-style storage of the
//! preconditioned vectors: Saad §9.4.1). Memory is `O(nnz + m·n)` — no fill; the basis grows
//! only as far as the solves use it — and one iteration costs one sparse product and two
//! triangular sweeps over the pattern (32-bit column indices), so the cost per step grows
//! linearly with the number of unknowns where a direct LU's fill on an expander-like graph
//! does not.
//!
//! A solve that does not reach the tolerance within the iteration budget returns NaN in
//! every component: the integrators treat that like any non-finite stage (the step is
//! rejected and retried with a smaller `h`, where `shift·I − J` is better conditioned), and
//! [`IluGmres::failures`] counts it. A zero or non-finite ILU pivot is reported by
//! [`IluGmres::factor`] as [`SingularMatrix`] (the integrators then shrink the step).
//!
//! References: Y. Saad, M. H. Schultz, "GMRES: a generalized minimal residual algorithm for
//! solving nonsymmetric linear systems", SIAM J. Sci. Stat. Comput. 7 (1986) 856–869;
//! Y. Saad, *Iterative Methods for Sparse Linear Systems*, 2nd ed., SIAM 2003, §6.5 (GMRES),
//! §9.3 (right preconditioning), §10.3 (ILU(0), Algorithm 10.4).

use std::cell::{Cell, RefCell};

use crate::Jacobian;
use crate::jacobian::Storage;
use crate::linear::{LinearSolver, SingularMatrix};

/// Work vectors of one GMRES solve (allocated on the first solve, reused after).
#[derive(Debug, Default, Clone)]
struct Work {
    /// Krylov basis, up to `m·n` (grown on use).
    v: Vec<f64>,
    /// Preconditioned basis vectors `P⁻¹D⁻¹v_j`, up to `m·n` (grown on use).
    zs: Vec<f64>,
    /// Hessenberg matrix, column-major `(m + 1) × m`.
    h: Vec<f64>,
    cs: Vec<f64>,
    sn: Vec<f64>,
    g: Vec<f64>,
    y: Vec<f64>,
    w: Vec<f64>,
    x: Vec<f64>,
}

/// Restarted GMRES with an ILU(0) preconditioner; see the module docs.
#[derive(Debug, Clone)]
pub struct IluGmres {
    n: usize,
    /// CSR structure of `shift·I − J` (columns sorted in each row).
    row_ptr: Vec<usize>,
    /// Column of each entry (32-bit: a quarter less memory traffic in the sweeps, which are
    /// bound by it; [`LinearSolver::factor`] refuses larger systems as singular).
    col_idx: Vec<u32>,
    /// Position of each row's diagonal entry.
    diag: Vec<usize>,
    /// Values of `shift·I − J`.
    m_vals: Vec<f64>,
    /// ILU(0) factors on the same structure (L strictly lower, unit diagonal implied; U upper).
    ilu: Vec<f64>,
    /// For each stored Jacobian value (CSC order), its CSR position.
    from_jac: Vec<usize>,
    /// The Jacobian structure the above was built for.
    jac_col_ptr: Vec<usize>,
    jac_row_idx: Vec<usize>,
    marker: Vec<usize>,
    factored: bool,
    restart: usize,
    tol: f64,
    max_iter: usize,
    work: RefCell<Work>,
    iterations: Cell<u64>,
    solves: Cell<u64>,
    failures: Cell<u64>,
}

impl Default for IluGmres {
    fn default() -> Self {
        Self::new()
    }
}

impl IluGmres {
    /// Restart length 20, relative residual tolerance 10⁻¹⁰, at most 400 iterations per solve.
    pub fn new() -> Self {
        Self {
            n: 0,
            row_ptr: Vec::new(),
            col_idx: Vec::new(),
            diag: Vec::new(),
            m_vals: Vec::new(),
            ilu: Vec::new(),
            from_jac: Vec::new(),
            jac_col_ptr: Vec::new(),
            jac_row_idx: Vec::new(),
            marker: Vec::new(),
            factored: false,
            restart: 20,
            tol: 1e-10,
            max_iter: 400,
            work: RefCell::new(Work::default()),
            iterations: Cell::new(0),
            solves: Cell::new(0),
            failures: Cell::new(0),
        }
    }

    /// Sets the relative residual tolerance (`0 < tol < 1`; other values are ignored).
    #[must_use]
    pub fn tolerance(mut self, tol: f64) -> Self {
        if tol > 0.0 && tol < 1.0 {
            self.tol = tol;
        }
        self
    }

    /// Sets the restart length `m ≥ 1` and the iteration budget per solve `≥ m` (other
    /// values are ignored).
    #[must_use]
    pub fn restart(mut self, m: usize, max_iter: usize) -> Self {
        if m >= 1 && max_iter >= m {
            self.restart = m;
            self.max_iter = max_iter;
        }
        self
    }

    /// GMRES iterations over all solves so far.
    pub fn iterations(&self) -> u64 {
        self.iterations.get()
    }

    /// Solves so far.
    pub fn solves(&self) -> u64 {
        self.solves.get()
    }

    /// Solves that did not reach the tolerance (their result was NaN).
    pub fn failures(&self) -> u64 {
        self.failures.get()
    }

    /// Stored entries of `shift·I − J` (pattern plus diagonal).
    pub fn nnz(&self) -> usize {
        self.col_idx.len()
    }

    /// Builds the CSR structure of `shift·I − J` from the Jacobian's CSC structure.
    fn set_structure(&mut self, n: usize, col_ptr: &[usize], row_idx: &[usize]) {
        self.n = n;
        // Count entries per row, adding the diagonal where it is missing.
        let mut counts = vec![0usize; n];
        for c in 0..n {
            let rows = &row_idx[col_ptr[c]..col_ptr[c + 1]];
            for &r in rows {
                counts[r] += 1;
            }
            if rows.binary_search(&c).is_err() {
                counts[c] += 1;
            }
        }
        self.row_ptr.clear();
        self.row_ptr.reserve(n + 1);
        self.row_ptr.push(0);
        for &k in &counts {
            let last = *self.row_ptr.last().unwrap_or(&0);
            self.row_ptr.push(last + k);
        }
        let nnz = self.row_ptr[n];
        self.col_idx.clear();
        self.col_idx.resize(nnz, 0);
        let col = |c: usize| u32::try_from(c).expect("checked by factor: n ≤ u32::MAX");
        self.from_jac.clear();
        self.from_jac.resize(row_idx.len(), 0);
        // Columns in increasing order: each row's list comes out sorted.
        let mut fill: Vec<usize> = self.row_ptr[..n].to_vec();
        for c in 0..n {
            let (lo, hi) = (col_ptr[c], col_ptr[c + 1]);
            let rows = &row_idx[lo..hi];
            if rows.binary_search(&c).is_err() {
                // The missing diagonal: row c receives its entries in column order, and
                // this is column c.
                self.col_idx[fill[c]] = col(c);
                fill[c] += 1;
            }
            for (k, &r) in rows.iter().enumerate() {
                self.col_idx[fill[r]] = col(c);
                self.from_jac[lo + k] = fill[r];
                fill[r] += 1;
            }
        }
        self.diag.clear();
        self.diag.resize(n, 0);
        for (i, d) in self.diag.iter_mut().enumerate() {
            let cols = &self.col_idx[self.row_ptr[i]..self.row_ptr[i + 1]];
            *d = self.row_ptr[i] + cols.binary_search(&col(i)).unwrap_or(0);
        }
        self.m_vals.clear();
        self.m_vals.resize(nnz, 0.0);
        self.ilu.clear();
        self.ilu.resize(nnz, 0.0);
        self.marker.clear();
        self.marker.resize(n, usize::MAX);
        self.jac_col_ptr.clear();
        self.jac_col_ptr.extend_from_slice(col_ptr);
        self.jac_row_idx.clear();
        self.jac_row_idx.extend_from_slice(row_idx);
    }

    /// ILU(0) of `m_vals` into `ilu` (Saad, Algorithm 10.4).
    fn incomplete_lu(&mut self) -> Result<(), SingularMatrix> {
        let n = self.n;
        self.ilu.copy_from_slice(&self.m_vals);
        for i in 0..n {
            let (lo, hi) = (self.row_ptr[i], self.row_ptr[i + 1]);
            for p in lo..hi {
                self.marker[self.col_idx[p] as usize] = p;
            }
            for p in lo..self.diag[i] {
                let k = self.col_idx[p] as usize;
                let piv = self.ilu[self.diag[k]];
                let lik = self.ilu[p] / piv;
                self.ilu[p] = lik;
                if lik == 0.0 {
                    continue;
                }
                for q in self.diag[k] + 1..self.row_ptr[k + 1] {
                    let j = self.col_idx[q] as usize;
                    let pos = self.marker[j];
                    if pos != usize::MAX {
                        self.ilu[pos] -= lik * self.ilu[q];
                    }
                }
            }
            for p in lo..hi {
                self.marker[self.col_idx[p] as usize] = usize::MAX;
            }
            let d = self.ilu[self.diag[i]];
            if d == 0.0 || !d.is_finite() {
                return Err(SingularMatrix { column: i });
            }
        }
        Ok(())
    }

    /// `out = M·x`.
    fn apply_m(&self, x: &[f64], out: &mut [f64]) {
        for (o, w) in out.iter_mut().zip(self.row_ptr.windows(2)) {
            let (lo, hi) = (w[0], w[1]);
            *o = self.m_vals[lo..hi]
                .iter()
                .zip(&self.col_idx[lo..hi])
                .map(|(&a, &c)| a * x[c as usize])
                .sum();
        }
    }

    /// `v ← Ũ⁻¹L̃⁻¹v` in place.
    fn precondition(&self, v: &mut [f64]) {
        let n = self.n;
        for i in 0..n {
            let (lo, d) = (self.row_ptr[i], self.diag[i]);
            let s: f64 = self.ilu[lo..d]
                .iter()
                .zip(&self.col_idx[lo..d])
                .map(|(&a, &c)| a * v[c as usize])
                .sum();
            v[i] -= s;
        }
        for i in (0..n).rev() {
            let (d, hi) = (self.diag[i], self.row_ptr[i + 1]);
            let s: f64 = self.ilu[d + 1..hi]
                .iter()
                .zip(&self.col_idx[d + 1..hi])
                .map(|(&a, &c)| a * v[c as usize])
                .sum();
            v[i] = (v[i] - s) / self.ilu[d];
        }
    }

    /// GMRES on `D·M·D⁻¹ (D x) = D b` with `D = diag(weights)` (identity without weights),
    /// right-preconditioned: it minimises the weighted residual `‖D(b − Mx)‖₂` and stops
    /// when that is `≤ max(tol·‖D b‖₂, abs_rms·√n)`. `rhs` becomes `x` (NaN when the budget
    /// ran out first).
    fn gmres(&self, rhs: &mut [f64], weights: Option<&[f64]>, abs_rms: f64) {
        let n = self.n;
        self.solves.set(self.solves.get() + 1);
        let mut guard = self.work.borrow_mut();
        let wk = &mut *guard;
        let m = self.restart;
        if wk.h.len() != (m + 1) * m || wk.w.len() != n {
            // The Krylov vectors `v` and their preconditioned images `zs` grow as far as the
            // solves use them (most stop after a few iterations).
            wk.v.clear();
            wk.zs.clear();
            wk.h = vec![0.0; (m + 1) * m];
            wk.cs = vec![0.0; m];
            wk.sn = vec![0.0; m];
            wk.g = vec![0.0; m + 1];
            wk.y = vec![0.0; m];
            wk.w = vec![0.0; n];
            wk.x = vec![0.0; n];
        }
        let scale = |v: &mut [f64]| {
            if let Some(d) = weights {
                for (a, &di) in v.iter_mut().zip(d) {
                    *a *= di;
                }
            }
        };
        // Weighted right-hand side D·b.
        wk.w.copy_from_slice(rhs);
        scale(&mut wk.w);
        let bnorm = norm(&wk.w);
        if bnorm == 0.0 {
            rhs.fill(0.0);
            return;
        }
        if !bnorm.is_finite() || !self.factored {
            rhs.fill(f64::NAN);
            return;
        }
        #[allow(clippy::cast_precision_loss, reason = "a dimension")]
        let target = (self.tol * bnorm).max(abs_rms * (n as f64).sqrt());
        wk.x.fill(0.0);
        let mut used = 0usize;
        // r₀ = D b (x₀ = 0).
        let mut beta = bnorm;
        let mut converged = false;
        while used < self.max_iter {
            let Work {
                v,
                zs,
                h,
                cs,
                sn,
                g,
                y,
                w,
                x,
            } = &mut *wk;
            if v.len() < n {
                v.resize(n, 0.0);
            }
            for (vi, &wi) in v[..n].iter_mut().zip(w.iter()) {
                *vi = wi / beta;
            }
            g.fill(0.0);
            g[0] = beta;
            let mut k_done = 0;
            for j in 0..m {
                // z_j = P⁻¹D⁻¹v_j (kept for the update), w = D·M·z_j.
                if zs.len() < (j + 1) * n {
                    zs.resize((j + 1) * n, 0.0);
                }
                let zj = &mut zs[j * n..(j + 1) * n];
                zj.copy_from_slice(&v[j * n..(j + 1) * n]);
                if let Some(d) = weights {
                    for (a, &di) in zj.iter_mut().zip(d) {
                        *a /= di;
                    }
                }
                self.precondition(zj);
                self.apply_m(zj, w);
                scale(w);
                // Modified Gram–Schmidt.
                for i in 0..=j {
                    let vi = &v[i * n..(i + 1) * n];
                    let hij: f64 = vi.iter().zip(w.iter()).map(|(a, b)| a * b).sum();
                    h[j * (m + 1) + i] = hij;
                    for (wk, &a) in w.iter_mut().zip(vi) {
                        *wk -= hij * a;
                    }
                }
                let hn = norm(w);
                h[j * (m + 1) + j + 1] = hn;
                if hn > 0.0 && j + 1 < m {
                    if v.len() < (j + 2) * n {
                        v.resize((j + 2) * n, 0.0);
                    }
                    let (_, rest) = v.split_at_mut((j + 1) * n);
                    for (o, &a) in rest[..n].iter_mut().zip(w.iter()) {
                        *o = a / hn;
                    }
                }
                // Apply the previous rotations, then a new one to zero h[j+1, j].
                let col = &mut h[j * (m + 1)..(j + 1) * (m + 1)];
                for i in 0..j {
                    let t = cs[i] * col[i] + sn[i] * col[i + 1];
                    col[i + 1] = -sn[i] * col[i] + cs[i] * col[i + 1];
                    col[i] = t;
                }
                let r = col[j].hypot(col[j + 1]);
                let (c, s) = if r == 0.0 {
                    (1.0, 0.0)
                } else {
                    (col[j] / r, col[j + 1] / r)
                };
                cs[j] = c;
                sn[j] = s;
                col[j] = r;
                col[j + 1] = 0.0;
                g[j + 1] = -s * g[j];
                g[j] *= c;
                used += 1;
                k_done = j + 1;
                if g[j + 1].abs() <= target || hn == 0.0 || used >= self.max_iter {
                    break;
                }
            }
            // y = H⁻¹g (upper triangular k × k), x += Σ y_i z_i (= P⁻¹D⁻¹·V y: no further
            // preconditioner sweep).
            for i in (0..k_done).rev() {
                let mut acc = g[i];
                for l in i + 1..k_done {
                    acc -= h[l * (m + 1) + i] * y[l];
                }
                let d = h[i * (m + 1) + i];
                y[i] = if d == 0.0 { 0.0 } else { acc / d };
            }
            for (i, &yi) in y[..k_done].iter().enumerate() {
                for (o, &a) in x.iter_mut().zip(&zs[i * n..(i + 1) * n]) {
                    *o += yi * a;
                }
            }
            // Converged by the recurrence's residual |g_k| (exact in exact arithmetic, and
            // far from rounding at tol = 1e-10): done without another product.
            if g[k_done].abs() <= target {
                converged = true;
                break;
            }
            // Restart from the true residual r = D(b − M x) (guards against the
            // recurrence's drift).
            self.apply_m(x, w);
            for (o, &b) in w.iter_mut().zip(rhs.iter()) {
                *o = b - *o;
            }
            scale(w);
            beta = norm(w);
            if beta <= target {
                converged = true;
                break;
            }
            if !beta.is_finite() {
                break;
            }
        }
        self.iterations.set(self.iterations.get() + used as u64);
        if converged {
            rhs.copy_from_slice(&wk.x);
        } else {
            self.failures.set(self.failures.get() + 1);
            rhs.fill(f64::NAN);
        }
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

impl LinearSolver for IluGmres {
    fn factor(&mut self, jac: &Jacobian, shift: f64) -> Result<(), SingularMatrix> {
        self.factored = false;
        let n = jac.dim();
        if u32::try_from(n).is_err() {
            // 32-bit column indices: more than 4·10⁹ unknowns are out of reach.
            return Err(SingularMatrix { column: 0 });
        }
        match &jac.storage {
            Storage::Sparse {
                col_ptr,
                row_idx,
                values,
                ..
            } => {
                if self.n != n
                    || self.jac_col_ptr.as_slice() != col_ptr.as_slice()
                    || self.jac_row_idx.as_slice() != row_idx.as_slice()
                {
                    self.set_structure(n, col_ptr, row_idx);
                }
                self.m_vals.fill(0.0);
                for (&pos, &v) in self.from_jac.iter().zip(values) {
                    self.m_vals[pos] = -v;
                }
            }
            Storage::Dense(m) => {
                // A dense Jacobian (no pattern declared): its full structure.
                if self.n != n || self.jac_row_idx.len() != n * n {
                    let col_ptr: Vec<usize> = (0..=n).map(|c| c * n).collect();
                    let row_idx: Vec<usize> = (0..n * n).map(|k| k % n).collect();
                    self.set_structure(n, &col_ptr, &row_idx);
                }
                for (k, &pos) in self.from_jac.iter().enumerate() {
                    self.m_vals[pos] = -m[(k % n, k / n)];
                }
            }
        }
        for &d in &self.diag {
            self.m_vals[d] += shift;
        }
        if !shift.is_finite() || self.m_vals.iter().any(|v| !v.is_finite()) {
            return Err(SingularMatrix { column: 0 });
        }
        self.incomplete_lu()?;
        self.factored = true;
        Ok(())
    }

    fn solve_in_place(&self, rhs: &mut [f64]) {
        self.gmres(rhs, None, 0.0);
    }

    fn solve_in_place_to(&self, rhs: &mut [f64], weights: &[f64], tol: f64) {
        if weights.len() == self.n && weights.iter().all(|w| w.is_finite() && *w > 0.0) {
            self.gmres(rhs, Some(weights), tol.max(0.0));
        } else {
            self.gmres(rhs, None, 0.0);
        }
    }

    fn prefers_sparse(&self) -> bool {
        true
    }

    fn iterations(&self) -> u64 {
        self.iterations.get()
    }

    fn failed_solves(&self) -> u64 {
        self.failures.get()
    }
}
