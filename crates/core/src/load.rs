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
/// built-in names. `-` reads the scenario from standard input (see [`load_text`]).
pub fn load(name_or_path: &str) -> Result<Scenario, ScenarioError> {
    if name_or_path == STDIN {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut std::io::stdin().lock(), &mut text).map_err(
            |reason| ScenarioError::Read {
                path: STDIN.into(),
                reason,
            },
        )?;
        return load_text(&text, "<stdin>", "stdin");
    }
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

/// The name that stands for standard input, as in most command-line tools.
pub const STDIN: &str = "-";

/// Parses and validates a scenario given as text (TOML or JSON, told apart by
/// [`Format::sniff`]); `origin` names it in errors, `default_name` is its name when it gives none.
pub fn load_text(text: &str, origin: &str, default_name: &str) -> Result<Scenario, ScenarioError> {
    let spec = ScenarioSpec::parse(text, Format::sniff(text), origin)?;
    Scenario::from_spec(spec, origin, default_name)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_in_either_format_is_recognised() {
        let toml = "[formation]\nslots = [[0, 0], [3, 0]]\n[failure]\nfailed = [2]\n";
        let json = r#"  {"formation": {"slots": [[0, 0], [3, 0]]}, "failure": {"failed": [2]}}"#;
        for text in [toml, json] {
            let s = load_text(text, "<stdin>", "stdin").unwrap();
            assert_eq!((s.name(), s.survivor_count()), ("stdin", 1));
        }
        let err = load_text(
            "[formation]\nslots = [[0, 0], [1e9, 0]]\n",
            "<stdin>",
            "stdin",
        )
        .unwrap_err();
        assert!(
            err.to_string()
                .starts_with("<stdin>: formation.slots[1][0]"),
            "{err}"
        );
    }
}
