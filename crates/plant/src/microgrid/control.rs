//! Primary (local) control of one DG: droop, cascaded PI voltage and current
//! loops with back-calculation anti-windup.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use super::converter::{BuckConverter, check_param};
use crate::PlantError;

/// Gains of one PI loop u = k_p·e + k_i·z, ż = e + (sat(u) − u)/(k_i·T_t),
/// with back-calculation anti-windup of tracking time T_t (Åström &
/// Hägglund, *Advanced PID Control*, §3.5). `tracking_time = None` disables
/// anti-windup (a plain integrator ż = e; only for demonstrating windup).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PiGains {
    kp: f64,
    ki: f64,
    tracking_time: Option<f64>,
}

impl PiGains {
    /// Gains k_p > 0, k_i > 0 with the default tracking time T_t = T_i =
    /// k_p/k_i: during saturation the integral part then settles at the
    /// limit itself, so the loop leaves saturation as soon as the error
    /// changes sign.
    ///
    /// # Errors
    /// [`PlantError::InvalidParameter`] unless both are finite and > 0 (the
    /// integral action is what makes the droop law hold exactly in steady
    /// state).
    ///
    /// # Example
    /// ```
    /// use paboc_plant::microgrid::PiGains;
    ///
    /// let g = PiGains::new(2.0, 4.0)?;
    /// assert_eq!((g.kp(), g.ki(), g.tracking_time()), (2.0, 4.0, Some(0.5))); // T_t = k_p/k_i
    /// let plain = g.with_tracking_time(None)?;
    /// assert_eq!(plain.tracking_time(), None);
    /// assert!(g.with_tracking_time(Some(-1.0)).is_err());
    /// assert!(PiGains::new(2.0, 0.0).is_err()); // integral action is required
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(kp: f64, ki: f64) -> Result<Self, PlantError> {
        check_param("proportional gain k_p", kp, true)?;
        check_param("integral gain k_i", ki, true)?;
        Ok(Self {
            kp,
            ki,
            tracking_time: Some(kp / ki),
        })
    }

    /// Replaces the anti-windup tracking time (`None`: no anti-windup).
    /// See the example on [`PiGains::new`].
    ///
    /// # Errors
    /// [`PlantError::InvalidParameter`] if `Some(T_t)` is not finite and > 0.
    pub fn with_tracking_time(mut self, tracking_time: Option<f64>) -> Result<Self, PlantError> {
        if let Some(tt) = tracking_time {
            check_param("anti-windup tracking time T_t", tt, true)?;
        }
        self.tracking_time = tracking_time;
        Ok(self)
    }

    /// Proportional gain k_p.
    /// See the example on [`PiGains::new`].
    pub fn kp(&self) -> f64 {
        self.kp
    }
    /// Integral gain k_i.
    /// See the example on [`PiGains::new`].
    pub fn ki(&self) -> f64 {
        self.ki
    }
    /// Anti-windup tracking time T_t (`None`: anti-windup off).
    /// See the example on [`PiGains::new`].
    pub fn tracking_time(&self) -> Option<f64> {
        self.tracking_time
    }

    /// Back-calculation gain 1/(k_i T_t), 0 without anti-windup.
    #[inline]
    pub(crate) fn aw_gain(&self) -> f64 {
        self.tracking_time.map_or(0.0, |tt| 1.0 / (self.ki * tt))
    }
}

