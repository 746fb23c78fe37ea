//! Formations and scenarios, validated.
//!
//! Indices are 0-based in the API (drone `d` hovered at slot `d`); everything a user sees numbers
//! drones and slots from 1, as the paper does. [`number`] converts.

use std::collections::BTreeSet;

use crate::error::ScenarioError;
use crate::geometry::{Point, find_close_pair};
use crate::spec::ScenarioSpec;

/// The 1-based number a user sees for the 0-based index `index` of a drone or slot.
pub fn number(index: usize) -> usize {
    index + 1
}

/// The largest coordinate a scenario may hold, in metres: 10,000 km, more than any swarm spans.
///
/// Why a bound at all: distances between points are computed from squared differences, which
/// overflow to infinity near 1e154 m, and the planners' numerics (TPS's kernel r^2 log r, the
/// lower bounds of the searches) lose every digit long before. Within 1e7 m every squared distance
/// and sum of them stays finite and exact planners keep millimetre resolution.
pub const MAX_COORDINATE_M: f64 = 1e7;

/// An ordered set of slots: slot k is where drone k hovers before any failure.
///
/// Invariants, checked when it is built: at least one slot, every coordinate finite and within
/// [`MAX_COORDINATE_M`].
#[derive(Debug, Clone, PartialEq)]
pub struct Formation {
    slots: Vec<Point>,
}

impl Formation {
    /// The slot positions in metres, in slot order.
    pub fn slots(&self) -> &[Point] {
        &self.slots
    }

    /// The number of slots, which is the number of drones before any failure.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Always false: a formation has at least one slot.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Whether every slot has the same z (a planar formation, as all of the paper's are).
    pub fn is_planar(&self) -> bool {
        let z0 = self.slots[0].z;
        self.slots.iter().all(|s| (s.z - z0).abs() <= 1e-12)
    }
}

/// Checks `[[failure.events]]`: positive finite times, existing drones that have not failed
/// before, at least one survivor at the end. Returns the events by ascending time (stable, so
/// two events at one time stay in file order), or the key and reason of the first problem.
fn validate_events(
    events: &[crate::spec::FailureEventSpec],
    failed_at_start: &BTreeSet<usize>,
    drones: usize,
) -> Result<Vec<FailureEvent>, (String, String)> {
    let mut out = Vec::with_capacity(events.len());
    let mut gone = failed_at_start.clone();
    let mut order: Vec<usize> = (0..events.len()).collect();
    for (i, event) in events.iter().enumerate() {
        if !(event.time.is_finite() && event.time > 0.0) {
            return Err((
                format!("failure.events[{i}].time"),
                format!(
                    "must be a positive number of seconds, not {} (failures at t = 0 go in \
                     failure.failed)",
                    shown(event.time)
                ),
            ));
        }
        if event.drones.is_empty() {
            return Err((
                format!("failure.events[{i}].drones"),
                "is empty: an event needs at least one drone".into(),
            ));
        }
    }
    order.sort_by(|&a, &b| events[a].time.total_cmp(&events[b].time));
    for i in order {
        let event = &events[i];
        let mut these = BTreeSet::new();
        for (j, &drone) in event.drones.iter().enumerate() {
            let key = format!("failure.events[{i}].drones[{j}]");
            let Some(index) = usize::try_from(drone)
                .ok()
                .filter(|&d| (1..=drones).contains(&d))
                .map(|d| d - 1)
            else {
                return Err((
                    key,
                    format!("there is no drone {drone}: drones are numbered 1 to {drones}"),
                ));
            };
            if gone.contains(&index) || !these.insert(index) {
                return Err((
                    key,
                    format!("drone {drone} has already failed by t = {} s", event.time),
                ));
            }
        }
        gone.extend(these.iter().copied());
        if gone.len() == drones {
            return Err((
                format!("failure.events[{i}]"),
                format!(
                    "leaves no drone flying at t = {} s: at least one must survive",
                    event.time
                ),
            ));
        }
        out.push(FailureEvent {
            time_s: event.time,
            drones: these.into_iter().collect(),
        });
    }
    Ok(out)
}

