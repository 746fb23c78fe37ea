//! The error type of scenario loading and validation.

use std::fmt;
use std::path::PathBuf;

/// A line and column in a scenario file, both 1-based.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    /// Line number, from 1.
    pub line: usize,
    /// Column number in characters, from 1.
    pub column: usize,
}

impl Location {
    /// The location of byte `offset` in `text`.
    pub fn of_offset(text: &str, offset: usize) -> Location {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let before = &text[..offset];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Location {
            line,
            column: before[line_start..].chars().count() + 1,
        }
    }
}

/// Why a scenario could not be read or is not valid.
///
/// Every variant names where the scenario came from (`origin`: a file path, or `built-in scenario
/// NAME`); those about the content also name the key, in the file's own terms
/// (`formation.slots[3]`, 0-based array indices as in the file), and the reason.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read (missing, unreadable, not UTF-8).
    #[error("{}: cannot read the scenario file: {reason}", path.display())]
    Read {
        /// The path as given.
        path: PathBuf,
        /// What the operating system said (part of the message, so not also a `source`).
        reason: std::io::Error,
    },
    /// The file's extension is neither `.toml` nor `.json`.
    #[error(
        "{}: unknown file extension {extension:?}: a scenario file ends in .toml or .json",
        path.display()
    )]
    UnknownExtension {
        /// The path as given.
        path: PathBuf,
        /// The extension found (empty when there is none).
        extension: String,
    },
    /// The name is neither a built-in scenario nor an existing file.
    #[error(
        "no built-in scenario and no file named {name:?} (built-in scenarios: {})",
        known.join(", ")
    )]
    NotFound {
        /// The name as given.
        name: String,
        /// The built-in scenario names.
        known: Vec<String>,
    },
    /// The text is not well-formed TOML or JSON, or a key has the wrong type or is unknown.
    #[error("{origin}{}: {}{message}", DisplayLocation(*location), DisplayKey(key.as_deref()))]
    Parse {
        /// Where the scenario came from.
        origin: String,
        /// The key the parser was reading, when it knows (`formation.slots[1][0]`).
        key: Option<String>,
        /// Where in the text, when the parser knows.
        location: Option<Location>,
        /// The parser's message.
        message: String,
    },
    /// A generated formation's options were refused.
    #[error("generate: {0}")]
    Generate(crate::generate::GenerateError),
    /// The file is well-formed but a value is not acceptable.
    #[error("{origin}: {key}: {reason}")]
    Invalid {
        /// Where the scenario came from.
        origin: String,
        /// The offending key (`failure.failed[2]`).
        key: String,
        /// Why it is not acceptable.
        reason: String,
    },
}

// Not `#[from]`, which would also make it the error's source and print it twice in a chain.
impl From<crate::generate::GenerateError> for ScenarioError {
    fn from(error: crate::generate::GenerateError) -> Self {
        ScenarioError::Generate(error)
    }
}

impl ScenarioError {
    /// The key of the scenario file that the error is about, if any.
    pub fn key(&self) -> Option<&str> {
        match self {
            ScenarioError::Parse { key, .. } => key.as_deref(),
            ScenarioError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }
}

struct DisplayLocation(Option<Location>);

impl fmt::Display for DisplayLocation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(Location { line, column }) => write!(f, ":{line}:{column}"),
            None => Ok(()),
        }
    }
}

struct DisplayKey<'a>(Option<&'a str>);

impl fmt::Display for DisplayKey<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(key) if !key.is_empty() && key != "." => write!(f, "{key}: "),
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn location_counts_lines_and_characters() {
        let text = "a = 1\nbé = [\n  x";
        assert_eq!(
            Location::of_offset(text, 0),
            Location { line: 1, column: 1 }
        );
        // 'x' is on line 3 after two spaces.
        let x = text.find('x').unwrap();
        assert_eq!(
            Location::of_offset(text, x),
            Location { line: 3, column: 3 }
        );
        // '=' on line 2 comes after "bé ", three characters (four bytes).
        let eq = text.rfind('=').unwrap();
        assert_eq!(
            Location::of_offset(text, eq),
            Location { line: 2, column: 4 }
        );
        // Past the end is clamped.
        assert_eq!(Location::of_offset(text, 999).line, 3);
    }

    #[test]
    fn messages_name_origin_key_and_reason() {
        let e = ScenarioError::Parse {
            origin: "s.toml".into(),
            key: Some("formation.slots[1]".into()),
            location: Some(Location { line: 4, column: 9 }),
            message: "invalid type".into(),
        };
        assert_eq!(
            e.to_string(),
            "s.toml:4:9: formation.slots[1]: invalid type"
        );
        assert_eq!(e.key(), Some("formation.slots[1]"));
        let e = ScenarioError::Parse {
            origin: "s.toml".into(),
            key: None,
            location: None,
            message: "unclosed table".into(),
        };
        assert_eq!(e.to_string(), "s.toml: unclosed table");
    }
}
