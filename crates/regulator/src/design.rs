//! Follower gain design: K = −U⁻¹BᵀP, H = Γ − KΠ.

use nalgebra::DMatrix;
use serde::{Serialize, Serializer};

use crate::checks::{
    NearTransmissionZero, check_nonempty, check_shape, check_square, eigenvalues_desc,
};
use crate::scaling::{sci, sci_c};
use crate::{RegulatorError, check_detectable, check_stabilizable, solve_regulator_equations};

/// A warning of the design: an assumption holds, but barely.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignWarning {
    /// The assumption, e.g. `"Assumption 5"`.
    pub assumption: &'static str,
    /// One line for a human, numbers in compact scientific form.
    pub message: String,
    /// The transmission zero near an eigenvalue of S.
    pub near_zero: NearTransmissionZero,
    /// ‖Γ‖_F of the regulator equations (large when the zero is close).
    pub gamma_norm: f64,
}

impl DesignWarning {
    fn near_zero(z: &NearTransmissionZero, gamma_norm: f64) -> Self {
        DesignWarning {
            assumption: "Assumption 5",
            message: format!(
                "Assumption 5 nearly fails: transmission zero {} of (A, B, C) is {} from the eigenvalue {} of S (relative distance {} <= {}); ||Gamma||_F = {}",
                sci_c(&z.zero.0, &z.zero.1),
                sci(z.distance),
                sci_c(&z.eigenvalue.0, &z.eigenvalue.1),
                sci(z.relative_distance),
                sci(z.tolerance),
                sci(gamma_norm)
            ),
            near_zero: z.clone(),
            gamma_norm,
        }
    }
}

/// Serialises a matrix as a row-major array of rows (`[[a11, a12], [a21, a22]]`).
pub(crate) fn serialize_rows<S: Serializer>(m: &DMatrix<f64>, ser: S) -> Result<S::Ok, S::Error> {
    let rows: Vec<Vec<f64>> = (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect();
    rows.serialize(ser)
}

/// The complete design of one follower.
///
/// Serialises (serde) with the keys of the `paboc design --json` schema:
/// `Pi`, `Gamma`, `P`, `K`, `H` (row-major arrays of rows),
/// `closed_loop_eigenvalues` (`[[re, im], ..]`), `closed_loop_abscissa`,
/// `riccati_residual`, `regulator_residual`, `regulator_unique`, `warnings`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollowerDesign {
    /// Π (n × l) of the regulator equations.
    #[serde(rename = "Pi", serialize_with = "serialize_rows")]
    pub pi: DMatrix<f64>,
    /// Γ (m × l) of the regulator equations.
    #[serde(rename = "Gamma", serialize_with = "serialize_rows")]
    pub gamma: DMatrix<f64>,
    /// Stabilizing Riccati solution P (n × n).
    #[serde(rename = "P", serialize_with = "serialize_rows")]
    pub p: DMatrix<f64>,
    /// Feedback gain K = −U⁻¹BᵀP (m × n).
    #[serde(rename = "K", serialize_with = "serialize_rows")]
    pub k: DMatrix<f64>,
    /// Feedforward gain H = Γ − KΠ (m × l).
    #[serde(rename = "H", serialize_with = "serialize_rows")]
    pub h: DMatrix<f64>,
    /// Eigenvalues (re, im) of A + BK, sorted by real part then imaginary part
    /// (ascending, `f64::total_cmp`).
    pub closed_loop_eigenvalues: Vec<(f64, f64)>,
    /// Spectral abscissa of A + BK (largest real part, verified negative).
    pub closed_loop_abscissa: f64,
    /// Relative CARE residual (see [`CareSolution::residual`](crate::CareSolution::residual)).
    pub riccati_residual: f64,
    /// Relative regulator-equation residual (see
    /// [`RegulatorSolution::residual`](crate::RegulatorSolution::residual)).
    pub regulator_residual: f64,
    /// Whether (Π, Γ) is unique (otherwise the minimum-norm solution).
    pub regulator_unique: bool,
    /// Assumptions that hold but nearly fail (Assumption 5: a transmission
    /// zero close to an eigenvalue of S, with ‖Γ‖).
    pub warnings: Vec<DesignWarning>,
}