/// A formation, the drones that failed in it, where the survivors are now, and the safety radius.
///
/// The survivors are to take slots of the formation again; the paper's policy fills slots 1..N
/// with the N survivors, so [`Scenario::slots_to_fill`] is N. Built only by
/// [`Scenario::from_spec`], which checks everything a planner relies on.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    name: String,
    description: Option<String>,
    formation: Formation,
    /// 0-based, ascending.
    failed: Vec<usize>,
    /// Current position of every drone, failed ones included, by drone index.
    positions: Vec<Point>,
    drone_radius: f64,
    /// Failures during the flight, by ascending time.
    events: Vec<FailureEvent>,
    /// Each drone's MAVLink system id, from the `[vehicles]` table.
    system_ids: Option<Vec<u8>>,
    /// The frame's origin on the Earth (latitude, longitude in degrees; altitude in metres above
    /// mean sea level), from the `[vehicles]` table.
    origin: Option<[f64; 3]>,
}

/// Drones that fail during the reconfiguration (`[[failure.events]]`).
#[derive(Debug, Clone, PartialEq)]
pub struct FailureEvent {
    /// Seconds after the reconfiguration starts, > 0.
    pub time_s: f64,
    /// The drones that fail, 0-based, ascending.
    pub drones: Vec<usize>,
}

impl Scenario {
    /// Validates a parsed scenario file.
    ///
    /// `origin` names the source in errors (a path, or `built-in scenario NAME`); `default_name`
    /// is used when the file gives no `name` (the file stem).
    pub fn from_spec(
        spec: ScenarioSpec,
        origin: &str,
        default_name: &str,
    ) -> Result<Scenario, ScenarioError> {
        let invalid = |key: String, reason: String| ScenarioError::Invalid {
            origin: origin.to_owned(),
            key,
            reason,
        };
        let altitude = spec.formation.altitude;
        if !(altitude.is_finite() && altitude.abs() <= MAX_COORDINATE_M) {
            return Err(invalid(
                "formation.altitude".into(),
                format!(
                    "must be a finite number of metres within +-{MAX_COORDINATE_M:e}, not {}",
                    shown(altitude)
                ),
            ));
        }
        let drone_radius = spec.safety.drone_radius;
        // The upper bound keeps 2 r_d and the distances computed from it finite; no drone is a
        // kilometre wide.
        if !(drone_radius.is_finite() && drone_radius > 0.0 && drone_radius <= 1000.0) {
            return Err(invalid(
                "safety.drone_radius".into(),
                format!(
                    "must be a positive number of metres up to 1000, not {}",
                    shown(drone_radius)
                ),
            ));
        }
        let separation = 2.0 * drone_radius;

        if spec.formation.slots.is_empty() {
            return Err(invalid(
                "formation.slots".into(),
                "is empty: a formation needs at least one slot".into(),
            ));
        }
        let slots = spec
            .formation
            .slots
            .iter()
            .enumerate()
            .map(|(i, xyz)| to_point(xyz, altitude, &format!("formation.slots[{i}]")))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|(key, reason)| invalid(key, reason))?;
        if let Some(pair) = find_close_pair(&slots, separation) {
            return Err(invalid(
                format!("formation.slots[{}]", pair.second),
                format!(
                    "slot {} is {:.4} m from slot {}; slots must be more than 2 r_d = {} m apart \
                     (safety.drone_radius = {})",
                    number(pair.second),
                    pair.distance,
                    number(pair.first),
                    separation,
                    drone_radius
                ),
            ));
        }
        let drones = slots.len();

        let mut failed = BTreeSet::new();
        for (i, &drone) in spec.failure.failed.iter().enumerate() {
            let key = format!("failure.failed[{i}]");
            let Some(index) = usize::try_from(drone)
                .ok()
                .filter(|&d| (1..=drones).contains(&d))
                .map(|d| d - 1)
            else {
                return Err(invalid(
                    key,
                    format!("there is no drone {drone}: drones are numbered 1 to {drones}"),
                ));
            };
            if !failed.insert(index) {
                return Err(invalid(key, format!("drone {drone} is listed twice")));
            }
        }
        if failed.len() == drones {
            return Err(invalid(
                "failure.failed".into(),
                format!("all {drones} drones have failed: at least one must survive"),
            ));
        }