/// The loop-shaping rule used by [`PrimaryControl::design`]; the defaults
/// are those of the case study.
///
/// - Inner current loop, plant V_in/(L s + R_s): crossover ω_ci = 2π·f_ci
///   with k_p,i = ω_ci·L/V_in (the loop gain ≈ k_p,i V_in/(L s) crosses 1 at
///   ω_ci) and the PI zero a decade below, k_i,i = k_p,i·ω_ci/z_i.
/// - Outer voltage loop, plant ≈ 1/(C s) with the closed inner loop ≈ 1:
///   ω_cv = 2π·f_cv, k_p,v = ω_cv·C, k_i,v = k_p,v·ω_cv/z_v.
///
/// Defaults f_ci = 1 kHz, z_i = 10, f_cv = 150 Hz, z_v = 3. The droop
/// feedback R_vir·i_L adds a loop of gain k_p,v·R_vir (≈ 4–9 here) around
/// the current loop, which speeds it up (to ≈ 5–9 kHz in the averaged model)
/// and limits the voltage loop's proportional action to 1/R_vir; the slow
/// poles of the case-study microgrid linearised at its droop steady state
/// are then at ≈ 220 rad/s, damping ≥ 0.94, the fastest at ≈ 5.7·10⁴
/// rad/s — the zero ratio z_v = 3 (rather than 5–10) keeps the slow ones
/// this fast. Simulated 2 V steps of V* settle to 2 % in ≈ 16–17 ms (bus
/// voltages) and ≤ 24 ms (currents), well within the 50 ms asked for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PrimaryDesign {
    /// Inner current-loop crossover f_ci (Hz); must be below f_sw/2.
    pub current_bandwidth_hz: f64,
    /// Ratio z_i = ω_ci/ω_zero of the current PI (≥ 1).
    pub current_zero_ratio: f64,
    /// Outer voltage-loop crossover f_cv (Hz); must be below f_ci.
    pub voltage_bandwidth_hz: f64,
    /// Ratio z_v = ω_cv/ω_zero of the voltage PI (≥ 1).
    pub voltage_zero_ratio: f64,
    /// Back-calculation anti-windup on both loops with T_t = T_i.
    pub anti_windup: bool,
}

impl Default for PrimaryDesign {
    fn default() -> Self {
        Self {
            current_bandwidth_hz: 1000.0,
            current_zero_ratio: 10.0,
            voltage_bandwidth_hz: 150.0,
            voltage_zero_ratio: 3.0,
            anti_windup: true,
        }
    }
}

/// Signals of the primary layer at one instant (for diagnostics and the
/// secondary layer; the right-hand side computes the same values inline).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSignals {
    /// Droop reference V* = V_ref − R_vir·i_L + v_sec.
    pub v_star: f64,
    /// Voltage error e_v = V* − v_C.
    pub voltage_error: f64,
    /// Unsaturated current reference k_p,v·e_v + k_i,v·z_v.
    pub current_reference_command: f64,
    /// Current reference after its limits.
    pub current_reference: f64,
    /// Current error e_i = i_ref − i_L.
    pub current_error: f64,
    /// Unsaturated duty k_p,i·e_i + k_i,i·z_i.
    pub duty_command: f64,
    /// Applied duty, clamped to the converter's limits.
    pub duty: f64,
}

/// Primary control of one DG: droop V*ᵢ = V_ref − R_vir,i·Iᵢ + vᵢ (Iᵢ the
/// inductor current, vᵢ the secondary correction), an outer PI voltage loop
/// v_C → V* giving the current reference (limited to [i_min, i_max]) and an
/// inner PI current loop i_L → i_ref giving the duty (limited by the
/// converter), both with back-calculation anti-windup (see [`PiGains`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PrimaryControl {
    v_ref: f64,
    r_vir: f64,
    voltage: PiGains,
    current: PiGains,
    i_min: f64,
    i_max: f64,
}