/// Designs one follower: checks Assumption 4 ((A, B) stabilizable, (A, C)
/// detectable) and Assumption 5, solves the regulator equations and the CARE,
/// forms K = −U⁻¹BᵀP, H = Γ − KΠ, and verifies that A + BK is Hurwitz
/// (any n). Near violations of Assumption 5 are returned in
/// [`FollowerDesign::warnings`].
///
/// Shapes: A n×n, B n×m, C z×n, S l×l, R z×l, Q n×n, U m×m.
///
/// # Errors
/// Any [`RegulatorError`] from the checks and solvers.
///
/// # Example
/// ```
/// use nalgebra::DMatrix;
/// use paboc_regulator::design_follower;
///
/// // Scalar plant ẋ = x + u, y = x tracking a constant (s = 0, r = 1), q = u = 1:
/// // p = 1 + √2, k = −p, Π = 1, Γ = −1, h = Γ − kΠ = √2, a + bk = −√2.
/// let one = DMatrix::from_element(1, 1, 1.0);
/// let zero = DMatrix::zeros(1, 1);
/// let d = design_follower(&one, &one, &one, &zero, &one, &one, &one)?;
/// let sqrt2 = 2f64.sqrt();
/// assert!((d.p[(0, 0)] - (1.0 + sqrt2)).abs() < 1e-14);
/// assert!((d.k[(0, 0)] + 1.0 + sqrt2).abs() < 1e-14);
/// assert!((d.pi[(0, 0)] - 1.0).abs() < 1e-14 && (d.gamma[(0, 0)] + 1.0).abs() < 1e-14);
/// assert!((d.h[(0, 0)] - sqrt2).abs() < 1e-13);
/// assert!((d.closed_loop_eigenvalues[0].0 + sqrt2).abs() < 1e-13);
/// assert!(d.riccati_residual <= 1e-14 && d.regulator_residual <= 1e-14 && d.regulator_unique);
/// # Ok::<(), paboc_regulator::RegulatorError>(())
/// ```
pub fn design_follower(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    s: &DMatrix<f64>,
    r: &DMatrix<f64>,
    q: &DMatrix<f64>,
    u: &DMatrix<f64>,
) -> Result<FollowerDesign, RegulatorError> {
    let n = check_square("A", a)?;
    check_nonempty("B", b)?;
    check_shape("B", b, n, b.ncols())?;
    check_nonempty("C", c)?;
    check_shape("C", c, c.nrows(), n)?;
    let l = check_square("S", s)?;
    let (m, z) = (b.ncols(), c.nrows());
    check_shape("R", r, z, l)?;
    check_shape("Q", q, n, n)?;
    check_shape("U", u, m, m)?;
    check_stabilizable(a, b)?;
    check_detectable(a, c)?;
    let reg = solve_regulator_equations(a, b, c, s, r)?;
    // (A, B) passed check_stabilizable above.
    let care = crate::care::solve_care_checked(a, b, q, u, true)?;
    let usym = (u + u.transpose()) * 0.5;
    let chol = usym.clone().cholesky().ok_or_else(|| {
        let (min, vec, _) = crate::care::eig_extremes(&usym);
        RegulatorError::NotPositiveDefinite {
            name: "U",
            min_eigenvalue: min,
            eigenvector: vec,
        }
    })?;
    let k = -chol.solve(&(b.transpose() * &care.p));
    let h = &reg.gamma - &k * &reg.pi;
    let acl = a + b * &k;
    let ev = eigenvalues_desc(&acl);
    let worst = ev.first().copied().unwrap_or_default();
    if let Some(bad) = crate::checks::first_not_stable(&ev, acl.norm()) {
        let worst = bad;
        return Err(RegulatorError::NotStabilizing {
            what: "A + BK",
            re: worst.re,
            im: worst.im,
        });
    }
    let mut closed_loop_eigenvalues: Vec<(f64, f64)> =
        ev.into_iter().map(|l| (l.re, l.im)).collect();
    closed_loop_eigenvalues.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
    let gamma_norm = reg.gamma.norm();
    let warnings = reg
        .near_zeros
        .iter()
        .map(|z| DesignWarning::near_zero(z, gamma_norm))
        .collect();
    Ok(FollowerDesign {
        pi: reg.pi,
        gamma: reg.gamma,
        p: care.p,
        k,
        h,
        closed_loop_eigenvalues,
        closed_loop_abscissa: worst.re,
        riccati_residual: care.residual,
        regulator_residual: reg.residual,
        regulator_unique: reg.unique,
        warnings,
    })
}

/// A follower design problem (A, B, C, S, R, Q, U), validated on
/// [`build`](DesignProblemBuilder::build).
#[derive(Debug, Clone, PartialEq)]
pub struct DesignProblem {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    s: DMatrix<f64>,
    r: DMatrix<f64>,
    q: DMatrix<f64>,
    u: DMatrix<f64>,
}

/// Builder of a [`DesignProblem`]. Q defaults to Iₙ and U to Iₘ.
#[derive(Debug, Clone, Default)]
pub struct DesignProblemBuilder {
    a: Option<DMatrix<f64>>,
    b: Option<DMatrix<f64>>,
    c: Option<DMatrix<f64>>,
    s: Option<DMatrix<f64>>,
    r: Option<DMatrix<f64>>,
    q: Option<DMatrix<f64>>,
    u: Option<DMatrix<f64>>,
}

macro_rules! setter {
    ($name:ident, $doc:literal) => {
        #[doc = $doc]
        pub fn $name(mut self, m: DMatrix<f64>) -> Self {
            self.$name = Some(m);
            self
        }
    };
}

