//! The dynamics capability trait and the two linear plants of the paper:
//! heterogeneous LTI followers and the leader exosystem.

use nalgebra::{DMatrix, DVector, DVectorView, DVectorViewMut};

use crate::PlantError;

/// State, input and output dimensions of a [`Dynamics`] model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Dims {
    /// Number of states n (length of `x` and `dx`).
    pub states: usize,
    /// Number of inputs m (length of `u`); 0 for autonomous systems.
    pub inputs: usize,
    /// Number of outputs p (length of `y`).
    pub outputs: usize,
}

/// A continuous-time state-space model ẋ = f(t, x, u), y = g(x).
///
/// This is the capability the integrators of `paboc-sim` need: dimensions, the
/// right-hand side written into a caller's buffer, and the output map. The
/// model may be nonlinear and time-varying (an averaged buck converter with
/// saturated duty cycle and PI loops has states `[i_L, v_C, ∫e_v, ∫e_i]`,
/// inputs `[v_secondary, i_load]` and fits as is); linear models can also
/// provide their state Jacobian for implicit (stiff) integrators.
///
/// # Contract
/// - `derivative` and `output` never allocate and are pure functions of
///   their arguments.
/// - Slice lengths must equal the dimensions (`x.len() == dx.len() == n`,
///   `u.len() == m`, `y.len() == p`). This is checked with `debug_assert!`;
///   in release builds a mismatch may panic on an out-of-bounds index.
///
/// The trait is object safe: `Box<dyn Dynamics>` works.
pub trait Dynamics {
    /// Number of states n.
    /// See the examples on [`LtiFollower::new`] and [`Exosystem::new`].
    fn n_states(&self) -> usize;
    /// Number of inputs m (0 for an autonomous system such as the exosystem).
    /// See the examples on [`LtiFollower::new`] and [`Exosystem::new`].
    fn n_inputs(&self) -> usize;
    /// Number of outputs p.
    /// See the examples on [`LtiFollower::new`] and [`Exosystem::new`].
    fn n_outputs(&self) -> usize;

    /// The three dimensions at once.
    /// See the examples on [`LtiFollower::new`] and [`Exosystem::new`].
    fn dims(&self) -> Dims {
        Dims {
            states: self.n_states(),
            inputs: self.n_inputs(),
            outputs: self.n_outputs(),
        }
    }

    /// Writes ẋ = f(t, x, u) into `dx`.
    /// See the examples on [`LtiFollower::new`] and [`Exosystem::new`].
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]);

    /// Writes y = g(x) into `y`.
    /// See the examples on [`LtiFollower::new`] and [`Exosystem::new`].
    fn output(&self, x: &[f64], y: &mut [f64]);

    /// Writes the state Jacobian ∂f/∂x (n × n, row-major: `jac[i * n + j] =
    /// ∂f_i/∂x_j`) into `jac` and returns `true`, or returns `false` (the
    /// default) if the model does not provide it; the caller then uses
    /// finite differences.
    /// See the examples on [`LtiFollower::new`] and [`Exosystem::new`].
    fn state_jacobian(&self, t: f64, x: &[f64], u: &[f64], jac: &mut [f64]) -> bool {
        let _ = (t, x, u, jac);
        false
    }
}

impl<D: Dynamics + ?Sized> Dynamics for &D {
    fn n_states(&self) -> usize {
        (**self).n_states()
    }
    fn n_inputs(&self) -> usize {
        (**self).n_inputs()
    }
    fn n_outputs(&self) -> usize {
        (**self).n_outputs()
    }
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        (**self).derivative(t, x, u, dx)
    }
    fn output(&self, x: &[f64], y: &mut [f64]) {
        (**self).output(x, y)
    }
    fn state_jacobian(&self, t: f64, x: &[f64], u: &[f64], jac: &mut [f64]) -> bool {
        (**self).state_jacobian(t, x, u, jac)
    }
}

impl<D: Dynamics + ?Sized> Dynamics for Box<D> {
    fn n_states(&self) -> usize {
        (**self).n_states()
    }
    fn n_inputs(&self) -> usize {
        (**self).n_inputs()
    }
    fn n_outputs(&self) -> usize {
        (**self).n_outputs()
    }
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        (**self).derivative(t, x, u, dx)
    }
    fn output(&self, x: &[f64], y: &mut [f64]) {
        (**self).output(x, y)
    }
    fn state_jacobian(&self, t: f64, x: &[f64], u: &[f64], jac: &mut [f64]) -> bool {
        (**self).state_jacobian(t, x, u, jac)
    }
}

