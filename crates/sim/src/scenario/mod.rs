//! Scenario files: TOML, `version = 1`, unknown keys rejected.
//!
//! A scenario describes a whole PABOC study: the leaders' exosystem
//! ẋ_r = S x_r, y_r = R x_r and their initial states, the heterogeneous
//! followers ẋᵢ = Aᵢxᵢ + Bᵢ(uᵢ + γᵃᵢ), yᵢ = Cᵢxᵢ with their Riccati weights
//! Qᵢ, Uᵢ, the signed digraph, the tuning gains (q, α, c), the privacy masks,
//! the attacks per follower and layer, the protocol, the integrator and the
//! recording settings. Matrices are arrays of rows. The reference is
//! `docs/scenario-format.md`; the paper's case study ships as
//! `scenarios/paper.toml` and is embedded as [`PAPER_TOML`].
//!
//! [`Scenario::from_toml_str`] parses and validates in one go: every error
//! names the file, line, column and field (from the TOML spans), and shape
//! errors name the matrix and the expected size.

mod build;
pub mod overrides;
mod raw;
mod validate;

pub use build::attack_signal;
pub use validate::{
    AttackEntry, AttackLayer, AttackParams, FigureSettings, FollowerSpec, IntegratorMethod,
    IntegratorSettings, LeaderSpec, MaskSpec, Protocol, Scenario, SimulationSettings,
};

/// The paper's case study (`scenarios/paper.toml`), embedded as the default scenario.
pub const PAPER_TOML: &str = include_str!("../../../../scenarios/paper.toml");

/// The file name used in messages for the embedded default scenario.
pub const PAPER_NAME: &str = "<embedded scenarios/paper.toml>";

/// An invalid scenario: where and what.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {field}: {message}")]
pub struct ScenarioError {
    /// The file name as given by the caller.
    pub file: String,
    /// 1-based line of the offending value (0 when unknown).
    pub line: usize,
    /// 1-based column of the offending value (0 when unknown).
    pub column: usize,
    /// Dotted path of the field, e.g. `follower[3].A`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

/// Reads a scenario file: `(text, file name for messages)`, or a
/// [`ScenarioError`] with line 0 naming the file (shared by every scenario kind).
pub(crate) fn read_scenario_file(
    path: &std::path::Path,
) -> Result<(String, String), ScenarioError> {
    let file = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(src) => Ok((src, file)),
        Err(e) => Err(ScenarioError {
            file,
            line: 0,
            column: 0,
            field: String::new(),
            message: format!("cannot read: {e}"),
        }),
    }
}

/// Maps a byte offset of `src` to a 1-based (line, column), columns in characters.
pub(crate) fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(src.len());
    while !src.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

#[cfg(test)]
mod tests;
