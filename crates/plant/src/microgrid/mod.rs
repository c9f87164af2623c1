//! The DC microgrid of the paper's Section V: averaged buck converters with
//! droop and cascaded PI primary control on a resistive DC network.
//!
//! # Governing equations
//! DG i (a buck converter, [`BuckConverter`]) feeds bus i through its
//! output capacitor, so its capacitor voltage v_C,i *is* the bus voltage:
//!
//! - power stage (state-space average): L_i·di_L,i/dt = d_i·V_in,i −
//!   R_s,i·i_L,i − v_C,i and C_i·dv_C,i/dt = i_L,i − i_out,i, with the duty
//!   d_i = clamp(d_cmd,i, d_min, d_max) ⊆ [0, 1];
//! - network ([`DcNetwork`]): i_out,i = v_C,i/R_load,i + Σ_{lines (i,j)}
//!   (v_C,i − v_C,j)/R_ij = (G v_C)_i;
//! - droop ([`PrimaryControl`]): V*_i = V_ref − R_vir,i·i_L,i + v_i, with the
//!   secondary correction v_i the model's input i;
//! - outer voltage PI: e_v = V*_i − v_C,i, i_ref = sat_[i_min, i_max](k_p,v e_v +
//!   k_i,v z_v), ż_v = e_v + (i_ref − i_ref,cmd)/(k_i,v T_t,v);
//! - inner current PI: e_i = i_ref − i_L,i, d_cmd = k_p,i e_i + k_i,i z_i,
//!   ż_i = e_i + (d − d_cmd)/(k_i,i T_t,i).
//!
//! Anti-windup is back-calculation (not conditional integration) because it
//! keeps the right-hand side Lipschitz continuous, which the adaptive and
//! Rosenbrock integrators of `paboc-sim` need; the default tracking time is
//! T_t = T_i = k_p/k_i. The gains follow the loop-shaping rule of
//! [`PrimaryDesign`] (inner crossover 1 kHz, outer 150 Hz by default).
//!
//! # State, input and output layout of [`Microgrid`]
//! - states: `x[4i..4i+4] = [i_L,i, v_C,i, z_v,i, z_i,i]` for DG i (0-based),
//!   see [`DgState`] and [`Microgrid::state_index`];
//! - inputs: `u[i] = v_i`, the secondary correction of DG i;
//! - outputs: `y[i] = v_C,i` (bus voltages) for i < N, then `y[N + i] =
//!   i_L,i` (inductor currents).
//!
//! # Primary steady state
//! With integral action on both loops, an unsaturated equilibrium has e_v =
//! e_i = 0 and i_L = i_out, so the bus voltages solve the linear system
//! (I + R_vir G) v = V_ref·1 + v_sec, R_vir = diag(R_vir,i) (non-singular:
//! the eigenvalues of R_vir G are real and ≥ 0).
//! [`Microgrid::steady_state_primary`] solves it by LU (nalgebra) and checks
//! the relative residual against 1e-10; [`Microgrid::primary_steady_state_state`]
//! adds the integrator states z_v = I/k_i,v, z_i = d/k_i,i with d = (R_s I +
//! v)/V_in.
//!
//! References: averaged converter model: R. W. Erickson and D. Maksimović,
//! *Fundamentals of Power Electronics*, 2nd ed., Kluwer 2001, ch. 7 and 9 (loop
//! shaping); droop and hierarchical control: J. M. Guerrero, J. C. Vasquez, J.
//! Matas, L. G. de Vicuña and M. Castilla, "Hierarchical control of
//! droop-controlled AC and DC microgrids — a general approach toward
//! standardization", IEEE Trans. Ind. Electron. 58(1), 2011; back-calculation
//! anti-windup: K. J. Åström and T. Hägglund, *Advanced PID Control*, ISA 2006,
//! §3.5; the case study: Wang, Rajabinezhad, Zhang and Zuo (Section V).
//!
//! # Example
//! The primary (droop-only) steady state of the case study with v = 0, and a
//! check that it is an equilibrium of the full model:
//! ```
//! use paboc_plant::Dynamics;
//! use paboc_plant::microgrid::{Microgrid, MicrogridSpec};
//!
//! let mg = Microgrid::from_spec(&MicrogridSpec::case_study())?;
//! let v_sec = [0.0; 4];
//! let ss = mg.steady_state_primary(&v_sec)?;
//! // Droop alone leaves the buses well below 48 V (≈ 37.9 V) and shares the
//! // 15.2 A of load in inverse proportion to R_vir (≈ 5.0, 2.5, 2.5, 5.0 A).
//! assert!(ss.bus_voltages.iter().all(|&v| v > 37.0 && v < 39.0));
//! assert!((ss.currents[0] - 2.0 * ss.currents[1]).abs() < 0.1);
//! let x0 = mg.primary_steady_state_state(&v_sec)?;
//! let mut dx = vec![0.0; mg.n_states()];
//! mg.derivative(0.0, &x0, &v_sec, &mut dx);
//! assert!(dx.iter().all(|d| d.abs() < 1e-6));
//! # Ok::<(), paboc_plant::PlantError>(())
//! ```