/// Rejects a matrix with a NaN or infinite entry, naming the entry (0-based).
fn check_finite(name: &'static str, m: &DMatrix<f64>) -> Result<(), PlantError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let v = m[(i, j)];
            if !v.is_finite() {
                return Err(PlantError::NonFiniteMatrix {
                    matrix: name,
                    row: i,
                    col: j,
                    value: v,
                });
            }
        }
    }
    Ok(())
}

fn check_shape(
    name: &'static str,
    m: &DMatrix<f64>,
    rows: Option<usize>,
    cols: Option<usize>,
    expected: impl FnOnce() -> String,
) -> Result<(), PlantError> {
    let bad_rows = rows.is_some_and(|r| r != m.nrows());
    let bad_cols = cols.is_some_and(|c| c != m.ncols());
    if bad_rows || bad_cols || m.nrows() == 0 || m.ncols() == 0 {
        return Err(PlantError::Shape {
            matrix: name,
            rows: m.nrows(),
            cols: m.ncols(),
            expected: expected(),
        });
    }
    Ok(())
}

/// `out = M v` (`beta = 0`) or `out += M v` (`beta = 1`) through nalgebra's
/// gemv on views of the caller's slices: no allocation. Measured faster than
/// hand-written column loops for the plants of the paper: a 2×2 follower
/// right-hand side A x + B u takes about 8 ns against 10 ns (3×3: 14 ns
/// against 18 ns; thread CPU time, release build).
#[inline]
fn gemv(m: &DMatrix<f64>, v: &[f64], beta: f64, out: &mut [f64]) {
    let v = DVectorView::from_slice(v, m.ncols());
    let mut out = DVectorViewMut::from_slice(out, m.nrows());
    out.gemv(1.0, m, &v, beta);
}

/// Writes a column-major square matrix into a row-major buffer.
fn write_row_major(m: &DMatrix<f64>, out: &mut [f64]) {
    let n = m.nrows();
    for i in 0..n {
        for j in 0..m.ncols() {
            out[i * m.ncols() + j] = m[(i, j)];
        }
    }
    debug_assert!(out.len() == n * m.ncols());
}

/// A heterogeneous LTI follower of the paper (eq. 2):
/// ẋᵢ = Aᵢxᵢ + Bᵢ(uᵢ + γᵃᵢ), yᵢ = Cᵢxᵢ.
///
/// [`Dynamics::derivative`] takes the input that reaches the actuator; under an
/// actuator attack pass uᵢ + γᵃᵢ, or call [`LtiFollower::derivative_attacked`]
/// with the two separately.
#[derive(Debug, Clone, PartialEq)]
pub struct LtiFollower {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
}

