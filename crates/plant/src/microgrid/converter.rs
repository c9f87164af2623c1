//! The averaged buck converter (one DG's power stage).

use crate::{Dynamics, PlantError};

/// Rejects a parameter that is not finite or not positive (`strict`) /
/// non-negative (`!strict`).
pub(crate) fn check_param(what: &'static str, value: f64, strict: bool) -> Result<(), PlantError> {
    let ok = value.is_finite() && if strict { value > 0.0 } else { value >= 0.0 };
    if ok {
        Ok(())
    } else {
        Err(PlantError::InvalidParameter {
            what,
            value,
            requirement: if strict {
                "finite and > 0"
            } else {
                "finite and ≥ 0"
            },
        })
    }
}

/// Parameters of a buck converter and its state-space-averaged model
/// (Erickson & Maksimović, ch. 7):
///
/// L·di_L/dt = d·V_in − R_s·i_L − v_C,  C·dv_C/dt = i_L − i_out,
///
/// with the duty cycle saturated, d = clamp(d_cmd, d_min, d_max), and
/// [d_min, d_max] ⊆ [0, 1]. The averaged model ignores switching ripple (the
/// switching frequency is kept for information and for an optional switched
/// model) and lets i_L take either sign (synchronous buck).
///
/// As a [`Dynamics`] model on its own (open loop) it has states
/// `[i_L, v_C]`, inputs `[d_cmd, i_out]` and outputs `[i_L, v_C]`.
#[derive(Debug, Clone, PartialEq)]
pub struct BuckConverter {
    v_in: f64,
    inductance: f64,
    series_resistance: f64,
    capacitance: f64,
    switching_frequency: f64,
    d_min: f64,
    d_max: f64,
}

