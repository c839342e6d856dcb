//! TOML scenario schema (serde, `deny_unknown_fields`), validation with errors that name the
//! file, key and allowed range, and scene construction. Units are SI unless a key says
//! otherwise (`frequency_hz`, `unit = "mm"`), converted once at load.

mod build;
mod schema;
mod validate;

pub use build::{build, random_rotation, time_step_estimate, Built, InletRunner, InletState};
pub use schema::*;

use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{file}: cannot read: {message}")]
    Io { file: PathBuf, message: String },
    #[error("{file}: {message}")]
    Parse { file: PathBuf, message: String },
    #[error("{file}: key `{key}`: {message}")]
    Invalid { file: PathBuf, key: String, message: String },
}

impl ConfigError {
    pub fn invalid(file: &Path, key: impl Into<String>, message: impl Into<String>) -> ConfigError {
        ConfigError::Invalid { file: file.to_path_buf(), key: key.into(), message: message.into() }
    }
}

/// A scenario as loaded: the parsed schema, its source text and where it came from.
#[derive(Clone, Debug)]
pub struct LoadedScenario {
    pub scenario: Scenario,
    pub text: String,
    pub file: PathBuf,
}

impl LoadedScenario {
    /// Directory against which relative paths in the scenario resolve.
    pub fn base_dir(&self) -> PathBuf {
        self.file.parent().map(Path::to_path_buf).unwrap_or_default()
    }
}

/// Parses and validates scenario text; `file` labels errors and anchors relative paths.
pub fn parse(text: &str, file: &Path) -> Result<LoadedScenario, ConfigError> {
    let scenario: Scenario = toml::from_str(text)
        .map_err(|e| ConfigError::Parse { file: file.to_path_buf(), message: e.to_string().trim_end().to_string() })?;
    validate::validate(&scenario, file)?;
    Ok(LoadedScenario { scenario, text: text.to_string(), file: file.to_path_buf() })
}

pub fn load(file: &Path) -> Result<LoadedScenario, ConfigError> {
    let text = std::fs::read_to_string(file)
        .map_err(|e| ConfigError::Io { file: file.to_path_buf(), message: e.to_string() })?;
    parse(&text, file)
}

/// The main job (`bpm run` with no argument): the reduced B90 crusher scenario of this
/// checkout (it refers to liner and rock files next to it).
pub fn main_job_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/b90-quick.toml")
}