impl LtiFollower {
    /// A follower from A (n × n), B (n × m) and C (p × n).
    ///
    /// # Errors
    /// [`PlantError::Shape`] naming the first matrix whose shape is wrong
    /// (empty matrices included), [`PlantError::NonFiniteMatrix`] naming a NaN
    /// or infinite entry.
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_plant::{Dims, Dynamics, LtiFollower};
    ///
    /// // Follower 1 of the case study.
    /// let a = DMatrix::from_row_slice(2, 2, &[-2.0, 1.0, 0.0, -3.0]);
    /// let c = DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 1.0, 0.5]);
    /// let f = LtiFollower::new(a.clone(), DMatrix::identity(2, 2), c.clone())?;
    /// assert_eq!((f.a(), f.c(), f.b()[(1, 1)]), (&a, &c, 1.0));
    /// assert_eq!(f.dims(), Dims { states: 2, inputs: 2, outputs: 2 });
    /// assert_eq!((f.n_states(), f.n_inputs(), f.n_outputs()), (2, 2, 2));
    ///
    /// // ẋ = Ax + Bu at x = (1, −1), u = (0.5, 0): (−3 + 0.5, 3).
    /// let (x, u, gamma) = ([1.0, -1.0], [0.5, 0.0], [0.25, -1.0]);
    /// let mut dx = [0.0; 2];
    /// f.derivative(0.0, &x, &u, &mut dx);
    /// assert_eq!(dx, [-2.5, 3.0]);
    /// // Under an actuator attack γᵃ: ẋ = Ax + B(u + γᵃ), equal to feeding u + γᵃ.
    /// let mut dx_att = [0.0; 2];
    /// f.derivative_attacked(&x, &u, &gamma, &mut dx_att);
    /// f.derivative(0.0, &x, &[0.75, -1.0], &mut dx);
    /// assert!(dx.iter().zip(&dx_att).all(|(p, q)| (p - q).abs() < 1e-15));
    /// // y = Cx, and the Jacobian is A (row-major).
    /// let mut y = [0.0; 2];
    /// f.output(&x, &mut y);
    /// assert_eq!(y, [-0.5, 0.5]);
    /// let mut jac = [0.0; 4];
    /// assert!(f.state_jacobian(0.0, &x, &u, &mut jac));
    /// assert_eq!(jac, [-2.0, 1.0, 0.0, -3.0]);
    ///
    /// // B with the wrong number of rows is rejected, naming it.
    /// assert!(LtiFollower::new(a, DMatrix::identity(3, 1), c).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>, c: DMatrix<f64>) -> Result<Self, PlantError> {
        let n = a.nrows();
        check_shape("A", &a, None, Some(n), || "n × n (square)".to_string())?;
        check_shape("B", &b, Some(n), None, || {
            format!("{n} × m (n = {n} rows, as A; m ≥ 1)")
        })?;
        check_shape("C", &c, None, Some(n), || {
            format!("p × {n} (n = {n} columns, as A; p ≥ 1)")
        })?;
        check_finite("A", &a)?;
        check_finite("B", &b)?;
        check_finite("C", &c)?;
        Ok(Self { a, b, c })
    }

    /// The state matrix A.
    /// See the example on [`LtiFollower::new`].
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }
    /// The input matrix B.
    /// See the example on [`LtiFollower::new`].
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }
    /// The output matrix C.
    /// See the example on [`LtiFollower::new`].
    pub fn c(&self) -> &DMatrix<f64> {
        &self.c
    }

    /// Writes ẋ = Ax + B(u + γᵃ) into `dx`, with the controller's input `u`
    /// and the actuator attack `gamma` given separately (no allocation;
    /// computed as Ax + Bu + Bγᵃ, equal to the plain form up to rounding).
    /// See the example on [`LtiFollower::new`].
    ///
    /// Slice lengths: `x`, `dx`: n; `u`, `gamma`: m (debug-asserted).
    #[inline]
    pub fn derivative_attacked(&self, x: &[f64], u: &[f64], gamma: &[f64], dx: &mut [f64]) {
        let n = self.a.nrows();
        let m = self.b.ncols();
        debug_assert_eq!(x.len(), n, "x has the wrong length");
        debug_assert_eq!(dx.len(), n, "dx has the wrong length");
        debug_assert_eq!(u.len(), m, "u has the wrong length");
        debug_assert_eq!(gamma.len(), m, "gamma has the wrong length");
        gemv(&self.a, x, 0.0, dx);
        gemv(&self.b, u, 1.0, dx);
        gemv(&self.b, gamma, 1.0, dx);
    }
}

impl Dynamics for LtiFollower {
    fn n_states(&self) -> usize {
        self.a.nrows()
    }
    fn n_inputs(&self) -> usize {
        self.b.ncols()
    }
    fn n_outputs(&self) -> usize {
        self.c.nrows()
    }

    /// ẋ = Ax + Bu (pass u + γᵃ for an attacked actuator); time-invariant.
    #[inline]
    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let n = self.a.nrows();
        debug_assert_eq!(x.len(), n, "x has the wrong length");
        debug_assert_eq!(dx.len(), n, "dx has the wrong length");
        debug_assert_eq!(u.len(), self.b.ncols(), "u has the wrong length");
        gemv(&self.a, x, 0.0, dx);
        gemv(&self.b, u, 1.0, dx);
    }

    /// y = Cx.
    #[inline]
    fn output(&self, x: &[f64], y: &mut [f64]) {
        debug_assert_eq!(x.len(), self.a.nrows(), "x has the wrong length");
        debug_assert_eq!(y.len(), self.c.nrows(), "y has the wrong length");
        gemv(&self.c, x, 0.0, y);
    }

    /// ∂f/∂x = A.
    fn state_jacobian(&self, _t: f64, _x: &[f64], _u: &[f64], jac: &mut [f64]) -> bool {
        debug_assert_eq!(jac.len(), self.a.len(), "jac has the wrong length");
        write_row_major(&self.a, jac);
        true
    }
}

