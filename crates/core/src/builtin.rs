//! The built-in scenarios: the paper's six swarms with two failure cases each, embedded in the
//! binary from `scenarios/paper/` so that regroup works from any directory.

use crate::error::ScenarioError;
use crate::scenario::Scenario;
use crate::spec::{Format, ScenarioSpec};

/// A scenario file compiled into regroup.
#[derive(Debug, Clone, Copy)]
pub struct Builtin {
    /// The name to ask for it by (`paper-s1-c1`).
    pub name: &'static str,
    /// The TOML text of its file.
    pub toml: &'static str,
}

macro_rules! paper_case {
    ($name:literal) => {
        Builtin {
            name: $name,
            toml: include_str!(concat!("../../../scenarios/paper/", $name, ".toml")),
        }
    };
}

/// Every built-in scenario, in the paper's order: swarm 1 case 1 to swarm 6 case 2.
pub const BUILTINS: &[Builtin] = &[
    paper_case!("paper-s1-c1"),
    paper_case!("paper-s1-c2"),
    paper_case!("paper-s2-c1"),
    paper_case!("paper-s2-c2"),
    paper_case!("paper-s3-c1"),
    paper_case!("paper-s3-c2"),
    paper_case!("paper-s4-c1"),
    paper_case!("paper-s4-c2"),
    paper_case!("paper-s5-c1"),
    paper_case!("paper-s5-c2"),
    paper_case!("paper-s6-c1"),
    paper_case!("paper-s6-c2"),
];

impl Builtin {
    /// Parses and validates the embedded file.
    pub fn load(&self) -> Result<Scenario, ScenarioError> {
        let origin = format!("built-in scenario {}", self.name);
        let spec = ScenarioSpec::parse(self.toml, Format::Toml, &origin)?;
        Scenario::from_spec(spec, &origin, self.name)
    }
}

/// The built-in scenario called `name`, if there is one.
pub fn find_builtin(name: &str) -> Option<&'static Builtin> {
    BUILTINS.iter().find(|b| b.name == name)
}

/// All built-in scenarios, loaded, in order.
pub fn builtins() -> Result<Vec<Scenario>, ScenarioError> {
    BUILTINS.iter().map(Builtin::load).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The failure sets of the paper's Table 2, with the swarm 5 case 2 typo corrected (drone 9
    /// survives: Table 4(e) lists its pairs), and the swarm sizes; written out here from the
    /// paper, independently of the data files.
    const TABLE_2: [(usize, [&[usize]; 2]); 6] = [
        (5, [&[1, 5], &[2]]),
        (6, [&[1], &[2, 3, 4]]),
        (7, [&[1, 3, 6], &[4]]),
        (8, [&[1, 4], &[3, 5, 6]]),
        (9, [&[3, 4, 6, 7], &[1, 2, 3, 7, 8]]),
        (12, [&[3, 5, 7, 11], &[2, 5, 6, 9, 10, 12]]),
    ];

    #[test]
    fn all_twelve_load_and_match_table_2() {
        let all = builtins().unwrap();
        assert_eq!(all.len(), 12);
        for (swarm, (drones, cases)) in TABLE_2.iter().enumerate() {
            for (case, failed) in cases.iter().enumerate() {
                let s = &all[2 * swarm + case];
                assert_eq!(s.name(), format!("paper-s{}-c{}", swarm + 1, case + 1));
                assert_eq!(s.drone_count(), *drones);
                let numbers: Vec<usize> = s.failed().iter().map(|&d| d + 1).collect();
                assert_eq!(&numbers, failed, "{}", s.name());
                assert!(s.formation().is_planar());
                assert!(s.description().is_some_and(|d| d.contains("Tahir")));
            }
        }
        assert!(all[9].description().unwrap().contains("typo"));
    }

    #[test]
    fn lookup_by_name() {
        assert!(find_builtin("paper-s3-c2").is_some());
        assert!(find_builtin("paper-s7-c1").is_none());
    }
}
