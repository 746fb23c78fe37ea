//! The scenario file format: TOML or JSON, chosen by the file's extension.
//!
//! [`ScenarioSpec`] mirrors the file one to one, unknown keys rejected; it holds what the user
//! wrote, unchecked. [`Scenario::from_spec`](crate::Scenario::from_spec) validates it. The keys
//! are regroup's public interface:
//!
//! ```toml
//! name = "paper-s1-c1"                  # optional, defaults to the file stem
//! description = "free text"             # optional
//! [formation]
//! slots = [[0, 0], [2, -2], [2, 2], [4, -4], [4, 4]]   # metres; [x, y] or [x, y, z]
//! altitude = 10.0                       # z given to 2D slots; default 10.0
//! [failure]
//! failed = [1, 5]                       # 1-based drone numbers; may be empty
//! # positions = [[0.1, 0, 10], ...]     # optional: current positions of ALL drones, slot order
//! [[failure.events]]                    # optional, repeatable: failures during the flight
//! time = 2.0                            # seconds after the reconfiguration starts, > 0
//! drones = [3]                          # 1-based; they leave the swarm at that instant
//! [safety]
//! drone_radius = 0.5                    # r_d in metres, default 0.5
//! ```

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Location, ScenarioError};

/// Altitude in metres given to slots and positions written as `[x, y]`.
pub const DEFAULT_ALTITUDE: f64 = 10.0;

/// Drone radius r_d in metres when the file gives none. Two drones must stay more than 2 r_d
/// apart (the paper's Tables 3-5).
pub const DEFAULT_DRONE_RADIUS: f64 = 0.5;

/// A scenario file as written: the whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// Short name; defaults to the file stem.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The `[formation]` table.
    pub formation: FormationSpec,
    /// The `[failure]` table; may be left out (no failures).
    #[serde(default)]
    pub failure: FailureSpec,
    /// The `[safety]` table; may be left out.
    #[serde(default)]
    pub safety: SafetySpec,
    /// The `[vehicles]` table, for `regroup live`; may be left out (drone k is the vehicle
    /// with MAVLink system id k).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicles: Option<VehiclesSpec>,
}

/// The `[vehicles]` table: which live vehicle each drone is, and where the scenario's frame is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehiclesSpec {
    /// The MAVLink system id (1-255) of every drone, in drone order; default drone k = id k.
    /// Signed and wide, so that 0, negatives and ids above 255 reach validation and get a
    /// message of regroup's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system_ids: Option<Vec<i64>>,
    /// `[latitude, longitude, altitude]` (degrees, degrees, metres above mean sea level) of the
    /// scenario's origin: the live bridge then reads GLOBAL_POSITION_INT and sends global
    /// setpoints, with x north, y east and z up from this point.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<Vec<f64>>,
}

/// The `[formation]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationSpec {
    /// Slot coordinates in metres, `[x, y]` or `[x, y, z]`; slot k (1-based) is where drone k
    /// hovers before any failure.
    pub slots: Vec<Vec<f64>>,
    /// z in metres given to 2D slots and positions.
    #[serde(default = "default_altitude")]
    pub altitude: f64,
}

/// The `[failure]` table.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailureSpec {
    /// Drones that fail at t = 0, by 1-based number. Signed so that 0 and negative numbers reach
    /// validation and get a message of regroup's own.
    #[serde(default)]
    pub failed: Vec<i64>,
    /// Current positions of all drones, failed ones included, in slot order; `[x, y]` or
    /// `[x, y, z]`. When absent, drone k is at slot k.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub positions: Option<Vec<Vec<f64>>>,
    /// Failures during the reconfiguration, `[[failure.events]]`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<FailureEventSpec>,
}

/// One `[[failure.events]]` entry: drones that fail at a time during the flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailureEventSpec {
    /// Seconds after the reconfiguration starts; must be positive.
    pub time: f64,
    /// The drones that fail then, 1-based (signed, so that 0 and negatives reach validation).
    pub drones: Vec<i64>,
}

/// The `[safety]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetySpec {
    /// r_d in metres: a drone is a sphere of this radius, so separations must exceed 2 r_d.
    #[serde(default = "default_drone_radius")]
    pub drone_radius: f64,
}

impl Default for SafetySpec {
    fn default() -> Self {
        SafetySpec {
            drone_radius: DEFAULT_DRONE_RADIUS,
        }
    }
}

fn default_altitude() -> f64 {
    DEFAULT_ALTITUDE
}

fn default_drone_radius() -> f64 {
    DEFAULT_DRONE_RADIUS
}

/// The two file formats a scenario may be written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `.toml`
    Toml,
    /// `.json`
    Json,
}

impl Format {
    /// The format a path's extension names (case-insensitive), or the error to report.
    pub fn of_path(path: &Path) -> Result<Format, ScenarioError> {
        let extension = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        match extension.as_str() {
            "toml" => Ok(Format::Toml),
            "json" => Ok(Format::Json),
            _ => Err(ScenarioError::UnknownExtension {
                path: path.to_path_buf(),
                extension,
            }),
        }
    }

    /// The format of a text with no file name (standard input): JSON when its first
    /// non-blank character opens an object, else TOML (whose documents never start with `{`).
    pub fn sniff(text: &str) -> Format {
        if text.trim_start().starts_with('{') {
            Format::Json
        } else {
            Format::Toml
        }
    }
}