/// Largest ‖S‖₁·|t| accepted by [`Exosystem::state_at`]: beyond it the
/// scaling-and-squaring matrix exponential needs more than ~20 squarings and
/// its relative error (≈ ε·‖St‖) is no longer useful.
pub const MAX_EXP_NORM: f64 = 1.0e6;

/// The leader's command generator (exosystem, eq. 1): ẋ_r = S x_r,
/// y_r = R x_r. It has no input ([`Dynamics::n_inputs`] is 0; pass `&[]`).
#[derive(Debug, Clone, PartialEq)]
pub struct Exosystem {
    s: DMatrix<f64>,
    r: DMatrix<f64>,
}

impl Exosystem {
    /// An exosystem from S (q × q) and R (p × q).
    ///
    /// # Errors
    /// [`PlantError::Shape`] naming the matrix with the wrong (or empty) shape,
    /// [`PlantError::NonFiniteMatrix`] naming a NaN or infinite entry.
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_plant::{Dynamics, Exosystem};
    ///
    /// // The paper's S: ẋ₁ = −2x₂, ẋ₂ = x₁, so x(t) = (cos √2t, sin(√2t)/√2) from (1, 0).
    /// let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
    /// let leader = Exosystem::new(s.clone(), DMatrix::identity(2, 2))?;
    /// assert_eq!((leader.s(), leader.r()), (&s, &DMatrix::identity(2, 2)));
    /// assert_eq!((leader.n_states(), leader.n_inputs(), leader.n_outputs()), (2, 0, 2));
    /// let w = 2f64.sqrt();
    /// let mut x = [0.0; 2];
    /// leader.state_at(3.0, &[1.0, 0.0], &mut x)?;
    /// assert!((x[0] - (3.0 * w).cos()).abs() < 1e-14);
    /// assert!((x[1] - (3.0 * w).sin() / w).abs() < 1e-14);
    /// // Φ(0) = I, and Φ(t) is the same map.
    /// assert!((leader.transition(0.0)? - DMatrix::identity(2, 2)).amax() < 1e-15);
    /// assert!((leader.transition(3.0)?[(0, 0)] - x[0]).abs() < 1e-15);
    /// // The right-hand side (no input), the output and the Jacobian S.
    /// let mut dx = [0.0; 2];
    /// leader.derivative(0.0, &[1.0, 0.5], &[], &mut dx);
    /// assert_eq!(dx, [-1.0, 1.0]);
    /// let mut y = [0.0; 2];
    /// leader.output(&[1.0, 0.5], &mut y);
    /// assert_eq!(y, [1.0, 0.5]);
    /// let mut jac = [0.0; 4];
    /// assert!(leader.state_jacobian(0.0, &x, &[], &mut jac));
    /// assert_eq!(jac, [0.0, -2.0, 1.0, 0.0]);
    /// // Arguments beyond the exponential's useful range are errors.
    /// assert!(leader.transition(f64::NAN).is_err());
    /// assert!(leader.transition(1e300).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(s: DMatrix<f64>, r: DMatrix<f64>) -> Result<Self, PlantError> {
        let q = s.nrows();
        check_shape("S", &s, None, Some(q), || "q × q (square)".to_string())?;
        check_shape("R", &r, None, Some(q), || {
            format!("p × {q} (q = {q} columns, as S; p ≥ 1)")
        })?;
        check_finite("S", &s)?;
        check_finite("R", &r)?;
        Ok(Self { s, r })
    }

    /// The generator matrix S.
    /// See the example on [`Exosystem::new`].
    pub fn s(&self) -> &DMatrix<f64> {
        &self.s
    }
    /// The output matrix R.
    /// See the example on [`Exosystem::new`].
    pub fn r(&self) -> &DMatrix<f64> {
        &self.r
    }

    /// The transition matrix Φ(t) = exp(S t) (Padé scaling and squaring of
    /// nalgebra). Allocates: analysis use, not for a right-hand side.
    /// See the example on [`Exosystem::new`].
    ///
    /// # Errors
    /// [`PlantError::InvalidTime`] for a non-finite `t`,
    /// [`PlantError::ExpArgumentTooLarge`] if ‖S‖₁·|t| > [`MAX_EXP_NORM`],
    /// [`PlantError::NonFiniteResult`] if exp(S t) overflows.
    pub fn transition(&self, t: f64) -> Result<DMatrix<f64>, PlantError> {
        if !t.is_finite() {
            return Err(PlantError::InvalidTime { t });
        }
        let norm1 = (0..self.s.ncols())
            .map(|j| self.s.column(j).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0_f64, f64::max);
        let arg = norm1 * t.abs();
        if arg > MAX_EXP_NORM {
            return Err(PlantError::ExpArgumentTooLarge {
                norm: arg,
                max: MAX_EXP_NORM,
            });
        }
        let phi = (&self.s * t).exp();
        if phi.iter().any(|v| !v.is_finite()) {
            return Err(PlantError::NonFiniteResult {
                what: "exp(S t)",
                t,
            });
        }
        Ok(phi)
    }

    /// Writes the exact leader state x_r(t) = exp(S t) x_r(0) into `out`
    /// (from time 0). Useful for eavesdropping analysis and as a reference
    /// solution. Relative accuracy ≈ 1e-15·max(1, ‖S t‖₁) for the neutrally
    /// stable S of the paper.
    /// See the example on [`Exosystem::new`].
    ///
    /// # Errors
    /// [`PlantError::Dimension`] if `x0` or `out` does not have q entries, the
    /// errors of [`Exosystem::transition`], and [`PlantError::NonFiniteVector`]
    /// for a non-finite entry of `x0`.
    pub fn state_at(&self, t: f64, x0: &[f64], out: &mut [f64]) -> Result<(), PlantError> {
        let q = self.s.nrows();
        if x0.len() != q {
            return Err(PlantError::Dimension {
                what: "x0",
                expected: q,
                got: x0.len(),
            });
        }
        if out.len() != q {
            return Err(PlantError::Dimension {
                what: "out",
                expected: q,
                got: out.len(),
            });
        }
        if let Some((i, &v)) = x0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(PlantError::NonFiniteVector {
                what: "x0",
                index: i,
                value: v,
            });
        }
        let phi = self.transition(t)?;
        let x = phi * DVector::from_column_slice(x0);
        if x.iter().any(|v| !v.is_finite()) {
            return Err(PlantError::NonFiniteResult {
                what: "exp(S t) x0",
                t,
            });
        }
        out.copy_from_slice(x.as_slice());
        Ok(())
    }
}