        let positions = match &spec.failure.positions {
            None => slots.clone(),
            Some(given) => {
                if given.len() != drones {
                    return Err(invalid(
                        "failure.positions".into(),
                        format!(
                            "has {} entries, but it must give the current position of all {drones} \
                             drones (failed ones included), in slot order",
                            given.len()
                        ),
                    ));
                }
                let positions = given
                    .iter()
                    .enumerate()
                    .map(|(i, xyz)| to_point(xyz, altitude, &format!("failure.positions[{i}]")))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|(key, reason)| invalid(key, reason))?;
                let survivors: Vec<usize> = (0..drones).filter(|d| !failed.contains(d)).collect();
                let at: Vec<Point> = survivors.iter().map(|&d| positions[d]).collect();
                if let Some(pair) = find_close_pair(&at, separation) {
                    let (first, second) = (survivors[pair.first], survivors[pair.second]);
                    return Err(invalid(
                        format!("failure.positions[{second}]"),
                        format!(
                            "surviving drone {} is {:.4} m from surviving drone {}; they must be \
                             more than 2 r_d = {} m apart",
                            number(second),
                            pair.distance,
                            number(first),
                            separation
                        ),
                    ));
                }
                positions
            }
        };

        let events = validate_events(&spec.failure.events, &failed, drones)
            .map_err(|(key, reason)| invalid(key, reason))?;

        let system_ids = match spec.vehicles.as_ref().and_then(|v| v.system_ids.as_ref()) {
            None => None,
            Some(ids) => Some(
                validate_system_ids(ids, drones).map_err(|(key, reason)| invalid(key, reason))?,
            ),
        };
        let origin = match spec.vehicles.as_ref().and_then(|v| v.origin.as_ref()) {
            None => None,
            Some(origin) => {
                Some(validate_origin(origin).map_err(|(key, reason)| invalid(key, reason))?)
            }
        };

        Ok(Scenario {
            system_ids,
            origin,
            // An empty (or blank) name is no name: it would title pages and name report folders
            // with nothing.
            name: spec
                .name
                .filter(|n| !n.trim().is_empty())
                .unwrap_or_else(|| default_name.to_owned()),
            description: spec.description,
            formation: Formation { slots },
            failed: failed.into_iter().collect(),
            positions,
            drone_radius,
            events,
        })
    }

    /// The scenario as it stands mid-flight: drones `failed` (0-based) gone, every drone at
    /// `positions` (by drone index, failed ones included), no further events. For replanning
    /// after a failure event. Unlike [`Scenario::from_spec`] it does not require the survivors
    /// to be 2 r_d apart: mid-flight they may not be, and refusing to replan would be worse;
    /// the new plan's separation certificate says whether they are.
    ///
    /// # Panics
    /// If `positions` does not hold one position per drone or `failed` names no drone.
    pub fn mid_flight(&self, failed: &[usize], positions: Vec<Point>) -> Scenario {
        assert_eq!(positions.len(), self.drone_count());
        assert!(failed.iter().all(|&d| d < self.drone_count()));
        let mut failed = failed.to_vec();
        failed.sort_unstable();
        failed.dedup();
        Scenario {
            name: self.name.clone(),
            description: self.description.clone(),
            formation: self.formation.clone(),
            failed,
            positions,
            drone_radius: self.drone_radius,
            events: Vec::new(),
            system_ids: self.system_ids.clone(),
            origin: self.origin,
        }
    }

    /// The same scenario with its formation moved by `translation` (metres): every slot
    /// shifted, every drone where it is. Spacings are unchanged, so the scenario stays valid
    /// wherever it was (`--placement`).
    pub fn with_formation_translated(&self, translation: Point) -> Scenario {
        Scenario {
            formation: Formation {
                slots: self
                    .formation
                    .slots
                    .iter()
                    .map(|s| s + translation)
                    .collect(),
            },
            ..self.clone()
        }
    }

    /// The same scenario with every slot moved by `map` (every drone where it is): for
    /// `--placement free`. The caller keeps the slots more than 2 r_d apart (a rotation and a
    /// translation do; a scale must be bounded below).
    pub fn with_formation_mapped(&self, map: impl Fn(&Point) -> Point) -> Scenario {
        Scenario {
            formation: Formation {
                slots: self.formation.slots.iter().map(map).collect(),
            },
            ..self.clone()
        }
    }

    /// The origin of the scenario's frame on the Earth, `[latitude, longitude, altitude]`
    /// (degrees, degrees, metres above mean sea level), when the `[vehicles]` table gives one.
    pub fn geodetic_origin(&self) -> Option<[f64; 3]> {
        self.origin
    }

    /// The scenario as a file would write it (3D coordinates, drones 1-based): what
    /// [`Scenario::from_spec`] turns back into the same scenario.
    pub fn to_spec(&self) -> crate::ScenarioSpec {
        use crate::spec::{FailureEventSpec, FailureSpec, FormationSpec, SafetySpec, VehiclesSpec};
        let xyz = |p: &Point| vec![p.x, p.y, p.z];
        let one_based = |d: &usize| *d as i64 + 1;
        crate::ScenarioSpec {
            name: Some(self.name.clone()),
            description: self.description.clone(),
            formation: FormationSpec {
                slots: self.formation.slots.iter().map(xyz).collect(),
                altitude: crate::spec::DEFAULT_ALTITUDE,
            },
            failure: FailureSpec {
                failed: self.failed.iter().map(one_based).collect(),
                positions: (self.positions != self.formation.slots)
                    .then(|| self.positions.iter().map(xyz).collect()),
                events: self
                    .events
                    .iter()
                    .map(|e| FailureEventSpec {
                        time: e.time_s,
                        drones: e.drones.iter().map(one_based).collect(),
                    })
                    .collect(),
            },
            safety: SafetySpec {
                drone_radius: self.drone_radius,
            },
            vehicles: (self.system_ids.is_some() || self.origin.is_some()).then(|| VehiclesSpec {
                system_ids: self
                    .system_ids
                    .as_ref()
                    .map(|ids| ids.iter().map(|&id| i64::from(id)).collect()),
                origin: self.origin.map(|o| o.to_vec()),
            }),
        }
    }

    /// Each drone's MAVLink system id, by drone, when the scenario has a `[vehicles]` table.
    pub fn system_ids(&self) -> Option<&[u8]> {
        self.system_ids.as_deref()
    }

    /// Failures during the flight, by ascending time (empty for most scenarios).
    pub fn events(&self) -> &[FailureEvent] {
        &self.events
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The scenario's description, if it has one.
    pub fn description(&self) -> Option<&str> {
        self.description.as_deref()
    }

    /// The formation to restore.
    pub fn formation(&self) -> &Formation {
        &self.formation
    }

    /// The number of drones before the failure (the number of slots).
    pub fn drone_count(&self) -> usize {
        self.formation.len()
    }

    /// The failed drones, 0-based, ascending.
    pub fn failed(&self) -> &[usize] {
        &self.failed
    }

    /// Whether drone `drone` (0-based) has failed.
    pub fn is_failed(&self, drone: usize) -> bool {
        self.failed.binary_search(&drone).is_ok()
    }

    /// The surviving drones, 0-based, ascending.
    pub fn survivors(&self) -> Vec<usize> {
        (0..self.drone_count())
            .filter(|&d| !self.is_failed(d))
            .collect()
    }

    /// The number of surviving drones.
    pub fn survivor_count(&self) -> usize {
        self.drone_count() - self.failed.len()
    }

    /// How many slots the survivors fill: one each, N in all.
    pub fn slots_to_fill(&self) -> usize {
        self.survivor_count()
    }

    /// The current position of every drone in metres, by drone index (failed drones where they
    /// were when they failed).
    pub fn positions(&self) -> &[Point] {
        &self.positions
    }

    /// r_d in metres.
    pub fn drone_radius(&self) -> f64 {
        self.drone_radius
    }

    /// 2 r_d in metres: the distance two drones must stay above (the paper's Tables 3-5).
    pub fn min_separation(&self) -> f64 {
        2.0 * self.drone_radius
    }
}

