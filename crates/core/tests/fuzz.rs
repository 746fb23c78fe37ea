//! Issue 7's fuzz target for the scenario parser and validation: 0 panics, and every rejected
//! input gets an error that names the key it is about (or, for text that is not TOML or JSON
//! at all, the line and column).
//!
//! Runs for a bounded time: `REGROUP_FUZZ_SECONDS` (default 10; CI's `.ci/run` sets 30), and
//! longer by the documented command
//! `REGROUP_FUZZ_SECONDS=3600 cargo test --release -p regroup-core --test fuzz -- --nocapture`.
//! Every input comes from a numbered seed, so a failure names the seed that reproduces it
//! (`REGROUP_FUZZ_SEED=N` runs that one input).
//!
//! Three kinds of input, in turn: the built-in scenario files (TOML, and the same as JSON)
//! mutated byte by byte and token by token; structured scenarios with hostile values (NaN,
//! infinities, huge and negative numbers, empty and ragged lists, failure events) written out
//! as TOML and JSON; and raw random bytes.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::time::{Duration, Instant};

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use regroup_core::spec::FailureEventSpec;
use regroup_core::{Format, Scenario, ScenarioError, ScenarioSpec};

const TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-1",
    "0",
    "1e309",
    "-0.0",
    "99999999999999999999",
    "[",
    "]",
    "{",
    "}",
    "\"",
    "=",
    ",",
    ":",
    "\n",
    "[[failure.events]]",
    "[failure]",
    "[formation]",
    "[safety]",
    "time",
    "drones",
    "slots",
    "positions",
    "failed",
    "drone_radius",
    "altitude",
    "name",
    "[[1, 2]]",
    "[]",
    "[[]]",
    "true",
    "\"x\"",
    "1.5",
    "#",
    "\u{0}",
    "é",
    "\u{feff}",
];

fn mutate(text: &str, rng: &mut StdRng) -> Vec<u8> {
    let mut bytes = text.as_bytes().to_vec();
    for _ in 0..rng.random_range(1..8) {
        let at = rng.random_range(0..=bytes.len());
        match rng.random_range(0..4) {
            0 if at < bytes.len() => {
                let end = (at + rng.random_range(1..20)).min(bytes.len());
                bytes.drain(at..end);
            }
            1 if at < bytes.len() => bytes[at] = rng.random(),
            2 => {
                let token = TOKENS[rng.random_range(0..TOKENS.len())];
                bytes.splice(at..at, token.bytes());
            }
            _ => {
                // Replace a number-looking run with a hostile number.
                let token = TOKENS[rng.random_range(0..8)];
                let end = (at..bytes.len())
                    .find(|&i| !bytes[i].is_ascii_digit() && bytes[i] != b'.')
                    .unwrap_or(bytes.len());
                bytes.splice(at..end, token.bytes());
            }
        }
    }
    bytes
}

fn hostile_number(rng: &mut StdRng) -> f64 {
    match rng.random_range(0..10) {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => f64::NEG_INFINITY,
        3 => 1e308 * if rng.random() { 1.0 } else { -1.0 },
        4 => -0.0,
        5 => 5e-324,
        _ => rng.random_range(-20.0..20.0),
    }
}

fn hostile_index(rng: &mut StdRng, drones: usize) -> i64 {
    match rng.random_range(0..8) {
        0 => 0,
        1 => -rng.random_range(1..1000_i64),
        2 => i64::MAX,
        3 => drones as i64 + 1,
        _ => rng.random_range(1..=drones.max(1) as i64),
    }
}

fn structured(rng: &mut StdRng) -> ScenarioSpec {
    let drones = rng.random_range(0..12);
    let point = |rng: &mut StdRng| -> Vec<f64> {
        let dims = [2, 3, 3, 2, 0, 1, 4][rng.random_range(0..7)];
        (0..dims)
            .map(|_| {
                if rng.random_range(0..5) == 0 {
                    hostile_number(rng)
                } else {
                    rng.random_range(-30.0..30.0)
                }
            })
            .collect()
    };
    let slots = (0..drones).map(|_| point(rng)).collect();
    let failed = (0..rng.random_range(0..4))
        .map(|_| hostile_index(rng, drones))
        .collect();
    let positions = rng.random::<bool>().then(|| {
        (0..drones + rng.random_range(0..2))
            .map(|_| point(rng))
            .collect()
    });
    let mut spec = ScenarioSpec::from_slots(slots, failed, positions);
    if rng.random_range(0..4) == 0 {
        spec.formation.altitude = hostile_number(rng);
    }
    if rng.random_range(0..4) == 0 {
        spec.safety.drone_radius = hostile_number(rng);
    }
    for _ in 0..rng.random_range(0..3) {
        let time = if rng.random() {
            hostile_number(rng)
        } else {
            rng.random_range(0.0..10.0)
        };
        let drones = (0..rng.random_range(0..4))
            .map(|_| hostile_index(rng, drones))
            .collect();
        spec.failure.events.push(FailureEventSpec { time, drones });
    }
    spec
}