impl Dynamics for Exosystem {
    fn n_states(&self) -> usize {
        self.s.nrows()
    }
    fn n_inputs(&self) -> usize {
        0
    }
    fn n_outputs(&self) -> usize {
        self.r.nrows()
    }

    /// ẋ_r = S x_r; `u` must be empty.
    #[inline]
    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let q = self.s.nrows();
        debug_assert_eq!(x.len(), q, "x has the wrong length");
        debug_assert_eq!(dx.len(), q, "dx has the wrong length");
        debug_assert!(u.is_empty(), "the exosystem has no input");
        gemv(&self.s, x, 0.0, dx);
    }

    /// y_r = R x_r.
    #[inline]
    fn output(&self, x: &[f64], y: &mut [f64]) {
        debug_assert_eq!(x.len(), self.s.nrows(), "x has the wrong length");
        debug_assert_eq!(y.len(), self.r.nrows(), "y has the wrong length");
        gemv(&self.r, x, 0.0, y);
    }

    /// ∂f/∂x = S.
    fn state_jacobian(&self, _t: f64, _x: &[f64], _u: &[f64], jac: &mut [f64]) -> bool {
        debug_assert_eq!(jac.len(), self.s.len(), "jac has the wrong length");
        write_row_major(&self.s, jac);
        true
    }
}
