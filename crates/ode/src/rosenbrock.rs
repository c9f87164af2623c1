//! Linearly implicit Rosenbrock (W-)methods in Hairer's transformed form: the tableaux of
//! ROS34PW2 and RODAS4, one step attempt, the Jacobian update (analytic or finite differences)
//! and RODAS's dense output. Step-size control is in `control.rs`, the linear algebra in
//! `linear.rs`.
//!
//! A step solves, for `i = 1..s`,
//! `(I/(hγ) − J)·Uᵢ = f(tₙ + αᵢh, yₙ + Σⱼ<ᵢ aᵢⱼUⱼ) + Σⱼ<ᵢ (cᵢⱼ/h)·Uⱼ + γᵢ·h·∂f/∂t`
//! with one LU of `I/(hγ) − J`, then `yₙ₊₁ = yₙ + Σ mᵢUᵢ` and the error estimate `Σ eᵢUᵢ`.
//!
//! References: E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
//! Springer 1996, §IV.7 (transformed form, RODAS4, code `rodas.f`); J. Rang, L. Angermann,
//! "New Rosenbrock W-methods of order 3 for partial differential algebraic equations of index
//! 1", BIT 45 (2005) 761–787 (ROS34PW2).

use crate::OdeSystem;
use crate::jacobian::{fd_jacobian_coloured, fd_jacobian_dense};
use crate::linear::LinearSolver;
use crate::solver::{Solver, StepFail, accumulate, all_finite, combine, eval, solve_counted};

/// Maximum number of Rosenbrock stages supported.
pub(crate) const MAX_STAGES: usize = 6;

/// Dense output of a Rosenbrock scheme.
#[derive(Clone, Copy, Debug)]
pub(crate) enum RosDense {
    /// Cubic Hermite interpolation from `y₀, f₀, y₁, f₁` (third order).
    Hermite,
    /// Hairer's RODAS continuous extension: `(1−θ)y₀ + θ(y₁ + (1−θ)(d₂ + θd₃))`, with
    /// `d₂ = Σ D2ⱼUⱼ`, `d₃ = Σ D3ⱼUⱼ` over the first five stages.
    Rodas {
        d2: [f64; MAX_STAGES],
        d3: [f64; MAX_STAGES],
    },
}

/// A Rosenbrock (W-)method in Hairer's transformed form:
/// `(1/(hγ)·I − J)·Uᵢ = f(t + αᵢh, y + Σⱼ aᵢⱼUⱼ) + Σⱼ (cᵢⱼ/h)·Uⱼ + γᵢ·h·∂f/∂t`,
/// `y₁ = y + Σ mᵢUᵢ`, error estimate `Σ eᵢUᵢ`.
#[derive(Clone, Debug)]
pub(crate) struct RosTableau {
    pub s: usize,
    pub gamma: f64,
    pub a: [[f64; MAX_STAGES]; MAX_STAGES],
    pub c: [[f64; MAX_STAGES]; MAX_STAGES],
    pub alpha: [f64; MAX_STAGES],
    pub gamma_i: [f64; MAX_STAGES],
    pub m: [f64; MAX_STAGES],
    pub e: [f64; MAX_STAGES],
    /// Exponent base of the step-size controller: `min(p, p̂) + 1`.
    pub q: f64,
    pub dense: RosDense,
    /// Default Jacobian reuse (accepted steps per Jacobian).
    pub default_max_age: u32,
}

