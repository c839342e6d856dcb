//! TOML scenario schema (serde, `deny_unknown_fields`; a `[[bond]]` table's keys beyond the
//! common ones are read by its bond model, which refuses any it does not know), validation with errors that name the
//! file, key and allowed range, and scene construction. Units are SI unless a key says
//! otherwise (`frequency_hz`, `unit = "mm"`), converted once at load.

mod build;
pub mod edit;
mod schema;
mod validate;

pub use build::{Built, InletRunner, InletState, build, build_with, random_rotation, time_step_estimate};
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
    let parse_err = |e: &dyn std::fmt::Display| ConfigError::Parse { file: file.to_path_buf(), message: e.to_string().trim_end().to_string() };
    // Only a scenario that includes files takes the two-step route (plain parsing keeps the
    // line numbers in its error messages).
    let (scenario, text): (Scenario, String) = if text.contains("include") {
        let mut doc: toml::Table = text.parse().map_err(|e| parse_err(&e))?;
        // The run's text — hashed for resume and caches, copied into the run folder — is the
        // resolved scenario, so that it holds the included values: an edited include file is
        // then a different run, and the copied scenario.toml needs no include file.
        let run_text = match resolve_bond_includes(&mut doc, file)? {
            true => format!("# {RESOLVED_HEADER}\n{}", toml::to_string(&doc).map_err(|e| parse_err(&e))?),
            false => text.to_string(),
        };
        // On an error its keys are looked up in the run's text, which holds the included ones.
        let scenario = doc.try_into().map_err(|e| parse_err(&with_unknown_bond_keys(e.to_string(), &run_text)))?;
        (scenario, run_text)
    } else {
        (toml::from_str(text).map_err(|e| parse_err(&with_unknown_bond_keys(e.to_string(), text)))?, text.to_string())
    };
    validate::validate(&scenario, file)?;
    Ok(LoadedScenario { scenario, text, file: file.to_path_buf() })
}

/// A `[[bond]]` table is read without `deny_unknown_fields` (its model reads the keys it does
/// not know, `schema::BondCfg`), so a misspelt *required* key shows only as the missing one.
/// Such a parse error gets the `[[bond]]` keys that no bond model knows added, so the
/// misspelling is named too. `text` is the scenario as parsed (included keys resolved into it);
/// it is read again only on this error path.
fn with_unknown_bond_keys(message: String, text: &str) -> String {
    if !message.contains("missing field") {
        return message;
    }
    let Ok(doc) = text.parse::<toml::Table>() else { return message };
    let Some(toml::Value::Array(bonds)) = doc.get("bond") else { return message };
    let known = |k: &str| k == "include" || BOND_COMMON_KEYS.contains(&k) || crate::bond::ModelLaw::all_keys().any(|(_, m)| m.name == k);
    let mut unknown = Vec::new();
    for (n, b) in bonds.iter().enumerate() {
        if let Some(t) = b.as_table() {
            unknown.extend(t.keys().filter(|k| !known(k)).map(|k| format!("bond[{n}].{k}")));
        }
    }
    if unknown.is_empty() { message } else { format!("{message}\n(keys no [[bond]] table knows: {}; misspelt?)", unknown.join(", ")) }
}

/// First line of a scenario text whose `[[bond]] include`s were resolved into it.
const RESOLVED_HEADER: &str = "scenario with its [[bond]] include(s) resolved by bpm (the included keys written in place)";

/// `[[bond]] include = "calibrated.toml"`: the keys of that file's `[bond]` table (a
/// `bpm calibrate` result) fill the keys this `[[bond]]` does not set itself.
/// Returns whether any `[[bond]]` included a file.
pub(crate) fn resolve_bond_includes(doc: &mut toml::Table, file: &Path) -> Result<bool, ConfigError> {
    let base = file.parent().map(Path::to_path_buf).unwrap_or_default();
    let Some(toml::Value::Array(bonds)) = doc.get_mut("bond") else { return Ok(false) };
    let mut any = false;
    for (k, b) in bonds.iter_mut().enumerate() {
        let toml::Value::Table(b) = b else { continue };
        let Some(inc) = b.remove("include") else { continue };
        any = true;
        let key = format!("bond[{k}].include");
        let toml::Value::String(rel) = inc else { return Err(ConfigError::invalid(file, key, "must be a path (string) to a calibrated.toml")) };
        let path = base.join(&rel);
        let text = std::fs::read_to_string(&path).map_err(|e| ConfigError::invalid(file, &key, format!("cannot read {}: {e}", path.display())))?;
        let inc: toml::Table = text.parse().map_err(|e| ConfigError::invalid(file, &key, format!("{}: {e}", path.display())))?;
        let Some(toml::Value::Table(values)) = inc.get("bond") else {
            return Err(ConfigError::invalid(file, key, format!("{} has no [bond] table (a bpm calibrate result has one)", path.display())));
        };
        for (name, v) in values {
            b.entry(name.clone()).or_insert_with(|| v.clone());
        }
    }
    Ok(any)
}

pub fn load(file: &Path) -> Result<LoadedScenario, ConfigError> {
    let text = std::fs::read_to_string(file).map_err(|e| ConfigError::Io { file: file.to_path_buf(), message: e.to_string() })?;
    parse(&text, file)
}

/// The main job (`bpm run` with no argument): the reduced B90 crusher scenario of this
/// checkout (it refers to liner and rock files next to it).
pub fn main_job_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/b90-quick.toml")
}

/// `bench crusher`'s default: the main job in its batch form (16 rocks, no hopper), the
/// chamber issue 13's figures were measured on.
pub fn crusher_bench_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenarios/b90-batch.toml")
}