/// One input: `Ok(true)` accepted, `Ok(false)` rejected as promised, `Err` a broken promise.
fn check(bytes: &[u8], format: Format) -> Result<bool, String> {
    let text = String::from_utf8_lossy(bytes);
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        ScenarioSpec::parse(&text, format, "fuzz.toml")
            .and_then(|spec| Scenario::from_spec(spec, "fuzz.toml", "fuzz"))
    }))
    .map_err(|_| "panicked".to_owned())?;
    match outcome {
        Ok(scenario) => {
            // Accepted: then it must be usable, with finite numbers everywhere.
            let finite = scenario
                .positions()
                .iter()
                .chain(scenario.formation().slots())
                .all(|p| p.iter().all(|v| v.is_finite()))
                && scenario.events().iter().all(|e| e.time_s.is_finite());
            if !finite || scenario.survivor_count() == 0 {
                return Err(format!(
                    "accepted a scenario that is not usable: {scenario:?}"
                ));
            }
            Ok(true)
        }
        Err(e) => {
            let named = match &e {
                ScenarioError::Parse { key, location, .. } => key.is_some() || location.is_some(),
                ScenarioError::Invalid { key, .. } => !key.is_empty(),
                _ => false,
            };
            if named && e.to_string().contains("fuzz.toml") {
                Ok(false)
            } else {
                Err(format!("an error that names neither key nor place: {e}"))
            }
        }
    }
}

fn input(seed: u64) -> (Vec<u8>, Format) {
    let mut rng = StdRng::seed_from_u64(seed);
    let builtins = regroup_core::BUILTINS;
    match seed % 3 {
        0 => {
            let b = &builtins[rng.random_range(0..builtins.len())];
            if rng.random() {
                (mutate(b.toml, &mut rng), Format::Toml)
            } else {
                let spec = ScenarioSpec::parse(b.toml, Format::Toml, b.name).unwrap();
                let json = serde_json::to_string_pretty(&spec).unwrap();
                (mutate(&json, &mut rng), Format::Json)
            }
        }
        1 => {
            let spec = structured(&mut rng);
            if rng.random() {
                // TOML writes NaN and infinities as `nan` and `inf`.
                match toml::to_string(&spec) {
                    Ok(text) => (text.into_bytes(), Format::Toml),
                    Err(_) => (serde_json::to_vec(&spec).unwrap(), Format::Json),
                }
            } else {
                // JSON writes them as null, which the parser must refuse by key.
                (serde_json::to_vec(&spec).unwrap(), Format::Json)
            }
        }
        _ => {
            let len = rng.random_range(0..400);
            let bytes = (0..len).map(|_| rng.random()).collect();
            let format = if rng.random() {
                Format::Toml
            } else {
                Format::Json
            };
            (bytes, format)
        }
    }
}

#[test]
fn the_parser_and_validation_survive_hostile_input() {
    if let Some(seed) = std::env::var("REGROUP_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        let (bytes, format) = input(seed);
        let accepted = check(&bytes, format).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        eprintln!(
            "seed {seed}: {}",
            if accepted {
                "accepted"
            } else {
                "rejected by key"
            }
        );
        return;
    }
    let seconds: u64 = std::env::var("REGROUP_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    // Panics are caught and reported by seed; keep the default hook from printing each one.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let mut seed = 0;
    let mut failures = Vec::new();
    let mut accepted = 0;
    while Instant::now() < deadline && failures.len() < 10 {
        let (bytes, format) = input(seed);
        match check(&bytes, format) {
            Ok(true) => accepted += 1,
            Ok(false) => {}
            Err(e) => failures.push(format!("seed {seed}: {e}")),
        }
        seed += 1;
    }
    std::panic::set_hook(default_hook);
    eprintln!("fuzz: {seed} inputs in {seconds} s, {accepted} accepted, the rest rejected by key");
    assert!(seed > 1000, "only {seed} inputs ran");
    // Not vacuous: some mutated files stay valid, most do not.
    assert!(
        accepted > 0 && accepted < seed,
        "{accepted} of {seed} accepted"
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