/// A number as a message shows it: as typed for everyday sizes, in exponent form when very
/// large or small (`1e300`, not three hundred digits).
pub fn shown(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e7).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        x.to_string()
    }
}

/// `[x, y]` or `[x, y, z]` to a point, or the key and reason it is not acceptable.
fn to_point(xyz: &[f64], altitude: f64, key: &str) -> Result<Point, (String, String)> {
    if !(2..=3).contains(&xyz.len()) {
        return Err((
            key.to_owned(),
            format!(
                "has {} coordinate{}, but a point is [x, y] or [x, y, z] in metres",
                xyz.len(),
                if xyz.len() == 1 { "" } else { "s" }
            ),
        ));
    }
    if let Some((j, value)) = xyz
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && v.abs() <= MAX_COORDINATE_M))
    {
        return Err((
            format!("{key}[{j}]"),
            format!(
                "must be a finite number of metres within +-{MAX_COORDINATE_M:e}, not {}",
                shown(*value)
            ),
        ));
    }
    // + 0.0 turns a typed -0.0 into 0.0, so that no output shows "-0".
    Ok(Point::new(
        xyz[0] + 0.0,
        xyz[1] + 0.0,
        xyz.get(2).copied().unwrap_or(altitude) + 0.0,
    ))
}

/// The `[vehicles]` table's origin: latitude in [-90, 90] (but not at a pole, where east is not
/// defined), longitude in [-180, 180], a finite altitude.
fn validate_origin(origin: &[f64]) -> Result<[f64; 3], (String, String)> {
    let key = "vehicles.origin".to_owned();
    let [lat, lon, alt] = origin else {
        return Err((
            key,
            format!(
                "has {} numbers; give [latitude, longitude, altitude]: degrees, degrees, metres \
                 above mean sea level",
                origin.len()
            ),
        ));
    };
    if !(lat.is_finite() && lat.abs() < 89.0) {
        return Err((
            format!("{key}[0]"),
            format!(
                "latitude must be between -89 and 89 degrees, not {}",
                shown(*lat)
            ),
        ));
    }
    if !(lon.is_finite() && lon.abs() <= 180.0) {
        return Err((
            format!("{key}[1]"),
            format!(
                "longitude must be between -180 and 180 degrees, not {}",
                shown(*lon)
            ),
        ));
    }
    if !(alt.is_finite() && alt.abs() <= 100_000.0) {
        return Err((
            format!("{key}[2]"),
            format!(
                "altitude must be a number of metres within +-100 km, not {}",
                shown(*alt)
            ),
        ));
    }
    Ok([*lat, *lon, *alt])
}