impl BuckConverter {
    /// A converter with input voltage `v_in` (V), inductance (H), the
    /// inductor's series resistance R_s (Ω), output capacitance (F) and
    /// switching frequency (Hz, informational); duty limits [0, 1].
    ///
    /// # Errors
    /// [`PlantError::InvalidParameter`] if V_in, L, C or f_sw is not finite
    /// and positive, or R_s is not finite and non-negative.
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{BuckConverter, Dynamics};
    ///
    /// // The case study's converter: 80 V, 2.64 mH with 0.05 Ω, 2.2 mF, 60 kHz.
    /// let c = BuckConverter::new(80.0, 2.64e-3, 0.05, 2.2e-3, 60e3)?.with_duty_limits(0.05, 0.95)?;
    /// assert_eq!((c.v_in(), c.inductance(), c.series_resistance()), (80.0, 2.64e-3, 0.05));
    /// assert_eq!((c.capacitance(), c.switching_frequency()), (2.2e-3, 60e3));
    /// assert_eq!(c.duty_limits(), (0.05, 0.95));
    /// assert_eq!((c.saturate_duty(1.2), c.saturate_duty(0.5), c.saturate_duty(f64::NAN)), (0.95, 0.5, 0.05));
    /// // L·di/dt = d·V_in − R_s·i_L − v_C, C·dv/dt = i_L − i_out.
    /// let (di, dv) = c.averaged_derivative(2.0, 40.0, 0.5, 1.0);
    /// assert!((di - (40.0 - 0.1 - 40.0) / 2.64e-3).abs() < 1e-9);
    /// assert!((dv - 1.0 / 2.2e-3).abs() < 1e-9);
    /// // As an open-loop Dynamics model, u = [d_cmd, i_out] with the duty saturated.
    /// let mut dx = [0.0; 2];
    /// c.derivative(0.0, &[2.0, 40.0], &[2.0, 1.0], &mut dx); // d_cmd = 2 → 0.95
    /// assert!((dx[0] - (0.95 * 80.0 - 0.1 - 40.0) / 2.64e-3).abs() < 1e-9);
    /// assert!(BuckConverter::new(80.0, 0.0, 0.05, 2.2e-3, 60e3).is_err()); // L > 0
    /// assert!(c.with_duty_limits(0.9, 0.1).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(
        v_in: f64,
        inductance: f64,
        series_resistance: f64,
        capacitance: f64,
        switching_frequency: f64,
    ) -> Result<Self, PlantError> {
        check_param("V_in", v_in, true)?;
        check_param("inductance L", inductance, true)?;
        check_param("series resistance R_s", series_resistance, false)?;
        check_param("capacitance C", capacitance, true)?;
        check_param("switching frequency f_sw", switching_frequency, true)?;
        Ok(Self {
            v_in,
            inductance,
            series_resistance,
            capacitance,
            switching_frequency,
            d_min: 0.0,
            d_max: 1.0,
        })
    }

    /// Replaces the duty limits.
    /// See the example on [`BuckConverter::new`].
    ///
    /// # Errors
    /// [`PlantError::InvalidDutyLimits`] unless 0 ≤ d_min < d_max ≤ 1.
    pub fn with_duty_limits(mut self, d_min: f64, d_max: f64) -> Result<Self, PlantError> {
        // NaN fails every comparison, so it is rejected too.
        if !(d_min >= 0.0 && d_max <= 1.0 && d_min < d_max) {
            return Err(PlantError::InvalidDutyLimits { d_min, d_max });
        }
        self.d_min = d_min;
        self.d_max = d_max;
        Ok(self)
    }

    /// Input voltage V_in (V).
    /// See the example on [`BuckConverter::new`].
    pub fn v_in(&self) -> f64 {
        self.v_in
    }
    /// Inductance L (H).
    /// See the example on [`BuckConverter::new`].
    pub fn inductance(&self) -> f64 {
        self.inductance
    }
    /// Series resistance R_s of the inductor (Ω).
    /// See the example on [`BuckConverter::new`].
    pub fn series_resistance(&self) -> f64 {
        self.series_resistance
    }
    /// Output capacitance C (F).
    /// See the example on [`BuckConverter::new`].
    pub fn capacitance(&self) -> f64 {
        self.capacitance
    }
    /// Switching frequency (Hz); informational for the averaged model.
    /// See the example on [`BuckConverter::new`].
    pub fn switching_frequency(&self) -> f64 {
        self.switching_frequency
    }
    /// Duty limits (d_min, d_max).
    /// See the example on [`BuckConverter::new`].
    pub fn duty_limits(&self) -> (f64, f64) {
        (self.d_min, self.d_max)
    }

    /// The applied duty cycle clamp(d_cmd, d_min, d_max) (NaN maps to d_min).
    /// See the example on [`BuckConverter::new`].
    #[inline]
    pub fn saturate_duty(&self, d_cmd: f64) -> f64 {
        if d_cmd >= self.d_max {
            self.d_max
        } else if d_cmd > self.d_min {
            d_cmd
        } else {
            self.d_min
        }
    }

    /// The averaged right-hand side (di_L/dt, dv_C/dt) for an already
    /// saturated duty `d` and output current `i_out`.
    /// See the example on [`BuckConverter::new`].
    #[inline]
    pub fn averaged_derivative(&self, i_l: f64, v_c: f64, d: f64, i_out: f64) -> (f64, f64) {
        (
            (d * self.v_in - self.series_resistance * i_l - v_c) / self.inductance,
            (i_l - i_out) / self.capacitance,
        )
    }
}

impl Dynamics for BuckConverter {
    fn n_states(&self) -> usize {
        2
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn n_outputs(&self) -> usize {
        2
    }
    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        debug_assert!(x.len() == 2 && u.len() == 2 && dx.len() == 2);
        let d = self.saturate_duty(u[0]);
        let (di, dv) = self.averaged_derivative(x[0], x[1], d, u[1]);
        dx[0] = di;
        dx[1] = dv;
    }
    fn output(&self, x: &[f64], y: &mut [f64]) {
        y[..2].copy_from_slice(&x[..2]);
    }
}