impl DesignProblemBuilder {
    setter!(
        a,
        "Sets the state matrix A (n × n). See the example on [`DesignProblem::builder`]."
    );
    setter!(
        b,
        "Sets the input matrix B (n × m). See the example on [`DesignProblem::builder`]."
    );
    setter!(
        c,
        "Sets the output matrix C (z × n). See the example on [`DesignProblem::builder`]."
    );
    setter!(
        s,
        "Sets the leader (exosystem) matrix S (l × l). See the example on [`DesignProblem::builder`]."
    );
    setter!(
        r,
        "Sets the leader output matrix R (z × l). See the example on [`DesignProblem::builder`]."
    );
    setter!(
        q,
        "Sets the state weight Q (n × n, symmetric, default Iₙ). See the example on [`DesignProblem::builder`]."
    );
    setter!(
        u,
        "Sets the input weight U (m × m, symmetric positive definite, default Iₘ). See the example on [`DesignProblem::builder`]."
    );

    /// Validates the shapes and returns the problem. See the example on
    /// [`DesignProblem::builder`].
    ///
    /// # Errors
    /// [`RegulatorError::Empty`] for a missing matrix (reported as 0 × 0) and
    /// shape errors naming the matrix and the expected size.
    pub fn build(self) -> Result<DesignProblem, RegulatorError> {
        let take = |m: Option<DMatrix<f64>>, name| {
            m.ok_or(RegulatorError::Empty {
                name,
                rows: 0,
                cols: 0,
            })
        };
        let a = take(self.a, "A")?;
        let b = take(self.b, "B")?;
        let c = take(self.c, "C")?;
        let s = take(self.s, "S")?;
        let r = take(self.r, "R")?;
        let n = check_square("A", &a)?;
        check_nonempty("B", &b)?;
        check_shape("B", &b, n, b.ncols())?;
        check_nonempty("C", &c)?;
        check_shape("C", &c, c.nrows(), n)?;
        let l = check_square("S", &s)?;
        let (m, z) = (b.ncols(), c.nrows());
        check_shape("R", &r, z, l)?;
        let q = self.q.unwrap_or_else(|| DMatrix::identity(n, n));
        let u = self.u.unwrap_or_else(|| DMatrix::identity(m, m));
        check_shape("Q", &q, n, n)?;
        check_shape("U", &u, m, m)?;
        Ok(DesignProblem {
            a,
            b,
            c,
            s,
            r,
            q,
            u,
        })
    }
}

impl DesignProblem {
    /// Starts a builder.
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_regulator::{design_follower, DesignProblem};
    ///
    /// let a = DMatrix::from_row_slice(2, 2, &[-2.0, 1.0, 0.0, -3.0]);
    /// let c = DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 1.0, 0.5]);
    /// let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
    /// let i2 = DMatrix::identity(2, 2);
    /// // Q and U default to the identity.
    /// let problem = DesignProblem::builder()
    ///     .a(a.clone())
    ///     .b(i2.clone())
    ///     .c(c.clone())
    ///     .s(s.clone())
    ///     .r(i2.clone())
    ///     .build()?;
    /// let d = problem.design()?;
    /// assert_eq!(d, design_follower(&a, &i2, &c, &s, &i2, &i2, &i2)?);
    /// assert!(d.riccati_residual <= 1e-12 && d.regulator_residual <= 1e-12);
    /// // A + BK is Hurwitz.
    /// assert!(d.closed_loop_eigenvalues.iter().all(|&(re, _)| re < 0.0));
    /// // Explicit weights give a different, still stabilizing, design.
    /// let d3 = DesignProblem::builder()
    ///     .a(a).b(i2.clone()).c(c).s(s).r(i2.clone())
    ///     .q(i2.clone() * 3.0)
    ///     .u(i2)
    ///     .build()?
    ///     .design()?;
    /// assert!(d3.k != d.k && d3.closed_loop_eigenvalues.iter().all(|&(re, _)| re < 0.0));
    ///
    /// // A missing matrix or a wrong shape is an error, not a panic.
    /// assert!(DesignProblem::builder().build().is_err());
    /// let bad = DesignProblem::builder()
    ///     .a(DMatrix::identity(2, 2))
    ///     .b(DMatrix::identity(3, 1))
    ///     .c(DMatrix::identity(1, 2))
    ///     .s(DMatrix::zeros(1, 1))
    ///     .r(DMatrix::identity(1, 1))
    ///     .build();
    /// assert!(bad.is_err());
    /// # Ok::<(), paboc_regulator::RegulatorError>(())
    /// ```
    pub fn builder() -> DesignProblemBuilder {
        DesignProblemBuilder::default()
    }

    /// Runs [`design_follower`] on the problem. See the example on
    /// [`DesignProblem::builder`].
    ///
    /// # Errors
    /// As [`design_follower`].
    pub fn design(&self) -> Result<FollowerDesign, RegulatorError> {
        design_follower(
            &self.a, &self.b, &self.c, &self.s, &self.r, &self.q, &self.u,
        )
    }
}