mod control;
mod converter;
mod network;
mod spec;

pub use control::{ControlSignals, PiGains, PrimaryControl, PrimaryDesign};
pub use converter::BuckConverter;
pub use network::{DcNetwork, Line};
pub use spec::{DEFAULT_CURRENT_LIMIT_FACTOR, DgSpec, LineSpec, MicrogridSpec};

use nalgebra::{DMatrix, DVector};

use crate::{Dynamics, PlantError};
use converter::check_param;

/// Number of states per DG: `[i_L, v_C, z_v, z_i]`.
pub const STATES_PER_DG: usize = 4;

/// Relative residual tolerance of the primary steady-state solve.
pub const STEADY_STATE_TOLERANCE: f64 = 1e-10;

/// The states of one DG, in their order within its block of
/// [`STATES_PER_DG`] states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DgState {
    /// Inductor current i_L (A).
    InductorCurrent = 0,
    /// Capacitor (= bus) voltage v_C (V).
    BusVoltage = 1,
    /// Voltage-loop integrator z_v = ∫e_v (V·s).
    VoltageIntegrator = 2,
    /// Current-loop integrator z_i = ∫e_i (A·s).
    CurrentIntegrator = 3,
}

/// One distributed generator: converter, primary control and rating.
#[derive(Debug, Clone, PartialEq)]
pub struct DistributedGenerator {
    converter: BuckConverter,
    control: PrimaryControl,
    rated_current: f64,
}

impl DistributedGenerator {
    /// A DG from its converter, primary control and rated current (A).
    /// See the example on [`Microgrid::from_spec`].
    ///
    /// # Errors
    /// [`PlantError::InvalidParameter`] unless the rated current is finite
    /// and > 0.
    pub fn new(
        converter: BuckConverter,
        control: PrimaryControl,
        rated_current: f64,
    ) -> Result<Self, PlantError> {
        check_param("rated current", rated_current, true)?;
        Ok(Self {
            converter,
            control,
            rated_current,
        })
    }
    /// The power stage.
    /// See the example on [`Microgrid::from_spec`].
    pub fn converter(&self) -> &BuckConverter {
        &self.converter
    }
    /// The primary control.
    /// See the example on [`Microgrid::from_spec`].
    pub fn control(&self) -> &PrimaryControl {
        &self.control
    }
    /// Rated current I_rated (A).
    /// See the example on [`Microgrid::from_spec`].
    pub fn rated_current(&self) -> f64 {
        self.rated_current
    }
}

/// The droop (primary-only) steady state for given secondary corrections.
#[derive(Debug, Clone, PartialEq)]
pub struct PrimarySteadyState {
    /// Bus (capacitor) voltages v_C,i (V).
    pub bus_voltages: Vec<f64>,
    /// Inductor currents I_i = i_out,i (A).
    pub currents: Vec<f64>,
    /// Duty cycles d_i = (R_s,i I_i + v_i)/V_in,i.
    pub duties: Vec<f64>,
    /// Relative residual ‖(I + R_vir G) v − b‖∞ / max(‖b‖∞, 1) of the solve.
    pub residual: f64,
}

/// A DC microgrid: network, DGs (DG i on bus i) and their primary control.
/// Implements [`Dynamics`] with the layout of the [module docs](self).
#[derive(Debug, Clone, PartialEq)]
pub struct Microgrid {
    network: DcNetwork,
    dgs: Vec<DistributedGenerator>,
}