impl PrimaryControl {
    /// A primary controller from explicit gains.
    ///
    /// # Errors
    /// [`PlantError::InvalidParameter`] if V_ref is not finite and > 0 or
    /// R_vir not finite and ≥ 0; [`PlantError::InvalidCurrentLimits`] unless
    /// i_min < i_max, both finite.
    ///
    /// # Example
    /// ```
    /// use paboc_plant::microgrid::{BuckConverter, PiGains, PrimaryControl};
    ///
    /// let conv = BuckConverter::new(80.0, 2.64e-3, 0.05, 2.2e-3, 60e3)?;
    /// let (gv, gi) = (PiGains::new(2.0, 100.0)?, PiGains::new(0.1, 50.0)?);
    /// let pc = PrimaryControl::new(48.0, 2.0, gv, gi, (-10.0, 10.0))?;
    /// assert_eq!((pc.v_ref(), pc.r_vir(), pc.current_limits()), (48.0, 2.0, (-10.0, 10.0)));
    /// assert_eq!((pc.voltage_gains(), pc.current_gains()), (gv, gi));
    /// // V* = V_ref − R_vir·i_L + v_sec = 48 − 2 + 0.5; e_v = V* − v_C = 1.5.
    /// let s = pc.signals(&conv, 1.0, 45.0, 0.0, 0.0, 0.5);
    /// assert_eq!((s.v_star, s.voltage_error), (46.5, 1.5));
    /// assert_eq!(s.current_reference, 3.0); // k_p,v·e_v, inside the limits
    /// assert_eq!((s.current_error, s.duty), (2.0, 0.2)); // k_p,i·e_i
    /// // Nothing saturated: the integrators see the plain errors.
    /// assert_eq!(pc.integrator_derivatives(&s), (1.5, 2.0));
    /// // A large error saturates i_ref at 10 A; back-calculation pulls z_v back.
    /// let s = pc.signals(&conv, 0.0, 30.0, 0.0, 0.0, 0.0);
    /// assert_eq!((s.current_reference_command, s.current_reference), (36.0, 10.0));
    /// assert!(pc.integrator_derivatives(&s).0 < s.voltage_error);
    /// // Switching anti-windup off leaves the plain integrator.
    /// let off = pc.clone().with_gains(gv.with_tracking_time(None)?, gi);
    /// assert_eq!(off.integrator_derivatives(&s).0, s.voltage_error);
    /// assert!(PrimaryControl::new(48.0, 2.0, gv, gi, (10.0, -10.0)).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(
        v_ref: f64,
        r_vir: f64,
        voltage: PiGains,
        current: PiGains,
        current_limits: (f64, f64),
    ) -> Result<Self, PlantError> {
        check_param("V_ref", v_ref, true)?;
        check_param("virtual resistance R_vir", r_vir, false)?;
        let (i_min, i_max) = current_limits;
        if !(i_min.is_finite() && i_max.is_finite() && i_min < i_max) {
            return Err(PlantError::InvalidCurrentLimits { i_min, i_max });
        }
        Ok(Self {
            v_ref,
            r_vir,
            voltage,
            current,
            i_min,
            i_max,
        })
    }

    /// Gains from the loop-shaping rule of [`PrimaryDesign`] for `converter`.
    ///
    /// # Errors
    /// [`PlantError::InvalidParameter`] for a bandwidth that is not finite
    /// and > 0, a zero ratio below 1, f_ci ≥ f_sw/2 (outside the averaged
    /// model's validity) or f_cv ≥ f_ci; the errors of [`Self::new`].
    ///
    /// # Example
    /// ```
    /// use paboc_plant::microgrid::{BuckConverter, PrimaryControl, PrimaryDesign};
    /// use std::f64::consts::PI;
    ///
    /// let conv = BuckConverter::new(80.0, 2.64e-3, 0.05, 2.2e-3, 60e3)?;
    /// let d = PrimaryDesign::default(); // f_ci = 1 kHz, z_i = 10, f_cv = 150 Hz, z_v = 3
    /// let pc = PrimaryControl::design(&conv, 48.0, 2.0, (-12.0, 12.0), &d)?;
    /// // k_p,i = ω_ci·L/V_in, k_i,i = k_p,i·ω_ci/z_i; k_p,v = ω_cv·C, k_i,v = k_p,v·ω_cv/z_v.
    /// let (wci, wcv) = (2.0 * PI * 1000.0, 2.0 * PI * 150.0);
    /// let kpi = wci * 2.64e-3 / 80.0;
    /// assert!((pc.current_gains().kp() - kpi).abs() < 1e-15);
    /// assert!((pc.current_gains().ki() - kpi * wci / 10.0).abs() < 1e-9);
    /// assert!((pc.voltage_gains().kp() - wcv * 2.2e-3).abs() < 1e-15);
    /// assert!((pc.voltage_gains().ki() - wcv * 2.2e-3 * wcv / 3.0).abs() < 1e-9);
    /// // A current loop at or above f_sw/2 is outside the averaged model: rejected.
    /// let fast = PrimaryDesign { current_bandwidth_hz: 30e3, ..d };
    /// assert!(PrimaryControl::design(&conv, 48.0, 2.0, (-12.0, 12.0), &fast).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn design(
        converter: &BuckConverter,
        v_ref: f64,
        r_vir: f64,
        current_limits: (f64, f64),
        design: &PrimaryDesign,
    ) -> Result<Self, PlantError> {
        check_param("current-loop bandwidth", design.current_bandwidth_hz, true)?;
        check_param("voltage-loop bandwidth", design.voltage_bandwidth_hz, true)?;
        for (what, z) in [
            ("current-loop zero ratio", design.current_zero_ratio),
            ("voltage-loop zero ratio", design.voltage_zero_ratio),
        ] {
            if !(z.is_finite() && z >= 1.0) {
                return Err(PlantError::InvalidParameter {
                    what,
                    value: z,
                    requirement: "finite and ≥ 1",
                });
            }
        }
        if design.current_bandwidth_hz >= 0.5 * converter.switching_frequency() {
            return Err(PlantError::InvalidParameter {
                what: "current-loop bandwidth",
                value: design.current_bandwidth_hz,
                requirement: "below half the switching frequency (averaged-model validity)",
            });
        }
        if design.voltage_bandwidth_hz >= design.current_bandwidth_hz {
            return Err(PlantError::InvalidParameter {
                what: "voltage-loop bandwidth",
                value: design.voltage_bandwidth_hz,
                requirement: "below the current-loop bandwidth (cascade)",
            });
        }
        let wci = 2.0 * PI * design.current_bandwidth_hz;
        let kpi = wci * converter.inductance() / converter.v_in();
        let kii = kpi * wci / design.current_zero_ratio;
        let wcv = 2.0 * PI * design.voltage_bandwidth_hz;
        let kpv = wcv * converter.capacitance();
        let kiv = kpv * wcv / design.voltage_zero_ratio;
        let mut current = PiGains::new(kpi, kii)?;
        let mut voltage = PiGains::new(kpv, kiv)?;
        if !design.anti_windup {
            current = current.with_tracking_time(None)?;
            voltage = voltage.with_tracking_time(None)?;
        }
        Self::new(v_ref, r_vir, voltage, current, current_limits)
    }

    /// Replaces the gains (e.g. to switch anti-windup off in one loop).
    /// See the example on [`PrimaryControl::new`].
    pub fn with_gains(mut self, voltage: PiGains, current: PiGains) -> Self {
        self.voltage = voltage;
        self.current = current;
        self
    }

    /// Reference voltage V_ref (V).
    /// See the example on [`PrimaryControl::new`].
    pub fn v_ref(&self) -> f64 {
        self.v_ref
    }
    /// Virtual (droop) resistance R_vir (Ω).
    /// See the example on [`PrimaryControl::new`].
    pub fn r_vir(&self) -> f64 {
        self.r_vir
    }
    /// Outer voltage-loop gains.
    /// See the example on [`PrimaryControl::new`].
    pub fn voltage_gains(&self) -> PiGains {
        self.voltage
    }
    /// Inner current-loop gains.
    /// See the example on [`PrimaryControl::new`].
    pub fn current_gains(&self) -> PiGains {
        self.current
    }
    /// Current-reference limits (i_min, i_max) (A).
    /// See the example on [`PrimaryControl::new`].
    pub fn current_limits(&self) -> (f64, f64) {
        (self.i_min, self.i_max)
    }

    /// The primary layer's signals for inductor current `i_l`, capacitor
    /// voltage `v_c`, integrator states `z_v`, `z_i` and secondary correction
    /// `v_sec`. Allocation-free.
    /// See the example on [`PrimaryControl::new`].
    #[inline]
    pub fn signals(
        &self,
        converter: &BuckConverter,
        i_l: f64,
        v_c: f64,
        z_v: f64,
        z_i: f64,
        v_sec: f64,
    ) -> ControlSignals {
        let v_star = self.v_ref - self.r_vir * i_l + v_sec;
        let e_v = v_star - v_c;
        let i_cmd = self.voltage.kp * e_v + self.voltage.ki * z_v;
        let i_ref = i_cmd.clamp(self.i_min, self.i_max);
        let e_i = i_ref - i_l;
        let d_cmd = self.current.kp * e_i + self.current.ki * z_i;
        ControlSignals {
            v_star,
            voltage_error: e_v,
            current_reference_command: i_cmd,
            current_reference: i_ref,
            current_error: e_i,
            duty_command: d_cmd,
            duty: converter.saturate_duty(d_cmd),
        }
    }

    /// Integrator derivatives (ż_v, ż_i) for the given signals.
    /// See the example on [`PrimaryControl::new`].
    #[inline]
    pub fn integrator_derivatives(&self, s: &ControlSignals) -> (f64, f64) {
        (
            s.voltage_error
                + self.voltage.aw_gain() * (s.current_reference - s.current_reference_command),
            s.current_error + self.current.aw_gain() * (s.duty - s.duty_command),
        )
    }
}
