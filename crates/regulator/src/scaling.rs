//! Scalings that make the structural tests independent of the units of the
//! states, inputs, outputs and time: diagonal balancing (Parlett–Reinsch),
//! Ruiz equilibration of a rectangular matrix, the symplectic balancing of a
//! Hamiltonian matrix, and the formatting of numbers in messages.
//!
//! Every scaling factor is a power of two, so applying it is exact in
//! floating point.
//!
//! References: B. N. Parlett and C. Reinsch, "Balancing a matrix for
//! calculation of eigenvalues and eigenvectors", Numer. Math. 13 (1969)
//! (LAPACK xGEBAL); D. Ruiz, "A scaling algorithm to equilibrate both rows and
//! columns norms in matrices", RAL-TR-2001-034 (2001); P. Benner, "Symplectic
//! balancing of Hamiltonian matrices", SIAM J. Sci. Comput. 22 (2001).

use nalgebra::{Complex, DMatrix};

/// Nearest power of two to `x > 0` (clamped to 2^±200).
pub(crate) fn pow2_near(x: f64) -> f64 {
    if !x.is_finite() || x <= 0.0 {
        return 1.0;
    }
    2f64.powi(x.log2().round().clamp(-200.0, 200.0) as i32)
}

/// Diagonal balancing of a square matrix (no permutations): returns d (powers
/// of two) such that D⁻¹MD, D = diag(d), has each row's and column's
/// off-diagonal 2-norm as close as possible. Rows/columns with a zero
/// off-diagonal part are left alone. At most 100 sweeps.
pub(crate) fn balance_diag(m: &DMatrix<f64>) -> Vec<f64> {
    let n = m.nrows();
    let mut a = m.clone();
    let mut d = vec![1.0; n];
    for _ in 0..100 {
        let mut changed = false;
        for i in 0..n {
            let c: f64 = (0..n)
                .filter(|&k| k != i)
                .map(|k| a[(k, i)].powi(2))
                .sum::<f64>()
                .sqrt();
            let r: f64 = (0..n)
                .filter(|&k| k != i)
                .map(|k| a[(i, k)].powi(2))
                .sum::<f64>()
                .sqrt();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let f = pow2_near((r / c).sqrt());
            if f == 1.0 || c * f + r / f >= 0.95 * (c + r) {
                continue;
            }
            // D⁻¹MD: column i times f, row i divided by f.
            for k in 0..n {
                a[(k, i)] *= f;
                a[(i, k)] /= f;
            }
            d[i] *= f;
            changed = true;
        }
        if !changed {
            break;
        }
    }
    d
}

/// D⁻¹MD for D = diag(d).
pub(crate) fn similarity(m: &DMatrix<f64>, d: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] * d[j] / d[i])
}

/// D⁻¹M (rows of M divided by d).
pub(crate) fn rows_div(m: &DMatrix<f64>, d: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] / d[i])
}

/// Columns of M each scaled (by a power of two) to a 2-norm in [s/√2, s√2];
/// zero columns stay zero.
pub(crate) fn columns_to(m: &DMatrix<f64>, s: f64) -> DMatrix<f64> {
    let mut out = m.clone();
    for j in 0..m.ncols() {
        let nj = m.column(j).norm();
        if nj > 0.0 {
            let f = pow2_near(s / nj);
            out.column_mut(j).scale_mut(f);
        }
    }
    out
}

