//! The `[simulation]`, `[integrator]` and `[figures]` tables, with their
//! defaults.

use toml::Spanned;

use super::{
    Ctx, FigureSettings, IntegratorMethod, IntegratorSettings, Protocol, SimulationSettings,
};
use crate::scenario::ScenarioError;
use crate::scenario::raw;

impl Ctx<'_> {
    /// The `[simulation]` table (defaults: proposed protocol, [0, 20],
    /// record interval 0.01, blow-up 10¹²).
    pub(super) fn simulation(
        &self,
        raw_sim: Option<&Spanned<raw::RawSimulation>>,
    ) -> Result<SimulationSettings, ScenarioError> {
        let sim = raw_sim.map(Spanned::get_ref);
        let protocol = match sim.and_then(|s| s.protocol.as_ref()) {
            Some(p) => match p.get_ref().as_str() {
                "proposed" => Protocol::Proposed,
                "standard" => Protocol::Standard,
                other => {
                    return Err(self.err(
                        p.span(),
                        "simulation.protocol",
                        format!("unknown protocol `{other}` (expected `proposed` or `standard`)"),
                    ));
                }
            },
            None => Protocol::Proposed,
        };
        let t_start = match sim.and_then(|s| s.t_start.as_ref()) {
            Some(v) => {
                let t = self.finite(v, "simulation.t_start")?;
                if t < 0.0 {
                    return Err(self.err(
                        v.span(),
                        "simulation.t_start",
                        format!("is {t}: time must be ≥ 0"),
                    ));
                }
                t
            }
            None => 0.0,
        };
        let t_end = match sim.and_then(|s| s.t_end.as_ref()) {
            Some(v) => {
                let t = self.finite(v, "simulation.t_end")?;
                if t <= t_start {
                    return Err(self.err(
                        v.span(),
                        "simulation.t_end",
                        format!("is {t}: must be > t_start = {t_start}"),
                    ));
                }
                t
            }
            None => t_start + 20.0,
        };
        let record_interval = match sim.and_then(|s| s.record_interval.as_ref()) {
            Some(v) => self.positive(v, "simulation.record_interval")?,
            None => 0.01,
        };
        let blow_up = match sim.and_then(|s| s.blow_up.as_ref()) {
            Some(v) => self.positive(v, "simulation.blow_up")?,
            None => 1e12,
        };
        let phases = match sim.and_then(|s| s.phases.as_ref()) {
            Some(p) => {
                let mut out = Vec::new();
                for (k, w) in p.get_ref().iter().enumerate() {
                    if w.len() != 2 || !w.iter().all(|x| x.is_finite()) || w[0] >= w[1] {
                        return Err(self.err(
                            p.span(),
                            "simulation.phases",
                            format!(
                                "window {} is {w:?}: expected [t0, t1] with t0 < t1, finite",
                                k + 1
                            ),
                        ));
                    }
                    out.push([w[0], w[1]]);
                }
                out
            }
            None => Vec::new(),
        };
        Ok(SimulationSettings {
            protocol,
            t_start,
            t_end,
            record_interval,
            blow_up,
            phases,
        })
    }

    /// The `[integrator]` table (defaults: BDF, rtol 10⁻⁶, atol 10⁻⁹,
    /// at most 5·10⁷ steps; `rk4` needs a fixed step).
    pub(super) fn integrator(
        &self,
        raw_integ: Option<&Spanned<raw::RawIntegrator>>,
    ) -> Result<IntegratorSettings, ScenarioError> {
        let integ = raw_integ.map(Spanned::get_ref);
        let method = match integ.and_then(|s| s.method.as_ref()) {
            Some(p) => match p.get_ref().as_str() {
                "rosenbrock" => IntegratorMethod::Rosenbrock,
                "dopri5" => IntegratorMethod::Dopri5,
                "rk4" => IntegratorMethod::Rk4,
                "bdf" => IntegratorMethod::Bdf,
                other => {
                    return Err(self.err(
                        p.span(),
                        "integrator.method",
                        format!("unknown method `{other}` (expected `rosenbrock`, `bdf`, `dopri5` or `rk4`)"),
                    ));
                }
            },
            None => IntegratorMethod::Bdf,
        };
        let rtol = match integ.and_then(|s| s.rtol.as_ref()) {
            Some(v) => self.positive(v, "integrator.rtol")?,
            None => 1e-6,
        };
        let atol = match integ.and_then(|s| s.atol.as_ref()) {
            Some(v) => self.positive(v, "integrator.atol")?,
            None => 1e-9,
        };
        let step = match integ.and_then(|s| s.step.as_ref()) {
            Some(v) => Some(self.positive(v, "integrator.step")?),
            None => None,
        };
        if method == IntegratorMethod::Rk4 && step.is_none() {
            let span = raw_integ.map_or(0..0, Spanned::span);
            return Err(self.err(span, "integrator.step", "method `rk4` needs a fixed `step`"));
        }
        let max_step = match integ.and_then(|s| s.max_step.as_ref()) {
            Some(v) => Some(self.positive(v, "integrator.max_step")?),
            None => None,
        };
        let max_steps = match integ.and_then(|s| s.max_steps.as_ref()) {
            Some(v) => {
                let x = *v.get_ref();
                if x <= 0 {
                    return Err(self.err(
                        v.span(),
                        "integrator.max_steps",
                        format!("is {x}: must be > 0"),
                    ));
                }
                x as u64
            }
            None => 50_000_000,
        };
        let analytic_jacobian = match integ.and_then(|s| s.jacobian.as_ref()) {
            Some(p) => match p.get_ref().as_str() {
                "analytic" => true,
                "finite-differences" => false,
                other => {
                    return Err(self.err(
                        p.span(),
                        "integrator.jacobian",
                        format!(
                            "unknown Jacobian `{other}` (expected `analytic` or `finite-differences`)"
                        ),
                    ));
                }
            },
            None => true,
        };
        let linear_solver = match integ.and_then(|s| s.linear_solver.as_ref()) {
            Some(p) => match crate::integrate::LinearChoice::from_name(p.get_ref()) {
                Some(c) => c,
                None => {
                    return Err(self.err(
                        p.span(),
                        "integrator.linear_solver",
                        format!(
                            "unknown linear solver `{}` (expected `auto`, `dense`, `sparse-lu` or `gmres`)",
                            p.get_ref()
                        ),
                    ));
                }
            },
            None => crate::integrate::LinearChoice::Auto,
        };
        Ok(IntegratorSettings {
            method,
            analytic_jacobian,
            linear_solver,
            rtol,
            atol,
            step,
            max_step,
            max_steps,
        })
    }

    /// The `[figures]` table: snapshot times inside the run, and the leader
    /// and follower whose masks are drawn (`n` followers, `m_leaders` leaders).
    pub(super) fn figures(
        &self,
        raw_fig: Option<&Spanned<raw::RawFigures>>,
        sim: &SimulationSettings,
        n: usize,
        m_leaders: usize,
    ) -> Result<FigureSettings, ScenarioError> {
        let (t_start, t_end) = (sim.t_start, sim.t_end);
        let fig = raw_fig.map(Spanned::get_ref);
        let times = |v: Option<&Spanned<Vec<f64>>>,
                     field: &str,
                     default: Vec<f64>|
         -> Result<Vec<f64>, ScenarioError> {
            match v {
                Some(v) => {
                    if let Some(t) = v
                        .get_ref()
                        .iter()
                        .find(|t| !(t.is_finite() && **t >= t_start && **t <= t_end))
                    {
                        return Err(self.err(
                            v.span(),
                            field,
                            format!("time {t} is outside the run [{t_start}, {t_end}]"),
                        ));
                    }
                    Ok(v.get_ref().clone())
                }
                None => Ok(default),
            }
        };
        let snapshots_standard = times(
            fig.and_then(|f| f.snapshots_standard.as_ref()),
            "figures.snapshots_standard",
            vec![t_start],
        )?;
        let snapshots_proposed = times(
            fig.and_then(|f| f.snapshots_proposed.as_ref()),
            "figures.snapshots_proposed",
            vec![t_start],
        )?;
        let mask_leader = match fig.and_then(|f| f.mask_leader.as_ref()) {
            Some(v) => {
                let id = *v.get_ref();
                if id < n as i64 + 1 || id > (n + m_leaders) as i64 {
                    return Err(self.err(
                        v.span(),
                        "figures.mask_leader",
                        format!("leader {id} does not exist"),
                    ));
                }
                (id - n as i64 - 1) as usize
            }
            None => 0,
        };
        let mask_follower = match fig.and_then(|f| f.mask_follower.as_ref()) {
            Some(v) => {
                let id = *v.get_ref();
                if id < 1 || id > n as i64 {
                    return Err(self.err(
                        v.span(),
                        "figures.mask_follower",
                        format!("follower {id} does not exist"),
                    ));
                }
                (id - 1) as usize
            }
            None => 0,
        };
        Ok(FigureSettings {
            snapshots_standard,
            snapshots_proposed,
            mask_leader,
            mask_follower,
        })
    }
}
