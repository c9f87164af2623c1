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
mod locate;
mod mask_kind;
pub mod overrides;
mod raw;
mod split;
mod validate;

pub use build::attack_signal;
pub use validate::{
    AttackEntry, AttackLayer, AttackParams, FigureSettings, FollowerSpec, IntegratorMethod,
    IntegratorSettings, LeaderSpec, MaskKind, MaskSpec, Masking, Protocol, Scenario,
    SimulationSettings,
};

/// The paper's case study (`scenarios/paper.toml`), embedded as the default scenario.
pub const PAPER_TOML: &str = include_str!("../../../../scenarios/paper.toml");

/// The file name used in messages for the embedded default scenario.
pub const PAPER_NAME: &str = "<embedded scenarios/paper.toml>";

/// An invalid scenario: where and what.
///
/// Displayed as `file:line:column: field: message`; a file-level error (line
/// 0: unreadable, not a regular file, too large) as `file: message`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.render())]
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

impl ScenarioError {
    fn render(&self) -> String {
        match (self.line, self.field.is_empty()) {
            (0, true) => format!("{}: {}", self.file, self.message),
            (0, false) => format!("{}: {}: {}", self.file, self.field, self.message),
            (_, true) => format!(
                "{}:{}:{}: {}",
                self.file, self.line, self.column, self.message
            ),
            (_, false) => format!(
                "{}:{}:{}: {}: {}",
                self.file, self.line, self.column, self.field, self.message
            ),
        }
    }
}

/// The most bytes read from a scenario file (64 MiB): a larger file is
/// rejected before it is parsed (`check /dev/zero` once read until memory
/// ran out).
pub const MAX_SCENARIO_BYTES: u64 = 64 << 20;

/// Reads a scenario file: `(text, file name for messages)`, or a
/// [`ScenarioError`] naming the file (shared by every scenario kind).
///
/// Only regular files are read (a FIFO blocked forever, a device such as
/// `/dev/zero` never ends), at most [`MAX_SCENARIO_BYTES`]; the text must be
/// UTF-8, and invalid UTF-8 is reported with its byte offset, line and column.
pub(crate) fn read_scenario_file(
    path: &std::path::Path,
) -> Result<(String, String), ScenarioError> {
    use std::io::Read as _;
    let file = path.display().to_string();
    let fail = |message: String| ScenarioError {
        file: file.clone(),
        line: 0,
        column: 0,
        field: String::new(),
        message,
    };
    let kind = |m: &std::fs::Metadata| {
        let t = m.file_type();
        if t.is_dir() {
            "a directory"
        } else {
            #[cfg(unix)]
            {
                use std::os::unix::fs::FileTypeExt as _;
                if t.is_fifo() {
                    return "a FIFO";
                } else if t.is_char_device() || t.is_block_device() {
                    return "a device";
                } else if t.is_socket() {
                    return "a socket";
                }
            }
            "not a regular file"
        }
    };
    // Checked before opening: opening a FIFO for reading blocks.
    let meta = std::fs::metadata(path).map_err(|e| fail(format!("cannot read: {e}")))?;
    if !meta.is_file() {
        return Err(fail(format!(
            "is {}, not a regular file: refusing to read it as a scenario",
            kind(&meta)
        )));
    }
    let f = std::fs::File::open(path).map_err(|e| fail(format!("cannot read: {e}")))?;
    let mut bytes = Vec::new();
    f.take(MAX_SCENARIO_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| fail(format!("cannot read: {e}")))?;
    if bytes.len() as u64 > MAX_SCENARIO_BYTES {
        return Err(fail(format!(
            "larger than the limit of {} MiB for a scenario file",
            MAX_SCENARIO_BYTES >> 20
        )));
    }
    decode_scenario_bytes(bytes, &file).map(|src| (src, file))
}

/// The text of a scenario file's bytes, or a [`ScenarioError`] giving the
/// byte offset, line and column of the first invalid UTF-8 sequence.
pub fn decode_scenario_bytes(bytes: Vec<u8>, file: &str) -> Result<String, ScenarioError> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let prefix = String::from_utf8_lossy(&e.as_bytes()[..at]);
        let (line, column) = line_col(&prefix, at);
        ScenarioError {
            file: file.to_owned(),
            line,
            column,
            field: String::new(),
            message: format!(
                "invalid UTF-8 at byte offset {at} (byte 0x{:02x}): a scenario file must be UTF-8",
                e.as_bytes()[at]
            ),
        }
    })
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
