//! Closed-loop simulation of PABOC scenarios: assembly, integration, metrics
//! and recording.
//!
//! This crate wires the layers of the paper's Section III into one closed
//! loop ([`closed_loop`]) and integrates it ([`integrate`]):
//!
//! ```text
//! ẋ_r = S x_r                                        leaders (exosystem)
//! ζ̇ᵢ = Sζᵢ + exp(ϑᵢ)ξ̆ᵢ + γᴼᴸᵢ,  ϑ̇ᵢ = qᵢ‖ξ̆ᵢ‖²         observer layer (eqs. 18, 21)
//! uᵢ = Kᵢxᵢ + Hᵢζᵢ − γ̂ᵢ,  ρ̂̇ᵢ = αᵢ‖εᵢᵀPᵢBᵢ‖             cyber-physical layer
//! ẋᵢ = Aᵢxᵢ + Bᵢ(uᵢ + γᵃᵢ),  yᵢ = Cᵢxᵢ                  attacked followers
//! ```
//!
//! and measures, every record interval, the neighbourhood bipartite output
//! containment error e^s_{yᵢ} (eq. 17, [`metrics`]) and the exact distance of
//! yᵢ to the convex hull of {±y_r} ([`hull`]). Scenarios are TOML files
//! ([`scenario`]); results go to CSV, MCAP, JSON and figures ([`record`]).
//!
//! # Example: the paper's case study, proposed protocol, first two seconds
//!
//! ```
//! use paboc_sim::scenario::{Protocol, Scenario};
//! use paboc_sim::{design::design_all, run::{run, RunConfig}};
//!
//! let scenario = Scenario::paper();
//! let designs = design_all(&scenario)?;
//! let mut cfg = RunConfig::new(Protocol::Proposed);
//! cfg.t_end = Some(2.0);
//! let result = run(&scenario, &designs, &cfg)?;
//! assert!(result.summary.status.describe() == "completed");
//! println!("max distance to the hull over [0, 2] s: {:?}", result.max_dist(0.0, 2.0));
//! # Ok::<(), paboc_sim::SimError>(())
//! ```
//!
//! References: the paper (Wang, Rajabinezhad, Zhang, Zuo), Section III and the
//! case study of Section V; integrators and geometry: see their modules.

pub mod check;
pub mod closed_loop;
pub mod compare;
pub mod design;
pub mod driver;
pub mod eavesdrop;
pub mod envelope;
pub mod figures;
pub mod generate;
pub mod hull;
pub mod metrics;
pub mod microgrid;
pub mod precision;
pub mod record;
pub mod run;
pub mod scale;
pub mod scenario;

/// The integrators, re-exported from [`paboc_ode`] (they lived here before the crate split;
/// `paboc_sim::integrate::…` paths keep working).
pub use paboc_ode as integrate;

/// The code blocks of the workspace README ("Use as a library"), compiled and
/// run as doctests so that the snippet there cannot go stale.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
mod readme {}

use std::path::PathBuf;

/// Errors of the simulation crate, wrapping those of the layers below.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Invalid scenario file.
    #[error(transparent)]
    Scenario(#[from] scenario::ScenarioError),
    /// Graph construction or analysis.
    #[error("graph: {0}")]
    Graph(#[from] paboc_graph::GraphError),
    /// The regulator design of one follower failed.
    #[error("design of follower {follower}: {source}")]
    Design {
        /// The follower's label (1-based).
        follower: usize,
        /// The reason.
        source: paboc_regulator::RegulatorError,
    },
    /// The pieces of a network do not fit together.
    #[error("network: {0}")]
    Network(#[from] closed_loop::NetworkError),
    /// An evaluation failed at one follower.
    #[error("follower {follower}: {source}")]
    Follower {
        /// The follower's label (1-based).
        follower: usize,
        /// The reason.
        source: Box<SimError>,
    },
    /// A derivative came out non-finite.
    #[error("{what} has non-finite entry {value} at index {index} (0-based) at t = {t}")]
    NonFiniteDerivative {
        /// Which derivative.
        what: &'static str,
        /// Index.
        index: usize,
        /// The value.
        value: f64,
        /// The time.
        t: f64,
    },
    /// Plant or attack construction.
    #[error("plant: {0}")]
    Plant(#[from] paboc_plant::PlantError),
    /// Observer layer.
    #[error("observer: {0}")]
    Observer(#[from] paboc_observer::ObserverError),
    /// Cyber-physical layer.
    #[error("controller: {0}")]
    Controller(#[from] paboc_controller::ControllerError),
    /// Integrator set-up.
    #[error("integrator: {0}")]
    Integrate(#[from] integrate::IntegrateError),
    /// Recording.
    #[error("recording: {0}")]
    Record(#[from] record::RecordError),
    /// Hull distance.
    #[error("hull distance: {0}")]
    Hull(#[from] hull::HullError),
    /// Metrics.
    #[error("metrics: {0}")]
    Metrics(#[from] metrics::MetricsError),
    /// A time setting out of range.
    #[error("invalid {what} = {value}: must be {requirement}")]
    InvalidTime {
        /// Which setting.
        what: &'static str,
        /// The value.
        value: f64,
        /// What it must satisfy.
        requirement: String,
    },
    /// A study (eavesdropper, attack envelope) could not be carried out.
    #[error("{study}: {message}")]
    Study {
        /// Which study.
        study: &'static str,
        /// What went wrong.
        message: String,
    },
    /// File system.
    #[error("{}: {message}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}