impl Microgrid {
    /// A microgrid from its network and one DG per bus.
    /// See the example on [`Microgrid::from_spec`].
    ///
    /// # Errors
    /// [`PlantError::NoGenerators`] without DGs; [`PlantError::Dimension`]
    /// if the number of DGs differs from the number of buses.
    pub fn new(network: DcNetwork, dgs: Vec<DistributedGenerator>) -> Result<Self, PlantError> {
        if dgs.is_empty() {
            return Err(PlantError::NoGenerators);
        }
        if dgs.len() != network.n_buses() {
            return Err(PlantError::Dimension {
                what: "DGs (one per bus)",
                expected: network.n_buses(),
                got: dgs.len(),
            });
        }
        Ok(Self { network, dgs })
    }

    /// Builds and validates a microgrid from its description: each DG's
    /// primary gains come from [`PrimaryControl::design`] with the spec's
    /// [`PrimaryDesign`].
    ///
    /// # Errors
    /// Component errors wrapped in [`PlantError::Element`] (naming the
    /// 1-based DG, bus or line), [`PlantError::LineEndpoint`],
    /// [`PlantError::DisconnectedNetwork`], [`PlantError::NoGenerators`].
    ///
    /// # Example
    /// ```
    /// use paboc_plant::Dynamics;
    /// use paboc_plant::microgrid::{DgState, DistributedGenerator, Microgrid, MicrogridSpec};
    ///
    /// let spec = MicrogridSpec::case_study();
    /// let mg = Microgrid::from_spec(&spec)?;
    /// assert_eq!((mg.n_dgs(), mg.network().n_buses(), mg.dgs().len()), (4, 4, 4));
    /// assert_eq!(mg.virtual_resistances(), vec![2.0, 4.0, 4.0, 2.0]);
    /// assert_eq!(mg.rated_currents(), vec![6.0, 3.0, 3.0, 6.0]);
    /// let dg = &mg.dgs()[1];
    /// assert_eq!((dg.rated_current(), dg.converter().v_in(), dg.control().r_vir()), (3.0, 80.0, 4.0));
    /// // Layout: x[4i..4i+4] = [i_L, v_C, z_v, z_i].
    /// assert_eq!(Microgrid::state_index(2, DgState::BusVoltage), 9);
    /// assert_eq!((mg.n_states(), mg.n_inputs(), mg.n_outputs()), (16, 4, 8));
    ///
    /// // At the primary steady state ẋ = 0 and the droop law holds: v = V_ref − R_vir·I.
    /// let v_sec = [0.0; 4];
    /// let ss = mg.steady_state_primary(&v_sec)?;
    /// assert!(ss.residual <= 1e-10);
    /// let x = mg.primary_steady_state_state(&v_sec)?;
    /// let (v, i) = (mg.bus_voltages(&x), mg.inductor_currents(&x));
    /// for k in 0..4 {
    ///     assert!((v[k] - (48.0 - mg.virtual_resistances()[k] * i[k])).abs() < 1e-9);
    ///     assert!((v[k] - ss.bus_voltages[k]).abs() < 1e-12 && (i[k] - ss.currents[k]).abs() < 1e-12);
    ///     assert!(mg.control_signals(k, &x, &v_sec).voltage_error.abs() < 1e-9);
    /// }
    /// let mut dx = vec![0.0; 16];
    /// mg.derivative(0.0, &x, &v_sec, &mut dx);
    /// assert!(dx.iter().all(|d| d.abs() < 1e-6));
    ///
    /// // The same microgrid from its parts.
    /// let dgs: Vec<DistributedGenerator> = mg.dgs().to_vec();
    /// let again = Microgrid::new(mg.network().clone(), dgs.clone())?;
    /// assert_eq!(again, mg);
    /// assert!(Microgrid::new(mg.network().clone(), dgs[..3].to_vec()).is_err()); // 3 DGs, 4 buses
    /// assert!(DistributedGenerator::new(dg.converter().clone(), dg.control().clone(), 0.0).is_err());
    /// assert!(mg.steady_state_primary(&[0.0; 3]).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn from_spec(spec: &MicrogridSpec) -> Result<Self, PlantError> {
        if spec.dgs.is_empty() {
            return Err(PlantError::NoGenerators);
        }
        let n = spec.dgs.len();
        let mut lines = Vec::with_capacity(spec.lines.len());
        for (k, l) in spec.lines.iter().enumerate() {
            // 1-based labels; 0 or > n is out of range.
            if l.from == 0 || l.to == 0 || l.from > n || l.to > n {
                return Err(PlantError::LineEndpoint {
                    line: k + 1,
                    from: l.from,
                    to: l.to,
                    n_buses: n,
                });
            }
            lines.push(Line {
                from: l.from - 1,
                to: l.to - 1,
                resistance: l.resistance,
            });
        }
        let network = DcNetwork::new(spec.dgs.iter().map(|d| d.load_resistance).collect(), lines)?;
        let mut dgs = Vec::with_capacity(n);
        for (i, d) in spec.dgs.iter().enumerate() {
            let wrap = |e| PlantError::Element {
                element: "DG",
                label: i + 1,
                source: Box::new(e),
            };
            let dg = (|| {
                let conv = BuckConverter::new(
                    d.v_in,
                    d.inductance,
                    d.series_resistance,
                    d.capacitance,
                    d.switching_frequency,
                )?
                .with_duty_limits(d.duty_limits[0], d.duty_limits[1])?;
                check_param("rated current", d.rated_current, true)?;
                let limits = match d.current_limits {
                    Some([lo, hi]) => (lo, hi),
                    None => {
                        let m = DEFAULT_CURRENT_LIMIT_FACTOR * d.rated_current;
                        (-m, m)
                    }
                };
                let ctl =
                    PrimaryControl::design(&conv, spec.v_ref, d.r_vir, limits, &spec.primary)?;
                DistributedGenerator::new(conv, ctl, d.rated_current)
            })()
            .map_err(wrap)?;
            dgs.push(dg);
        }
        Self::new(network, dgs)
    }

    /// Number of DGs N (= buses).
    /// See the example on [`Microgrid::from_spec`].
    pub fn n_dgs(&self) -> usize {
        self.dgs.len()
    }
    /// The network.
    /// See the example on [`Microgrid::from_spec`].
    pub fn network(&self) -> &DcNetwork {
        &self.network
    }
    /// The DGs, DG i on bus i.
    /// See the example on [`Microgrid::from_spec`].
    pub fn dgs(&self) -> &[DistributedGenerator] {
        &self.dgs
    }
    /// Virtual resistances R_vir,i (Ω).
    /// See the example on [`Microgrid::from_spec`].
    pub fn virtual_resistances(&self) -> Vec<f64> {
        self.dgs.iter().map(|d| d.control.r_vir()).collect()
    }
    /// Rated currents I_rated,i (A).
    /// See the example on [`Microgrid::from_spec`].
    pub fn rated_currents(&self) -> Vec<f64> {
        self.dgs.iter().map(|d| d.rated_current).collect()
    }

    /// Index of state `which` of DG `dg` (0-based) in the state vector.
    /// See the example on [`Microgrid::from_spec`].
    #[inline]
    pub fn state_index(dg: usize, which: DgState) -> usize {
        STATES_PER_DG * dg + which as usize
    }

    /// Bus voltages v_C,i from a state vector.
    /// See the example on [`Microgrid::from_spec`].
    pub fn bus_voltages(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n_dgs())
            .map(|i| x[Self::state_index(i, DgState::BusVoltage)])
            .collect()
    }
    /// Inductor currents i_L,i from a state vector.
    /// See the example on [`Microgrid::from_spec`].
    pub fn inductor_currents(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n_dgs())
            .map(|i| x[Self::state_index(i, DgState::InductorCurrent)])
            .collect()
    }

    /// The primary-layer signals of DG `dg` (0-based) at state `x` with
    /// secondary corrections `u` (allocation-free).
    /// See the example on [`Microgrid::from_spec`].
    #[inline]
    pub fn control_signals(&self, dg: usize, x: &[f64], u: &[f64]) -> ControlSignals {
        let o = STATES_PER_DG * dg;
        let g = &self.dgs[dg];
        g.control
            .signals(&g.converter, x[o], x[o + 1], x[o + 2], x[o + 3], u[dg])
    }

    fn check_v_sec(&self, v_sec: &[f64]) -> Result<(), PlantError> {
        if v_sec.len() != self.n_dgs() {
            return Err(PlantError::Dimension {
                what: "secondary corrections v_sec",
                expected: self.n_dgs(),
                got: v_sec.len(),
            });
        }
        if let Some((index, &value)) = v_sec.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(PlantError::NonFiniteVector {
                what: "secondary corrections v_sec",
                index,
                value,
            });
        }
        Ok(())
    }

    /// The droop steady state with ideal voltage tracking, v = V_ref −
    /// R_vir I + v_sec and I = G v, by LU of (I + R_vir G).
    /// See the example on [`Microgrid::from_spec`].
    ///
    /// # Errors
    /// [`PlantError::Dimension`] / [`PlantError::NonFiniteVector`] for a bad
    /// `v_sec`; [`PlantError::SteadyStateResidual`] if the relative residual
    /// exceeds [`STEADY_STATE_TOLERANCE`]; [`PlantError::SteadyStateSaturated`]
    /// if a DG's current or duty lies outside its limits there (the
    /// unsaturated equilibrium then does not exist).
    pub fn steady_state_primary(&self, v_sec: &[f64]) -> Result<PrimarySteadyState, PlantError> {
        self.check_v_sec(v_sec)?;
        let n = self.n_dgs();
        let g = self.network.conductance_matrix();
        let r = DMatrix::from_diagonal(&DVector::from_iterator(
            n,
            self.dgs.iter().map(|d| d.control.r_vir()),
        ));
        let a = DMatrix::identity(n, n) + &r * &g;
        let b = DVector::from_iterator(
            n,
            self.dgs
                .iter()
                .zip(v_sec)
                .map(|(d, &vs)| d.control.v_ref() + vs),
        );
        let v = a
            .clone()
            .lu()
            .solve(&b)
            .ok_or(PlantError::SteadyStateResidual {
                residual: f64::INFINITY,
                tolerance: STEADY_STATE_TOLERANCE,
            })?;
        let residual = (&a * &v - &b).amax() / b.amax().max(1.0);
        if residual.is_nan() || residual > STEADY_STATE_TOLERANCE {
            return Err(PlantError::SteadyStateResidual {
                residual,
                tolerance: STEADY_STATE_TOLERANCE,
            });
        }
        let currents = &g * &v;
        let mut duties = Vec::with_capacity(n);
        for (k, d) in self.dgs.iter().enumerate() {
            let i = currents[k];
            let (lo, hi) = d.control.current_limits();
            if !(lo..=hi).contains(&i) {
                return Err(PlantError::SteadyStateSaturated {
                    dg: k + 1,
                    quantity: "inductor current",
                    value: i,
                    lower: lo,
                    upper: hi,
                });
            }
            let c = &d.converter;
            let duty = (c.series_resistance() * i + v[k]) / c.v_in();
            let (dlo, dhi) = c.duty_limits();
            if !(dlo..=dhi).contains(&duty) {
                return Err(PlantError::SteadyStateSaturated {
                    dg: k + 1,
                    quantity: "duty",
                    value: duty,
                    lower: dlo,
                    upper: dhi,
                });
            }
            duties.push(duty);
        }
        Ok(PrimarySteadyState {
            bus_voltages: v.iter().copied().collect(),
            currents: currents.iter().copied().collect(),
            duties,
            residual,
        })
    }

    /// The state x at the primary steady state (see
    /// [`Self::steady_state_primary`]), with integrators z_v,i = I_i/k_i,v
    /// and z_i,i = d_i/k_i,i so that ẋ = 0 there.
    /// See the example on [`Microgrid::from_spec`].
    ///
    /// # Errors
    /// Those of [`Self::steady_state_primary`].
    pub fn primary_steady_state_state(&self, v_sec: &[f64]) -> Result<Vec<f64>, PlantError> {
        let ss = self.steady_state_primary(v_sec)?;
        let mut x = vec![0.0; self.n_states()];
        for (k, d) in self.dgs.iter().enumerate() {
            let o = STATES_PER_DG * k;
            x[o] = ss.currents[k];
            x[o + 1] = ss.bus_voltages[k];
            x[o + 2] = ss.currents[k] / d.control.voltage_gains().ki();
            x[o + 3] = ss.duties[k] / d.control.current_gains().ki();
        }
        Ok(x)
    }
}