impl ScenarioSpec {
    /// A scenario built in code: slots (metres, `[x, y]` or `[x, y, z]`), failed drones
    /// (1-based), optional current positions of all drones; altitude and drone radius at their
    /// defaults. Validate it with [`Scenario::from_spec`](crate::Scenario::from_spec).
    pub fn from_slots(
        slots: Vec<Vec<f64>>,
        failed: Vec<i64>,
        positions: Option<Vec<Vec<f64>>>,
    ) -> ScenarioSpec {
        ScenarioSpec {
            name: None,
            description: None,
            formation: FormationSpec {
                slots,
                altitude: DEFAULT_ALTITUDE,
            },
            failure: FailureSpec {
                failed,
                positions,
                events: Vec::new(),
            },
            safety: SafetySpec::default(),
            vehicles: None,
        }
    }

    /// Parses the text of a scenario file. `origin` names the source in errors.
    pub fn parse(text: &str, format: Format, origin: &str) -> Result<ScenarioSpec, ScenarioError> {
        match format {
            Format::Toml => parse_toml(text, origin),
            Format::Json => parse_json(text, origin),
        }
    }
}

fn parse_toml(text: &str, origin: &str) -> Result<ScenarioSpec, ScenarioError> {
    let located = |span: Option<std::ops::Range<usize>>| {
        span.map(|span| Location::of_offset(text, span.start))
    };
    let deserializer = toml::Deserializer::parse(text).map_err(|e| ScenarioError::Parse {
        origin: origin.to_owned(),
        key: None,
        location: located(e.span()),
        message: e.message().trim_end().to_owned(),
    })?;
    serde_path_to_error::deserialize(deserializer).map_err(|e| ScenarioError::Parse {
        origin: origin.to_owned(),
        key: Some(e.path().to_string()),
        location: located(e.inner().span()),
        message: e.inner().message().trim_end().to_owned(),
    })
}

fn parse_json(text: &str, origin: &str) -> Result<ScenarioSpec, ScenarioError> {
    let mut deserializer = serde_json::Deserializer::from_str(text);
    let spec: ScenarioSpec = serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
        let inner = e.inner();
        // serde_json's message ends in " at line L column C"; the location is reported on
        // its own, so cut that tail.
        let full = inner.to_string();
        let message = match full.rfind(" at line ") {
            Some(cut) if inner.line() > 0 => full[..cut].to_owned(),
            _ => full,
        };
        let key = e.path().to_string();
        ScenarioError::Parse {
            origin: origin.to_owned(),
            key: (key != ".").then_some(key),
            location: (inner.line() > 0).then_some(Location {
                line: inner.line(),
                column: inner.column(),
            }),
            message,
        }
    })?;
    deserializer.end().map_err(|e| ScenarioError::Parse {
        origin: origin.to_owned(),
        key: None,
        location: Some(Location {
            line: e.line(),
            column: e.column(),
        }),
        message: "trailing characters after the JSON document".to_owned(),
    })?;
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_defaults() {
        let spec =
            ScenarioSpec::parse("[formation]\nslots = [[0, 0]]\n", Format::Toml, "t").unwrap();
        assert_eq!(spec.formation.slots, vec![vec![0.0, 0.0]]);
        assert!((spec.formation.altitude - 10.0).abs() < 1e-15);
        assert!((spec.safety.drone_radius - 0.5).abs() < 1e-15);
        assert!(spec.failure.failed.is_empty() && spec.failure.positions.is_none());
        assert!(spec.name.is_none());
    }

    #[test]
    fn json_and_toml_agree() {
        let toml = "name = \"x\"\n[formation]\nslots = [[0, 0], [3, 4, 5]]\naltitude = 2\n\
                    [failure]\nfailed = [2]\n[safety]\ndrone_radius = 0.25\n";
        let json = r#"{"name": "x", "formation": {"slots": [[0, 0], [3, 4, 5]], "altitude": 2},
                       "failure": {"failed": [2]}, "safety": {"drone_radius": 0.25}}"#;
        assert_eq!(
            ScenarioSpec::parse(toml, Format::Toml, "t").unwrap(),
            ScenarioSpec::parse(json, Format::Json, "j").unwrap()
        );
    }

    #[test]
    fn parse_errors_carry_key_and_line() {
        let e = ScenarioSpec::parse(
            "[formation]\nslots = [[0, 0]]\nspacing = 3\n",
            Format::Toml,
            "t.toml",
        )
        .unwrap_err();
        assert_eq!(e.key(), Some("formation.spacing"));
        assert!(
            e.to_string()
                .starts_with("t.toml:3:1: formation.spacing: unknown field")
        );
        let e = ScenarioSpec::parse(
            "{\"formation\": {\"slots\": [[0, \"a\"]]}}",
            Format::Json,
            "j",
        )
        .unwrap_err();
        assert_eq!(e.key(), Some("formation.slots[0][1]"));
        let e = ScenarioSpec::parse("{\"formation\": {\"slots\": []}} x", Format::Json, "j")
            .unwrap_err();
        assert!(e.to_string().contains("trailing characters"), "{e}");
    }

    #[test]
    fn extension_picks_format() {
        assert_eq!(
            Format::of_path(Path::new("a/b.TOML")).unwrap(),
            Format::Toml
        );
        assert_eq!(Format::of_path(Path::new("b.json")).unwrap(), Format::Json);
        assert!(matches!(
            Format::of_path(Path::new("b.yaml")),
            Err(ScenarioError::UnknownExtension { .. })
        ));
    }
}