/// Ruiz equilibration (∞-norm, powers of two) of a complex matrix: row and
/// column scalings r, c after which every non-zero row and column of
/// diag(r)·M·diag(c) has its largest modulus in [1/2, 2]. Rank is invariant
/// under such scalings, so a rank decision on the result does not depend on
/// the units of the rows and columns. At most 60 sweeps. Returns (the scaled
/// matrix, r, c).
pub(crate) fn ruiz(m: &DMatrix<Complex<f64>>) -> (DMatrix<Complex<f64>>, Vec<f64>, Vec<f64>) {
    let mut a = m.clone();
    let mut rs = vec![1.0; a.nrows()];
    let mut cs = vec![1.0; a.ncols()];
    for _ in 0..60 {
        let mut changed = false;
        for i in 0..a.nrows() {
            let r = (0..a.ncols()).map(|j| a[(i, j)].norm()).fold(0.0, f64::max);
            if r > 0.0 {
                let f = pow2_near(1.0 / r.sqrt());
                if f != 1.0 {
                    changed = true;
                    rs[i] *= f;
                    for j in 0..a.ncols() {
                        a[(i, j)] *= f;
                    }
                }
            }
        }
        for j in 0..a.ncols() {
            let c = (0..a.nrows()).map(|i| a[(i, j)].norm()).fold(0.0, f64::max);
            if c > 0.0 {
                let f = pow2_near(1.0 / c.sqrt());
                if f != 1.0 {
                    changed = true;
                    cs[j] *= f;
                    for i in 0..a.nrows() {
                        a[(i, j)] *= f;
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
    (a, rs, cs)
}

/// Symplectic balancing of the Hamiltonian H = [[A, −G], [−Q, −Aᵀ]] as in
/// SciPy's `solve_continuous_are` (Benner 2001): xGEBAL scaling of |H| with
/// its diagonal removed, then the nearest structure-preserving scaling
/// diag(D, D⁻¹), D = diag(d), d = 2^round((log₂ s₂ − log₂ s₁)/2). Returns d:
/// the CARE for (DAD⁻¹, DGD, D⁻¹QD⁻¹) has the solution D⁻¹PD⁻¹.
pub(crate) fn symplectic_balance(h: &DMatrix<f64>) -> Vec<f64> {
    let nn = h.nrows();
    let n = nn / 2;
    let mut m = h.map(f64::abs);
    for i in 0..nn {
        m[(i, i)] = 0.0;
    }
    let s = balance_diag(&m);
    (0..n)
        .map(|i| {
            let e = ((s[n + i].log2() - s[i].log2()) / 2.0).round();
            2f64.powi(e.clamp(-200.0, 200.0) as i32)
        })
        .collect()
}

/// A real number in compact scientific form (`1.23e-7`, `-4.5e3`, `0`).
pub(crate) fn sci(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let s = format!("{x:.3e}");
    // Trim trailing zeros of the mantissa: 1.200e3 -> 1.2e3, 1.000e0 -> 1e0.
    match s.split_once('e') {
        Some((mant, exp)) => {
            let mant = if mant.contains('.') {
                mant.trim_end_matches('0').trim_end_matches('.')
            } else {
                mant
            };
            format!("{mant}e{exp}")
        }
        None => s,
    }
}

/// A complex number in compact scientific form (`1e0`, `-2e-3 + 1.41e0i`).
pub(crate) fn sci_c(re: &f64, im: &f64) -> String {
    if *im == 0.0 {
        sci(*re)
    } else {
        let sign = if *im < 0.0 { '-' } else { '+' };
        format!("{} {sign} {}i", sci(*re), sci(im.abs()))
    }
}

/// A vector in compact scientific form.
pub(crate) fn sci_v(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|&x| sci(x)).collect();
    format!("[{}]", parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sci_is_compact() {
        assert_eq!(sci(1.3e-16), "1.3e-16");
        assert_eq!(sci(1.0), "1e0");
        assert_eq!(sci(-2500.0), "-2.5e3");
        assert_eq!(sci(0.0), "0");
        assert_eq!(sci_c(&0.0, &-1.5), "0 - 1.5e0i");
    }

    #[test]
    fn balancing_undoes_a_diagonal_similarity() {
        let m = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0]);
        let d0 = [1.0, 2f64.powi(30), 2f64.powi(-20)];
        let scaled = similarity(&m, &d0);
        let d = balance_diag(&scaled);
        let bal = similarity(&scaled, &d);
        // The balanced matrix has no entry far from the original magnitudes.
        assert!(bal.amax() < 1e3, "{bal}");
    }
}
