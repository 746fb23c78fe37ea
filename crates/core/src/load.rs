//! Loading a scenario by built-in name or by path.

use std::path::Path;

use crate::builtin::{BUILTINS, find_builtin};
use crate::error::ScenarioError;
use crate::scenario::Scenario;
use crate::spec::{Format, ScenarioSpec};

/// Loads the built-in scenario called `name_or_path`, or else the scenario file at that path.
///
/// A built-in name wins over a file of the same name in the working directory; write `./NAME`
/// for the file. A bare word that is neither gives [`ScenarioError::NotFound`], listing the
/// built-in names.
pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
    if let Some(builtin) = find_builtin(name_or_path) {
        return builtin.load();
    }
    let path = Path::new(name_or_path);
    let looks_like_a_name = path.extension().is_none() && path.components().count() == 1;
    if looks_like_a_name && !path.exists() {
        return Err(ScenarioError::NotFound {
            name: name_or_path.to_owned(),
            known: BUILTINS.iter().map(|b| b.name.to_owned()).collect(),
        });
    }
    load_file(path)
}

/// Loads and validates the scenario file at `path`; its extension (`.toml` or `.json`) picks
/// the format, and its stem is the default name.
pub fn load_file(path: &Path) -> Result<Scenario, ScenarioError> {
    let format = Format::of_path(path)?;
    let text = std::fs::read_to_string(path).map_err(|reason| ScenarioError::Read {
        path: path.to_path_buf(),
        reason,
    })?;
    let origin = path.display().to_string();
    let spec = ScenarioSpec::parse(&text, format, &origin)?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    Scenario::from_spec(spec, &origin, &stem)
}