/// The `[vehicles]` table's system ids: one per drone, each 1-255 (MAVLink's range; 0 is
/// broadcast), no id twice.
fn validate_system_ids(ids: &[i64], drones: usize) -> Result<Vec<u8>, (String, String)> {
    if ids.len() != drones {
        return Err((
            "vehicles.system_ids".into(),
            format!(
                "has {} entries, but it must give the MAVLink system id of all {drones} drones \
                 (failed ones included), in drone order",
                ids.len()
            ),
        ));
    }
    let mut seen = BTreeSet::new();
    let mut out = Vec::with_capacity(ids.len());
    for (i, &id) in ids.iter().enumerate() {
        let key = format!("vehicles.system_ids[{i}]");
        let Some(id8) = u8::try_from(id).ok().filter(|&v| v >= 1) else {
            return Err((
                key,
                format!("{id} is not a MAVLink system id: they run from 1 to 255"),
            ));
        };
        if !seen.insert(id8) {
            return Err((key, format!("system id {id} is given to two drones")));
        }
        out.push(id8);
    }
    Ok(out)
}

#[cfg(test)]
mod to_spec_tests {
    use crate::{Format, Scenario, ScenarioSpec};

    #[test]
    fn a_scenario_written_back_as_a_spec_reads_as_the_same_scenario() {
        for builtin in crate::builtin::BUILTINS {
            let scenario = builtin.load().unwrap();
            let again = Scenario::from_spec(scenario.to_spec(), "test", "x").unwrap();
            assert_eq!(again, scenario, "{}", builtin.name);
        }
        let text = "[formation]\nslots = [[0, 0], [4, 0], [8, 0, 12]]\n\
                    [failure]\nfailed = [2]\npositions = [[0, 1], [4, 1], [8, 1]]\n\
                    [[failure.events]]\ntime = 2.5\ndrones = [3]\n\
                    [vehicles]\nsystem_ids = [7, 8, 9]\norigin = [47.39, 8.54, 488.0]\n";
        let spec = ScenarioSpec::parse(text, Format::Toml, "t").unwrap();
        let scenario = Scenario::from_spec(spec, "t", "t").unwrap();
        let toml = toml::to_string(&scenario.to_spec()).unwrap();
        let back = ScenarioSpec::parse(&toml, Format::Toml, "t").unwrap();
        assert_eq!(Scenario::from_spec(back, "t", "t").unwrap(), scenario);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Format;

    fn scenario(toml: &str) -> Result<Scenario, ScenarioError> {
        let spec = ScenarioSpec::parse(toml, Format::Toml, "t.toml")?;
        Scenario::from_spec(spec, "t.toml", "t")
    }

    fn key_of(toml: &str) -> String {
        scenario(toml).unwrap_err().key().unwrap_or("").to_owned()
    }

    const FIVE: &str = "[formation]\nslots = [[0, 0], [2, -2], [2, 2], [4, -4], [4, 4]]\n";

    #[test]
    fn defaults_put_drones_on_their_slots() {
        let s = scenario(&format!("{FIVE}[failure]\nfailed = [5, 1]\n")).unwrap();
        assert_eq!(s.name(), "t");
        assert_eq!(s.failed(), &[0, 4]);
        assert_eq!(s.survivors(), vec![1, 2, 3]);
        assert_eq!(s.slots_to_fill(), 3);
        assert_eq!(s.positions(), s.formation().slots());
        assert_eq!(s.formation().slots()[1], Point::new(2.0, -2.0, 10.0));
        assert!(s.formation().is_planar());
        assert!((s.min_separation() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_blank_name_is_no_name() {
        for name in ["\"\"", "\"  \""] {
            let s = scenario(&format!("name = {name}\n{FIVE}")).unwrap();
            assert_eq!(s.name(), "t", "{name}");
        }
        assert_eq!(
            scenario(&format!("name = \"mine\"\n{FIVE}"))
                .unwrap()
                .name(),
            "mine"
        );
    }

    #[test]
    fn one_survivor_and_no_failures_are_valid() {
        let s = scenario("[formation]\nslots = [[0, 0]]\n").unwrap();
        assert_eq!((s.drone_count(), s.survivor_count()), (1, 1));
        let s = scenario(&format!("{FIVE}[failure]\nfailed = [1, 2, 3, 4]\n")).unwrap();
        assert_eq!(s.survivors(), vec![4]);
    }

    #[test]
    fn positions_and_3d_slots() {
        let s = scenario(
            "[formation]\nslots = [[0, 0, 5], [3, 0]]\naltitude = 7\n\
             [failure]\npositions = [[0.5, 0], [3, 0, 8]]\n",
        )
        .unwrap();
        assert_eq!(s.formation().slots()[1], Point::new(3.0, 0.0, 7.0));
        assert_eq!(s.positions()[0], Point::new(0.5, 0.0, 7.0));
        assert!(!s.formation().is_planar());
    }

    #[test]
    fn coordinates_beyond_the_bound_are_refused_with_their_key() {
        // 1e154 squared overflows; 1e300 is infinite once subtracted from its negative.
        for far in ["1e154", "1e300", "-1.0000001e7"] {
            let toml = format!("[formation]\nslots = [[0, 0], [{far}, 0]]\n");
            let err = scenario(&toml).unwrap_err();
            assert_eq!(err.key(), Some("formation.slots[1][0]"), "{far}");
            assert!(err.to_string().contains("within +-1e7"), "{err}");
        }
        let toml =
            "[formation]\nslots = [[0, 0], [3, 0]]\n[failure]\npositions = [[0, 0], [0, 2e7]]\n";
        assert_eq!(
            scenario(toml).unwrap_err().key(),
            Some("failure.positions[1][1]")
        );
        let toml = "[formation]\nslots = [[0, 0], [3, 0]]\naltitude = 1e8\n";
        assert_eq!(
            scenario(toml).unwrap_err().key(),
            Some("formation.altitude")
        );
        // The bound itself is allowed.
        assert!(scenario("[formation]\nslots = [[0, 0], [1e7, -1e7, 1e7]]\n").is_ok());
    }

    #[test]
    fn each_invalid_value_names_its_key() {
        assert_eq!(key_of("[formation]\nslots = []\n"), "formation.slots");
        assert_eq!(
            key_of("[formation]\nslots = [[0, 0], [1]]\n"),
            "formation.slots[1]"
        );
        assert_eq!(
            key_of("[formation]\nslots = [[0, 0], [5, 5, 5, 5]]\n"),
            "formation.slots[1]"
        );
        assert_eq!(
            key_of("[formation]\nslots = [[0, nan]]\n"),
            "formation.slots[0][1]"
        );
        assert_eq!(
            key_of("[formation]\nslots = [[0, 0], [-inf, 0]]\n"),
            "formation.slots[1][0]"
        );
        assert_eq!(
            key_of("[formation]\nslots = [[0, 0], [5, 5], [0.9, 0]]\n"),
            "formation.slots[2]"
        );
        assert_eq!(
            key_of("[formation]\nslots = [[0, 0]]\naltitude = nan\n"),
            "formation.altitude"
        );
        assert_eq!(
            key_of(&format!("{FIVE}[failure]\nfailed = [0]\n")),
            "failure.failed[0]"
        );
        assert_eq!(
            key_of(&format!("{FIVE}[failure]\nfailed = [2, 6]\n")),
            "failure.failed[1]"
        );
        assert_eq!(
            key_of(&format!("{FIVE}[failure]\nfailed = [-3]\n")),
            "failure.failed[0]"
        );
        assert_eq!(
            key_of(&format!("{FIVE}[failure]\nfailed = [2, 3, 2]\n")),
            "failure.failed[2]"
        );
        assert_eq!(
            key_of(&format!("{FIVE}[failure]\nfailed = [1, 2, 3, 4, 5]\n")),
            "failure.failed"
        );
        assert_eq!(
            key_of(&format!("{FIVE}[failure]\npositions = [[0, 0]]\n")),
            "failure.positions"
        );
        assert_eq!(
            key_of(&format!("{FIVE}[safety]\ndrone_radius = 0\n")),
            "safety.drone_radius"
        );
        assert_eq!(
            key_of(&format!("{FIVE}[safety]\ndrone_radius = -1\n")),
            "safety.drone_radius"
        );
    }

    #[test]
    fn slot_spacing_is_against_twice_the_radius() {
        // 2.5 m apart: fine at r_d = 1, too close at r_d = 1.25 (exactly 2 r_d) and beyond.
        let two = "[formation]\nslots = [[0, 0], [2.5, 0]]\n";
        assert!(scenario(&format!("{two}[safety]\ndrone_radius = 1.0\n")).is_ok());
        let e = scenario(&format!("{two}[safety]\ndrone_radius = 1.25\n")).unwrap_err();
        assert!(
            e.to_string().contains("slot 2 is 2.5000 m from slot 1"),
            "{e}"
        );
    }

    #[test]
    fn failed_drones_may_overlap_but_survivors_may_not() {
        let base = "[formation]\nslots = [[0, 0], [4, 0], [8, 0]]\n";
        // Drone 1 (failed) sits on drone 2's position: fine.
        assert!(
            scenario(&format!(
                "{base}[failure]\nfailed = [1]\npositions = [[4, 0], [4, 0.2], [8, 0]]\n"
            ))
            .is_ok()
        );
        // Survivors 2 and 3 0.5 m apart: rejected, naming drone 3's entry.
        let e = scenario(&format!(
            "{base}[failure]\nfailed = [1]\npositions = [[0, 0], [4, 0], [4.5, 0]]\n"
        ))
        .unwrap_err();
        assert_eq!(e.key(), Some("failure.positions[2]"));
    }
}