impl Dynamics for Microgrid {
    fn n_states(&self) -> usize {
        STATES_PER_DG * self.dgs.len()
    }
    fn n_inputs(&self) -> usize {
        self.dgs.len()
    }
    fn n_outputs(&self) -> usize {
        2 * self.dgs.len()
    }

    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        debug_assert!(x.len() == self.n_states() && dx.len() == self.n_states());
        debug_assert_eq!(u.len(), self.n_inputs());
        for (k, g) in self.dgs.iter().enumerate() {
            let o = STATES_PER_DG * k;
            let s = self.control_signals(k, x, u);
            let i_out = self
                .network
                .bus_current(k, |j| x[Self::state_index(j, DgState::BusVoltage)]);
            let (di, dv) = g
                .converter
                .averaged_derivative(x[o], x[o + 1], s.duty, i_out);
            let (dzv, dzi) = g.control.integrator_derivatives(&s);
            dx[o] = di;
            dx[o + 1] = dv;
            dx[o + 2] = dzv;
            dx[o + 3] = dzi;
        }
    }

    fn output(&self, x: &[f64], y: &mut [f64]) {
        let n = self.dgs.len();
        debug_assert!(x.len() == self.n_states() && y.len() == 2 * n);
        for k in 0..n {
            y[k] = x[Self::state_index(k, DgState::BusVoltage)];
            y[n + k] = x[Self::state_index(k, DgState::InductorCurrent)];
        }
    }

    /// The exact Jacobian of the piecewise-linear right-hand side (a
    /// saturated limiter contributes slope 0; at a limit exactly the
    /// unsaturated slope is used). Row-major, n × n.
    fn state_jacobian(&self, _t: f64, x: &[f64], u: &[f64], jac: &mut [f64]) -> bool {
        let ns = self.n_states();
        debug_assert_eq!(jac.len(), ns * ns);
        jac.fill(0.0);
        for (k, g) in self.dgs.iter().enumerate() {
            let o = STATES_PER_DG * k;
            let s = self.control_signals(k, x, u);
            let (c, ctl) = (&g.converter, &g.control);
            let (vg, cg) = (ctl.voltage_gains(), ctl.current_gains());
            let (ilo, ihi) = ctl.current_limits();
            let (dlo, dhi) = c.duty_limits();
            // Partial derivatives w.r.t. the local block [i_L, v_C, z_v, z_i].
            let de_v = [-ctl.r_vir(), -1.0, 0.0, 0.0];
            let di_cmd = de_v.map(|e| vg.kp() * e);
            let di_cmd = [di_cmd[0], di_cmd[1], vg.ki(), 0.0];
            let i_free = s.current_reference_command >= ilo && s.current_reference_command <= ihi;
            let di_ref = if i_free { di_cmd } else { [0.0; 4] };
            let de_i = [di_ref[0] - 1.0, di_ref[1], di_ref[2], di_ref[3]];
            let dd_cmd = [
                cg.kp() * de_i[0],
                cg.kp() * de_i[1],
                cg.kp() * de_i[2],
                cg.kp() * de_i[3] + cg.ki(),
            ];
            let d_free = s.duty_command >= dlo && s.duty_command <= dhi;
            let dd = if d_free { dd_cmd } else { [0.0; 4] };
            let (av, ai) = (vg.aw_gain(), cg.aw_gain());
            for m in 0..STATES_PER_DG {
                let col = o + m;
                let rs_or_1 = match m {
                    0 => c.series_resistance(),
                    1 => 1.0,
                    _ => 0.0,
                };
                jac[o * ns + col] = (c.v_in() * dd[m] - rs_or_1) / c.inductance();
                jac[(o + 2) * ns + col] = de_v[m] + av * (di_ref[m] - di_cmd[m]);
                jac[(o + 3) * ns + col] = de_i[m] + ai * (dd[m] - dd_cmd[m]);
            }
            // dv_C/dt = (i_L − G v)/C.
            let row = (o + 1) * ns;
            let cap = c.capacitance();
            jac[row + o] = 1.0 / cap;
            let mut diag = self.network.load_conductance(k);
            for &(j, gl) in self.network.neighbours(k) {
                diag += gl;
                jac[row + Self::state_index(j, DgState::BusVoltage)] += gl / cap;
            }
            jac[row + o + 1] -= diag / cap;
        }
        true
    }
}

#[cfg(test)]
mod tests;