impl RosTableau {
    /// RODAS4 of Hairer & Wanner (method 1 of `rodas.f`): 6 stages, order 4(3), L-stable,
    /// stiffly accurate, with its own 3rd-order dense output.
    pub(crate) fn rodas4() -> Self {
        let mut a = [[0.0; MAX_STAGES]; MAX_STAGES];
        let mut c = [[0.0; MAX_STAGES]; MAX_STAGES];
        a[1][0] = 1.544;
        a[2][..2].copy_from_slice(&[0.9466785280815826, 0.2557011698983284]);
        a[3][..3].copy_from_slice(&[3.314825187068521, 2.896124015972201, 0.9986419139977817]);
        let a5 = [
            1.221224509226641,
            6.019134481288629,
            12.53708332932087,
            -0.687_886_036_105_895,
        ];
        a[4][..4].copy_from_slice(&a5);
        a[5][..4].copy_from_slice(&a5);
        a[5][4] = 1.0;
        c[1][0] = -5.6688;
        c[2][..2].copy_from_slice(&[-2.430093356833875, -0.2063599157091915]);
        c[3][..3].copy_from_slice(&[-0.1073529058151375, -9.594562251023355, -20.47028614809616]);
        c[4][..4].copy_from_slice(&[
            7.496443313967647,
            -10.24680431464352,
            -33.99990352819905,
            11.708_908_932_061_6,
        ]);
        c[5][..5].copy_from_slice(&[
            8.083246795921522,
            -7.981132988064893,
            -31.52159432874371,
            16.31930543123136,
            -6.058818238834054,
        ]);
        Self {
            s: 6,
            gamma: 0.25,
            a,
            c,
            alpha: [0.0, 0.386, 0.21, 0.63, 1.0, 1.0],
            gamma_i: [0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0],
            m: [a5[0], a5[1], a5[2], a5[3], 1.0, 1.0],
            e: [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            q: 4.0,
            dense: RosDense::Rodas {
                d2: [
                    10.12623508344586,
                    -7.487995877610167,
                    -34.80091861555747,
                    -7.992771707568823,
                    1.025137723295662,
                    0.0,
                ],
                d3: [
                    -0.6762803392801253,
                    6.087714651680015,
                    16.43084320892478,
                    24.76722511418386,
                    -6.594389125716872,
                    0.0,
                ],
            },
            default_max_age: 1,
        }
    }

    /// ROS34PW2 of Rang & Angermann (2005): 4 stages, order 3(2), L-stable, stiffly accurate,
    /// and a W-method (order 3 for any approximation of the Jacobian), which is what allows the
    /// Jacobian to be reused across steps. Given in the standard `(α, Γ, b, b̂)` form and
    /// converted to the transformed form here.
    pub(crate) fn ros34pw2() -> Self {
        let g = 0.435_866_521_508_459;
        let alpha_std = [
            [0.0, 0.0, 0.0, 0.0],
            [0.871_733_043_016_918, 0.0, 0.0, 0.0],
            [0.844_570_600_153_694_2, -0.112_990_642_364_841_9, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ];
        let gamma_std = [
            [g, 0.0, 0.0, 0.0],
            [-0.871_733_043_016_918, g, 0.0, 0.0],
            [-0.903_380_570_130_440_8, 0.054_180_672_388_095_33, g, 0.0],
            [
                0.242_123_807_060_953_5,
                -1.223_250_583_904_514_7,
                0.545_260_255_335_102_1,
                g,
            ],
        ];
        let b = [
            0.242_123_807_060_953_5,
            -1.223_250_583_904_514_7,
            1.545_260_255_335_102,
            g,
        ];
        let b_hat = [
            0.378_109_031_458_193_7,
            -0.096_042_292_212_423_18,
            0.5,
            0.217_933_260_754_229_5,
        ];
        Self::from_standard(
            &alpha_std,
            &gamma_std,
            &b,
            &b_hat,
            3.0,
            RosDense::Hermite,
            20,
        )
    }

    /// Converts `kᵢ`-form coefficients (`α`, lower-triangular `Γ` with constant diagonal `γ`,
    /// weights `b`, embedded `b̂`) to the transformed `Uᵢ = Σⱼ γᵢⱼkⱼ` form:
    /// `A = αΓ⁻¹`, `C = diag(1/γ) − Γ⁻¹`, `m = bΓ⁻¹`, `e = (b − b̂)Γ⁻¹`.
    fn from_standard<const S: usize>(
        alpha_std: &[[f64; S]; S],
        gamma_std: &[[f64; S]; S],
        b: &[f64; S],
        b_hat: &[f64; S],
        q: f64,
        dense: RosDense,
        default_max_age: u32,
    ) -> Self {
        let gamma = gamma_std[0][0];
        // Γ⁻¹ by forward substitution (Γ lower triangular).
        let mut inv = [[0.0; S]; S];
        for col in 0..S {
            for i in col..S {
                let mut acc = if i == col { 1.0 } else { 0.0 };
                for k in col..i {
                    acc -= gamma_std[i][k] * inv[k][col];
                }
                inv[i][col] = acc / gamma_std[i][i];
            }
        }
        let mut a = [[0.0; MAX_STAGES]; MAX_STAGES];
        let mut c = [[0.0; MAX_STAGES]; MAX_STAGES];
        let mut alpha = [0.0; MAX_STAGES];
        let mut gamma_i = [0.0; MAX_STAGES];
        let mut m = [0.0; MAX_STAGES];
        let mut e = [0.0; MAX_STAGES];
        for i in 0..S {
            alpha[i] = alpha_std[i].iter().sum();
            gamma_i[i] = gamma_std[i].iter().sum();
            for j in 0..i {
                a[i][j] = (0..S).map(|k| alpha_std[i][k] * inv[k][j]).sum();
                c[i][j] = -inv[i][j];
            }
            m[i] = (0..S).map(|k| b[k] * inv[k][i]).sum();
            e[i] = (0..S).map(|k| (b[k] - b_hat[k]) * inv[k][i]).sum();
        }
        Self {
            s: S,
            gamma,
            a,
            c,
            alpha,
            gamma_i,
            m,
            e,
            q,
            dense,
            default_max_age,
        }
    }
}

impl<L: LinearSolver> Solver<L> {
    /// Evaluates the Jacobian (analytic or finite differences) at `(t, y)` using `f = f(t, y)`,
    /// and, when asked (Rosenbrock methods), `∂f/∂t` for non-autonomous systems.
    pub(crate) fn evaluate_jacobian<S>(
        &mut self,
        system: &mut S,
        t: f64,
        with_time_derivative: bool,
    ) -> Result<(), StepFail<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        self.stats.jacobian_evals += 1;
        let mut done = false;
        if self.analytic != Some(false) {
            self.jac.fill_zero();
            match system.jacobian(t, &self.y, &mut self.jac) {
                // An analytic Jacobian that writes outside the declared sparsity pattern
                // cannot be stored sparse: finite differences on the pattern take over.
                Some(Ok(())) if self.jac.outside_pattern() => self.analytic = Some(false),
                Some(Ok(())) => {
                    self.analytic = Some(true);
                    done = true;
                }
                Some(Err(e)) => return Err(StepFail::Rhs(e)),
                None => self.analytic = Some(false),
            }
        }
        let before = self.stats.rhs_evals;
        if !done {
            match &self.pattern {
                Some((pattern, colouring)) => fd_jacobian_coloured(
                    system,
                    &mut self.stats,
                    t,
                    &self.y,
                    &self.f,
                    &mut self.ypert,
                    &mut self.fpert,
                    &mut self.jac,
                    pattern,
                    colouring,
                )
                .map_err(StepFail::Rhs)?,
                None => fd_jacobian_dense(
                    system,
                    &mut self.stats,
                    t,
                    &self.y,
                    &self.f,
                    &mut self.ypert,
                    &mut self.fpert,
                    &mut self.jac,
                )
                .map_err(StepFail::Rhs)?,
            }
        }
        if with_time_derivative && !self.autonomous {
            let dt = (f64::EPSILON * t.abs().max(1e-5)).sqrt();
            let t_pert = t + dt;
            let dt = t_pert - t;
            eval(system, &mut self.stats, t_pert, &self.y, &mut self.ft).map_err(StepFail::Rhs)?;
            for (d, f0) in self.ft.iter_mut().zip(&self.f) {
                *d = (*d - f0) / dt;
            }
        }
        self.stats.jacobian_rhs_evals += self.stats.rhs_evals - before;
        self.need_jac = false;
        self.jac_fresh = true;
        self.jac_age = 0;
        self.lu_shift = f64::NAN;
        if !self.jac.is_finite() || !all_finite(&self.ft) {
            return Err(StepFail::NonFinite);
        }
        Ok(())
    }

    /// One Rosenbrock attempt in transformed form; returns the error norm.
    pub(crate) fn ros_step<S>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
    ) -> Result<f64, StepFail<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        let n = self.n;
        if self.need_jac {
            self.evaluate_jacobian(system, t, true)?;
        }
        let Some(tab) = self.ros.as_ref() else {
            return Err(StepFail::NonFinite);
        };
        let shift = 1.0 / (h * tab.gamma);
        if shift != self.lu_shift {
            self.stats.lu_factorizations += 1;
            self.lu_shift = f64::NAN;
            self.lin
                .factor(&self.jac, shift)
                .map_err(|_| StepFail::Singular)?;
            self.lu_shift = shift;
        }
        for s in 0..tab.s {
            let (done, rest) = self.stages.split_at_mut(s * n);
            let u = &mut rest[..n];
            if s == 0 {
                u.copy_from_slice(&self.f);
            } else {
                combine(&mut self.tmp, &self.y, 1.0, &tab.a[s][..s], done, n);
                eval(system, &mut self.stats, t + tab.alpha[s] * h, &self.tmp, u)
                    .map_err(StepFail::Rhs)?;
                for j in 0..s {
                    let c = tab.c[s][j] / h;
                    if c != 0.0 {
                        for (x, uj) in u.iter_mut().zip(&done[j * n..(j + 1) * n]) {
                            *x += c * uj;
                        }
                    }
                }
            }
            if !self.autonomous && tab.gamma_i[s] != 0.0 {
                let g = tab.gamma_i[s] * h;
                for (x, d) in u.iter_mut().zip(&self.ft) {
                    *x += g * d;
                }
            }
            solve_counted(&self.lin, &mut self.stats, |lin| lin.solve_in_place(u));
        }
        let s = tab.s;
        combine(&mut self.y_new, &self.y, 1.0, &tab.m[..s], &self.stages, n);
        self.err.fill(0.0);
        accumulate(&mut self.err, 1.0, &tab.e[..s], &self.stages, n);
        self.checked_error_norm()
    }

    /// RODAS's dense coefficients `d₂ = Σ D2ⱼUⱼ`, `d₃ = Σ D3ⱼUⱼ` of the last step in `dense`.
    pub(crate) fn prepare_dense_rodas(&mut self) {
        let n = self.n;
        let Some(RosTableau {
            dense: RosDense::Rodas { d2, d3 },
            ..
        }) = &self.ros
        else {
            return;
        };
        let (a, b) = self.dense.split_at_mut(n);
        a.fill(0.0);
        b.fill(0.0);
        for j in 0..5 {
            let u = &self.stages[j * n..(j + 1) * n];
            for i in 0..n {
                a[i] += d2[j] * u[i];
                b[i] += d3[j] * u[i];
            }
        }
    }
}
