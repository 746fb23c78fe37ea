//! `regroup._regroup`: the native half of the Python package. The public API, its docstrings and
//! its argument handling are in `python/regroup/__init__.py`; this module does the work, on the
//! regroup libraries, with the GIL released while it plans or flies.
//!
//! Indices here are 0-based (numpy's convention): drone `drones[i]` takes slot `slots[i]`.
//! Scenario files and the CLI's JSON (`Plan.to_dict`, `Flight.metrics`) keep their 1-based
//! numbers, so that a dict compares equal to `regroup plan --json`.

use std::time::Instant;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use regroup_core::{Format, Point};
use regroup_plan::json::PlanJson;
use regroup_plan::{FillPolicy, Planner, PlannerChoice, PlannerKind, Problem};
use regroup_sim::{ReferenceKind, SimParams};

/// `(rows, columns)` of an assignment, as scipy returns them.
type Pairs<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray1<i64>>);

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Errors from the libraries: bad input as `ValueError`, the rest as `RuntimeError`, with the
/// whole chain of causes in the message.
fn mission_error(e: regroup_mission::MissionError) -> PyErr {
    let mut text = e.to_string();
    let mut source = std::error::Error::source(&e);
    while let Some(s) = source {
        text.push_str(&format!(": {s}"));
        source = s.source();
    }
    if e.is_input_error() || e.is_no_acceptable_result() {
        PyValueError::new_err(text)
    } else {
        PyRuntimeError::new_err(text)
    }
}

/// A formation, its failed drones, where the drones are, and the safety radius.
#[pyclass(name = "_Scenario", module = "regroup._regroup", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub(crate) inner: regroup_core::Scenario,
}

fn points_array<'py>(py: Python<'py>, points: &[Point]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = points.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    Array2::from_shape_vec((points.len(), 3), flat)
        .expect("3 coordinates per point")
        .into_pyarray(py)
}

fn indices(py: Python<'_>, v: impl IntoIterator<Item = usize>) -> Bound<'_, PyArray1<i64>> {
    PyArray1::from_vec(py, v.into_iter().map(|i| i as i64).collect())
}

#[pymethods]
impl PyScenario {
    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_owned()
    }
    /// Slot coordinates, (m, 3), metres.
    #[getter]
    fn slots<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        points_array(py, self.inner.formation().slots())
    }
    /// Every drone's current position (failed ones included), (n, 3), metres.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        points_array(py, self.inner.positions())
    }
    /// The failed drones, 0-based, ascending.
    #[getter]
    fn failed<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices(py, self.inner.failed().iter().copied())
    }
    /// The surviving drones, 0-based, ascending.
    #[getter]
    fn survivors<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices(py, self.inner.survivors())
    }
    /// r_d, metres.
    #[getter]
    fn drone_radius(&self) -> f64 {
        self.inner.drone_radius()
    }
    /// Scripted failures during the flight: (time_s, 0-based drones) pairs.
    #[getter]
    fn events(&self) -> Vec<(f64, Vec<usize>)> {
        self.inner
            .events()
            .iter()
            .map(|e| (e.time_s, e.drones.clone()))
            .collect()
    }
    /// The scenario as a TOML file (`regroup` reads it back as the same scenario).
    fn to_toml(&self) -> PyResult<String> {
        toml::to_string(&self.inner.to_spec()).map_err(value_error)
    }
}

/// A scenario from the text of a scenario file (`format`: "toml" or "json"); errors name the
/// field as the CLI's do.
#[pyfunction]
fn scenario_from_text(text: &str, format: &str, origin: &str) -> PyResult<PyScenario> {
    let format = match format {
        "toml" => Format::Toml,
        "json" => Format::Json,
        other => return Err(value_error(format!("unknown format {other:?}"))),
    };
    let spec = regroup_core::ScenarioSpec::parse(text, format, origin).map_err(value_error)?;
    let inner = regroup_core::Scenario::from_spec(spec, origin, "scenario").map_err(value_error)?;
    Ok(PyScenario { inner })
}

/// A scenario file, or a built-in scenario by name.
#[pyfunction]
fn load(name_or_path: &str) -> PyResult<PyScenario> {
    let inner = regroup_core::load(name_or_path).map_err(value_error)?;
    Ok(PyScenario { inner })
}

/// The names of the built-in scenarios.
#[pyfunction]
fn builtin_names() -> Vec<&'static str> {
    regroup_core::builtin::BUILTINS
        .iter()
        .map(|b| b.name)
        .collect()
}

/// A generated scenario, as `regroup generate` makes it.
#[pyfunction]
#[pyo3(signature = (shape, n, spacing, fail_fraction, seed, failure, name))]
fn generate(
    shape: &str,
    n: usize,
    spacing: f64,
    fail_fraction: f64,
    seed: u64,
    failure: &str,
    name: Option<String>,
) -> PyResult<PyScenario> {
    use regroup_core::generate::{GenerateOptions, Shape};
    let shape = Shape::from_name(shape).ok_or_else(|| {
        value_error(format!(
            "shape: unknown shape {shape:?} (grid, ring, random, sphere, lattice)"
        ))
    })?;
    // The CLI's rule, in the argument's name: slots more than 2 r_d apart.
    let least =
        regroup_core::generate::least_spacing(shape, regroup_core::spec::DEFAULT_DRONE_RADIUS);
    if spacing.is_finite() && spacing > 0.0 && spacing <= least {
        return Err(value_error(format!(
            "spacing must be more than {least} m for {}: slots must stay more than 2 r_d = {} m \
             apart{}, not {spacing}",
            shape.name(),
            2.0 * regroup_core::spec::DEFAULT_DRONE_RADIUS,
            if shape == Shape::Random {
                ", and a jittered grid keeps only 0.4 of its spacing"
            } else {
                ""
            }
        )));
    }
    let options = GenerateOptions {
        shape,
        drones: n,
        spacing,
        fail_fraction,
        seed,
    };
    let mut spec = regroup_core::generate::generate(&options).map_err(value_error)?;
    match failure {
        "random" => {}
        "cluster" => regroup_core::generate::cluster_failures(&mut spec, seed),
        other => {
            return Err(value_error(format!(
                "failure: {other:?} is not random or cluster"
            )));
        }
    }
    if let Some(name) = name {
        spec.name = Some(name);
    }
    let inner =
        regroup_core::Scenario::from_spec(spec, "generate", &format!("{}-{n}", shape.name()))
            .map_err(value_error)?;
    Ok(PyScenario { inner })
}

/// Random trial `seed` of the safety studies (`regroup_core::generate::random_trial`).
#[pyfunction]
fn random_trial(seed: u64) -> PyResult<PyScenario> {
    let inner = regroup_core::generate::random_trial(seed).map_err(value_error)?;
    Ok(PyScenario { inner })
}

/// Keeps min-energy's energy tables in `dir` (`None`: nowhere on disk).
#[pyfunction]
#[pyo3(signature = (dir))]
fn set_cache_dir(dir: Option<std::path::PathBuf>) {
    regroup_plan::table_cache::set_table_cache_dir(dir);
}

/// Where min-energy's energy tables are kept, if anywhere.
#[pyfunction]
fn cache_dir() -> Option<std::path::PathBuf> {
    regroup_plan::table_cache::table_cache_dir()
}

/// A plan: which surviving drone takes which slot.
#[pyclass(name = "_Plan", module = "regroup._regroup", frozen)]
pub struct PyPlan {
    pub(crate) inner: regroup_plan::Plan,
    scenario: String,
    seconds: f64,
    repair: Option<String>,
}

#[pymethods]
impl PyPlan {
    /// The assigned drones, 0-based: drone `drones[i]` takes slot `slots[i]`.
    #[getter]
    fn drones<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices(py, self.inner.assignment.iter().map(|t| t.drone))
    }
    /// Their slots, 0-based.
    #[getter]
    fn slots<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices(py, self.inner.assignment.iter().map(|t| t.slot))
    }
    /// The planner's name.
    #[getter]
    fn planner(&self) -> &'static str {
        self.inner.planner.name()
    }
    /// Whether the plan passed the validity check (each survivor once, distinct slots).
    #[getter]
    fn valid(&self) -> bool {
        self.inner.valid()
    }
    /// What the validity check found wrong (empty when valid).
    #[getter]
    fn problems(&self) -> Vec<String> {
        self.inner.problems.clone()
    }
    /// Whether the separation certificate holds (synchronized straight moves, every pair more
    /// than 2 r_d + the flight margin apart).
    #[getter]
    fn certified(&self) -> bool {
        self.inner.separation.certified
    }
    /// D_T, metres.
    #[getter]
    fn total_distance(&self) -> f64 {
        self.inner.total_distance
    }
    /// D_M, the longest move, metres.
    #[getter]
    fn max_distance(&self) -> f64 {
        self.inner.max_distance
    }
    /// Sum of squared move lengths, m².
    #[getter]
    fn sum_squared_distance(&self) -> f64 {
        self.inner.sum_squared_distance
    }
    /// Wall-clock time of planning (and of making safe), s.
    #[getter]
    fn planning_time_s(&self) -> f64 {
        self.seconds
    }
    /// With safe=True: what was changed to get a certified plan, or None.
    #[getter]
    fn repair(&self) -> Option<String> {
        self.repair.clone()
    }
    /// With safe=True: which repair made the plan certified (`capt`, `delays`, `layers`), or None.
    #[getter]
    fn repair_kind(&self) -> Option<&'static str> {
        regroup_plan::RepairKind::of(&self.inner, self.repair.as_deref()).map(|k| k.name())
    }
    /// The plan as `regroup plan --json` prints it (drones and slots 1-based), as JSON text.
    fn to_json(&self) -> PyResult<String> {
        let json = PlanJson::new(&self.inner, &self.scenario, self.seconds)
            .repaired(&self.inner, self.repair.as_deref());
        serde_json::to_string(&json).map_err(value_error)
    }
}

fn planner_choice(
    planner: &str,
    lambda: Option<f64>,
    los_clearance: Option<f64>,
    budget: Option<u64>,
) -> PyResult<PlannerChoice> {
    let kind = PlannerKind::from_name(planner).ok_or_else(|| {
        let names: Vec<&str> = PlannerKind::ALL.iter().map(|k| k.name()).collect();
        value_error(format!(
            "planner: unknown planner {planner:?}; the planners are {}",
            names.join(", ")
        ))
    })?;
    let non_negative = |name: &str, v: Option<f64>| match v {
        Some(x) if !(x.is_finite() && x >= 0.0) => Err(value_error(format!(
            "{name} must be a finite number >= 0, not {x}"
        ))),
        other => Ok(other),
    };
    let lambda = non_negative("lambda_", lambda)?;
    let los_clearance = non_negative("los_clearance", los_clearance)?;
    if lambda.is_some() && kind != PlannerKind::Tps {
        return Err(value_error(format!(
            "lambda_ applies to tps only, not to planner {planner:?}"
        )));
    }
    let chain_planner = matches!(kind, PlannerKind::Doa | PlannerKind::Toa);
    if !chain_planner && (los_clearance.is_some() || budget.is_some()) {
        return Err(value_error(format!(
            "los_clearance and budget apply to doa and toa only, not to planner {planner:?}"
        )));
    }
    if budget == Some(0) {
        return Err(value_error(
            "budget must be at least 1 explored node, not 0",
        ));
    }
    let chain = |base: regroup_plan::ChainSearch| regroup_plan::ChainSearch {
        los_clearance: los_clearance.unwrap_or(base.los_clearance),
        budget: budget.unwrap_or(base.budget),
        ..base
    };
    Ok(match kind {
        PlannerKind::Tps => {
            PlannerChoice::Tps(regroup_plan::Tps::with_lambda(lambda.unwrap_or(0.0)))
        }
        PlannerKind::Doa => PlannerChoice::Doa(chain(regroup_plan::ChainSearch::doa())),
        PlannerKind::Toa => PlannerChoice::Toa(chain(regroup_plan::ChainSearch::toa())),
        other => other.with_defaults(),
    })
}

fn fill_policy(fill: &str) -> PyResult<FillPolicy> {
    match fill {
        "first" => Ok(FillPolicy::First),
        "best" => Ok(FillPolicy::Best),
        other => Err(value_error(format!(
            "fill: {other:?} is not \"first\" (slots 0..N-1) or \"best\""
        ))),
    }
}

fn supervisor(
    planner: PlannerChoice,
    fill: FillPolicy,
    safe: bool,
    reference: ReferenceKind,
) -> regroup_mission::Supervisor {
    regroup_mission::Supervisor {
        fill,
        safe,
        ..regroup_mission::Supervisor::new(planner, reference)
    }
}

/// The simulator's reference named `reference` ("step" or "synchronized", whose longest move
/// peaks at `max_speed` m/s).
fn reference_of(reference: &str, max_speed: f64) -> PyResult<ReferenceKind> {
    if !(max_speed.is_finite() && max_speed > 0.0) {
        return Err(value_error(format!(
            "max_speed must be a positive number of m/s, not {max_speed}"
        )));
    }
    match reference {
        "step" => Ok(ReferenceKind::Step),
        "synchronized" => Ok(ReferenceKind::Synchronized { max_speed }),
        other => Err(value_error(format!(
            "reference: {other:?} is not \"step\" or \"synchronized\""
        ))),
    }
}

/// Plans `scenario` (min-energy for the E of `reference`; the others do not depend on it).
#[pyfunction]
#[pyo3(signature = (scenario, planner, fill, safe, lambda_, los_clearance, budget, reference="step", max_speed=1.0))]
#[allow(clippy::too_many_arguments)]
fn plan(
    py: Python<'_>,
    scenario: &PyScenario,
    planner: &str,
    fill: &str,
    safe: bool,
    lambda_: Option<f64>,
    los_clearance: Option<f64>,
    budget: Option<u64>,
    reference: &str,
    max_speed: f64,
) -> PyResult<PyPlan> {
    let choice = planner_choice(planner, lambda_, los_clearance, budget)?;
    let fill = fill_policy(fill)?;
    let supervisor = supervisor(choice, fill, safe, reference_of(reference, max_speed)?);
    let inner = &scenario.inner;
    let (planned, seconds) = interruptible(py, || {
        let started = Instant::now();
        let planned = supervisor.plan(inner);
        (planned, started.elapsed().as_secs_f64())
    })?;
    let (plan, repair) =
        planned.map_err(|e| mission_error(regroup_mission::MissionError::Plan(e)))?;
    Ok(PyPlan {
        inner: plan,
        scenario: inner.name().to_owned(),
        seconds,
        repair,
    })
}

/// `scenario` with its formation placed for `planner` (`placement`: "translate" or "free",
/// scales in [scale_low, scale_high] for "free"), and what the placement did as the JSON of
/// `regroup plan --json`'s `placement`.
#[pyfunction]
#[pyo3(signature = (scenario, planner, fill, placement, scale_low, scale_high))]
fn place(
    py: Python<'_>,
    scenario: &PyScenario,
    planner: &str,
    fill: &str,
    placement: &str,
    scale_low: f64,
    scale_high: f64,
) -> PyResult<(PyScenario, String)> {
    use regroup_plan::{Placement, ScaleRange};
    let kind = planner_choice(planner, None, None, None)?.kind();
    let fill = fill_policy(fill)?;
    let placement = match placement {
        "fixed" => Placement::Fixed,
        "translate" => Placement::Translate,
        "free" => Placement::Free,
        other => {
            return Err(value_error(format!(
                "placement: {other:?} is not \"fixed\", \"translate\" or \"free\""
            )));
        }
    };
    let scales = ScaleRange {
        low: scale_low,
        high: scale_high,
    };
    let inner = &scenario.inner;
    let placed = interruptible(py, || {
        regroup_plan::placement::place(inner, kind, fill, placement, scales)
    })?
    .map_err(|e| {
        // The library names the CLI's flags; Python's are the keyword arguments.
        value_error(
            e.to_string()
                .replacen("--scale-range", "scale_range", 1)
                .replacen("--placement", "placement", 1),
        )
    })?;
    let json = serde_json::to_string(&regroup_plan::json::PlacementJson::of(&placed))
        .map_err(value_error)?;
    Ok((
        PyScenario {
            inner: placed.scenario,
        },
        json,
    ))
}

fn point_rows(array: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Point>> {
    let a = array.as_array();
    let dims = a.ncols();
    if !(2..=3).contains(&dims) {
        return Err(value_error(format!(
            "{name} must have 2 or 3 columns (x, y[, z]), not {dims}"
        )));
    }
    let mut out = Vec::with_capacity(a.nrows());
    for (i, row) in a.rows().into_iter().enumerate() {
        if row.iter().any(|v| !v.is_finite()) {
            return Err(value_error(format!(
                "{name}[{i}] has a coordinate that is not a finite number"
            )));
        }
        out.push(Point::new(
            row[0],
            row[1],
            if dims == 3 { row[2] } else { 0.0 },
        ));
    }
    Ok(out)
}

/// The optimal assignment of point set `starts` (n) to `targets` (m >= n) for `cost`
/// ("distance", "squared", "bottleneck"), without a cost matrix: (rows, columns), rows = 0..n.
#[pyfunction]
fn assign<'py>(
    py: Python<'py>,
    starts: PyReadonlyArray2<'py, f64>,
    targets: PyReadonlyArray2<'py, f64>,
    cost: &str,
) -> PyResult<Pairs<'py>> {
    let kind = match cost {
        "distance" => PlannerKind::MinTotal,
        "squared" => PlannerKind::Capt,
        "bottleneck" => PlannerKind::MinMax,
        other => {
            return Err(value_error(format!(
                "cost: {other:?} is not \"distance\", \"squared\" or \"bottleneck\""
            )));
        }
    };
    let starts = point_rows(&starts, "starts")?;
    let targets = point_rows(&targets, "targets")?;
    if starts.len() > targets.len() {
        return Err(value_error(format!(
            "starts has {} points but targets only {}: each start needs its own target \
             (n <= m)",
            starts.len(),
            targets.len()
        )));
    }
    if starts.is_empty() {
        return Ok((indices(py, []), indices(py, [])));
    }
    let column_of = py
        .detach(|| assign_points(&starts, &targets, kind))
        .map_err(value_error)?;
    Ok((indices(py, 0..column_of.len()), indices(py, column_of)))
}

/// The planners' solvers on two point sets: a scenario whose survivors are the starts and whose
/// slots are the targets (fill "best": any n of the m), with a radius small enough for any
/// distinct points. Coinciding points (which a scenario refuses) are solved by the dense
/// shortest-augmenting-path solver on costs computed on the fly.
fn assign_points(
    starts: &[Point],
    targets: &[Point],
    kind: PlannerKind,
) -> Result<Vec<usize>, String> {
    let n = starts.len();
    let m = targets.len();
    let xyz = |p: &Point| vec![p.x, p.y, p.z];
    let mut positions: Vec<Vec<f64>> = starts.iter().map(xyz).collect();
    positions.extend(targets[n..].iter().map(xyz));
    let spec = regroup_core::ScenarioSpec {
        safety: regroup_core::spec::SafetySpec {
            drone_radius: f64::MIN_POSITIVE,
        },
        ..regroup_core::ScenarioSpec::from_slots(
            targets.iter().map(xyz).collect(),
            (n as i64 + 1..=m as i64).collect(),
            Some(positions),
        )
    };
    match regroup_core::Scenario::from_spec(spec, "assign", "assign") {
        Ok(scenario) => {
            let fill = if n == m {
                FillPolicy::First
            } else {
                FillPolicy::Best
            };
            let problem = Problem::new(&scenario, fill);
            let solution = match kind.with_defaults() {
                PlannerChoice::MinTotal(p) => p.solve(&problem),
                PlannerChoice::Capt(p) => p.solve(&problem),
                PlannerChoice::MinMax(p) => p.solve(&problem),
                _ => unreachable!("assign uses the exact planners only"),
            }
            .map_err(|e| e.to_string())?;
            // The problem's columns are slots in order (fill best: all m; first: 0..n).
            Ok(solution
                .column_of
                .iter()
                .map(|&c| problem.slots[c])
                .collect())
        }
        // Points a scenario refuses (coinciding, or beyond its coordinate bound): the dense
        // shortest-augmenting-path solver on costs computed on the fly (O(n^2 m)).
        Err(_) => {
            let distance = |r: usize, c: usize| (starts[r] - targets[c]).norm();
            let infeasible = |_| "no assignment exists".to_owned();
            match kind {
                PlannerKind::MinTotal => regroup_plan::lsap::solve(n, m, distance)
                    .map(|a| a.column_of)
                    .map_err(infeasible),
                PlannerKind::Capt => regroup_plan::lsap::solve(n, m, |r, c| {
                    let d = distance(r, c);
                    d * d
                })
                .map(|a| a.column_of)
                .map_err(infeasible),
                _ => {
                    // The bottleneck: the least pair distance at which every start still has a
                    // target (binary search over the distinct distances), then the least sum of
                    // squares among the pairs within it.
                    let within = |t: f64| {
                        move |r: usize, c: usize| {
                            let d = distance(r, c);
                            if d <= t { d * d } else { f64::INFINITY }
                        }
                    };
                    let mut values: Vec<f64> = (0..n)
                        .flat_map(|r| (0..m).map(move |c| distance(r, c)))
                        .collect();
                    values.sort_by(f64::total_cmp);
                    values.dedup();
                    let (mut lo, mut hi) = (0, values.len() - 1);
                    while lo < hi {
                        let mid = (lo + hi) / 2;
                        if regroup_plan::lsap::solve(n, m, within(values[mid])).is_ok() {
                            hi = mid;
                        } else {
                            lo = mid + 1;
                        }
                    }
                    regroup_plan::lsap::solve(n, m, within(values[lo]))
                        .map(|a| a.column_of)
                        .map_err(infeasible)
                }
            }
        }
    }
}

/// scipy's `linear_sum_assignment` on a dense matrix: (rows, columns), rows ascending.
#[pyfunction]
fn linear_sum_assignment<'py>(
    py: Python<'py>,
    cost: PyReadonlyArray2<'py, f64>,
    maximize: bool,
) -> PyResult<Pairs<'py>> {
    let a = cost.as_array();
    let (r, c) = a.dim();
    // scipy's rules: NaN and -inf are invalid (+inf with maximize), +inf forbids a pair.
    let invalid = a.iter().any(|&v| {
        v.is_nan() || (!maximize && v == f64::NEG_INFINITY) || (maximize && v == f64::INFINITY)
    });
    if invalid {
        return Err(value_error("matrix contains invalid numeric entries"));
    }
    if r == 0 || c == 0 {
        return Ok((indices(py, []), indices(py, [])));
    }
    let transposed = r > c;
    let (rows, columns) = if transposed { (c, r) } else { (r, c) };
    // The solver reads each cost many times: from one contiguous row-major slice (numpy's own
    // buffer when it is one and nothing needs changing; else one copy, transposed and negated
    // as asked), not through ndarray's indexing.
    let copied: Vec<f64>;
    let costs: &[f64] = match a.as_slice() {
        Some(slice) if !transposed && !maximize => slice,
        _ => {
            let sign = if maximize { -1.0 } else { 1.0 };
            copied = if transposed {
                (0..rows)
                    .flat_map(|i| (0..columns).map(move |j| (i, j)))
                    .map(|(i, j)| sign * a[(j, i)])
                    .collect()
            } else {
                a.iter().map(|&v| sign * v).collect()
            };
            &copied
        }
    };
    let solved =
        py.detach(|| regroup_plan::lsap::solve(rows, columns, |i, j| costs[i * columns + j]));
    let Ok(assignment) = solved else {
        return Err(value_error("cost matrix is infeasible"));
    };
    let mut pairs: Vec<(usize, usize)> = assignment
        .column_of
        .iter()
        .enumerate()
        .map(|(i, &j)| if transposed { (j, i) } else { (i, j) })
        .collect();
    pairs.sort_unstable();
    Ok((
        indices(py, pairs.iter().map(|p| p.0)),
        indices(py, pairs.iter().map(|p| p.1)),
    ))
}

impl PyFlight {
    /// A (T, n, 3) array of one vector per sample and drone (`samples` of each drone's trace,
    /// and what it is before the first), each drone's last after it left.
    fn per_sample<'py>(
        &self,
        py: Python<'py>,
        samples: impl Fn(&regroup_sim::DroneTrace) -> (&Vec<regroup_core::Point>, regroup_core::Point),
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let t = self.trace.times.len();
        let n = self.trace.drones.len();
        let mut flat = vec![0.0; t * n * 3];
        for (j, d) in self.trace.drones.iter().enumerate() {
            let (values, before) = samples(d);
            for k in 0..t {
                let p = values.get(k).or(values.last()).copied().unwrap_or(before);
                let at = (k * n + j) * 3;
                flat[at..at + 3].copy_from_slice(&[p.x, p.y, p.z]);
            }
        }
        let array = numpy::ndarray::Array3::from_shape_vec((t, n, 3), flat).map_err(value_error)?;
        Ok(array.into_pyarray(py))
    }
}

/// A flight: the trace and its metrics.
#[pyclass(name = "_Flight", module = "regroup._regroup", frozen)]
pub struct PyFlight {
    trace: regroup_sim::Trace,
    metrics_json: String,
    /// The plans flown: the first, then one per replan after failures during the flight.
    plans: Vec<FlownPlan>,
    /// The scenario's name (for the plans' JSON).
    scenario: String,
    /// The closest pair if it came within 2 r_d (0-based drones, distance m, time s), looked
    /// for among every pair whatever `pairs_within` listed (as the CLI's exit code 3).
    collision: Option<(usize, usize, f64, f64)>,
    /// The scenario's failures in flight that did not happen (the flight ended first): time s,
    /// 0-based drones.
    unreached: Vec<(f64, Vec<usize>)>,
}

#[pymethods]
impl PyFlight {
    /// Sample times, s, (T,).
    #[getter]
    fn times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.trace.times.clone())
    }
    /// The drones that flew, 0-based, in the order of `positions`' second axis.
    #[getter]
    fn drones<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices(py, self.trace.drones.iter().map(|d| d.drone))
    }
    /// Positions, (T, n, 3), metres; a drone that failed during the flight keeps its last
    /// position (NaN after it left would break sums) — see `samples_flown`.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        self.per_sample(py, |d| (&d.position, d.start))
    }
    /// Velocities, (T, n, 3), m/s, world frame; a drone that failed during the flight keeps its
    /// last velocity, as `positions` its last position.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        self.per_sample(py, |d| (&d.velocity, regroup_core::Point::zeros()))
    }
    /// For each drone of `drones`, the number of samples it flew (T unless it failed).
    #[getter]
    fn samples_flown<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        indices(py, self.trace.drones.iter().map(|d| d.position.len()))
    }
    /// The closest pair if it came within 2 r_d: (drone, drone, distance m, time s), 0-based.
    #[getter]
    fn collision(&self) -> Option<(usize, usize, f64, f64)> {
        self.collision
    }
    /// The failures in flight that did not happen (the flight ended first): (time s, drones).
    #[getter]
    fn unreached_events(&self) -> Vec<(f64, Vec<usize>)> {
        self.unreached.clone()
    }
    /// Whether every drone settled within the time limit.
    #[getter]
    fn settled(&self) -> bool {
        self.trace.settled
    }
    /// The metrics as `regroup simulate --json` prints them, as JSON text.
    fn metrics_json(&self) -> String {
        self.metrics_json.clone()
    }
    /// How many plans were flown (1, plus one per replan after failures during the flight).
    #[getter]
    fn phases(&self) -> usize {
        self.plans.len()
    }
    /// The plans flown, in order: the first (at t = 0), then one per replan.
    fn plans(&self) -> Vec<PyPlan> {
        self.plans
            .iter()
            .map(|flown| PyPlan {
                inner: flown.plan.clone(),
                scenario: self.scenario.clone(),
                seconds: flown.planning_time_s,
                repair: flown.repair.clone(),
            })
            .collect()
    }
    /// When each plan of `plans()` was made, s since the flight began (0 for the first).
    #[getter]
    fn plan_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.plans.iter().map(|p| p.time_s).collect())
    }
}

/// One plan of a flight, with when and how it was made.
struct FlownPlan {
    plan: regroup_plan::Plan,
    /// When, s since the flight began.
    time_s: f64,
    /// With `safe`: what was changed to get a certified plan.
    repair: Option<String>,
    /// Wall-clock time of planning (and making safe), s.
    planning_time_s: f64,
}

/// Flies `scenario` (its plan from `planner`, or `plan` if given) through the nonlinear model.
#[pyfunction]
#[pyo3(signature = (scenario, plan, planner, fill, safe, reference, max_speed, sample_rate, dt, time_limit, pairs_within))]
#[allow(clippy::too_many_arguments)]
fn simulate(
    py: Python<'_>,
    scenario: &PyScenario,
    plan: Option<&PyPlan>,
    planner: &str,
    fill: &str,
    safe: bool,
    reference: &str,
    max_speed: f64,
    sample_rate: f64,
    dt: f64,
    time_limit: f64,
    pairs_within: Option<f64>,
) -> PyResult<PyFlight> {
    if let Some(h) = pairs_within
        && !(h.is_finite() && h > 0.0)
    {
        return Err(value_error(format!(
            "pairs_within must be a positive number of metres, not {h}"
        )));
    }
    let reference = reference_of(reference, max_speed)?;
    if reference == ReferenceKind::Step && (safe || plan.is_some_and(|p| p.inner.staging.is_some()))
    {
        // As the CLI: certified plans (and their stages) are for the synchronized reference.
        return Err(value_error(
            "reference: safe plans are certified for synchronized straight moves; use \
             reference=\"synchronized\" (the step reference jumps every drone to its slot)",
        ));
    }
    let params = SimParams {
        reference,
        dt,
        sample_rate_hz: sample_rate,
        time_limit_s: time_limit,
        // What Python is given holds no rotor samples: they would only fill memory.
        record_rotors: false,
        ..SimParams::default()
    };
    // Named as the Python arguments are (the simulator says `sample_rate_hz`, `time_limit_s`).
    params.validate().map_err(|e| match e {
        regroup_sim::SimError::InvalidParameter { parameter, reason } => {
            let argument = match parameter {
                "sample_rate_hz" => "sample_rate",
                "time_limit_s" => "time_limit",
                other => other,
            };
            value_error(format!("{argument}: {reason}"))
        }
        other => value_error(other),
    })?;
    let choice = planner_choice(planner, None, None, None)?;
    let fill = fill_policy(fill)?;
    let inner = &scenario.inner;
    let given = plan.map(|p| (p.inner.clone(), p.repair.clone(), p.seconds));
    type Flown = (
        regroup_sim::Trace,
        Vec<FlownPlan>,
        Vec<regroup_core::FailureEvent>,
    );
    let fly = || -> Result<Flown, regroup_mission::MissionError> {
        let controller = regroup_sim::Controller::design(&params.quad, &params.weights)
            .map_err(regroup_sim::SimError::from)?;
        match given {
            Some((plan, repair, seconds)) => {
                let trace = regroup_mission::simulate_with(inner, &plan, &params, &controller)?;
                let flown = FlownPlan {
                    plan,
                    time_s: 0.0,
                    repair,
                    planning_time_s: seconds,
                };
                Ok((trace, vec![flown], Vec::new()))
            }
            None => {
                let supervisor = supervisor(choice, fill, safe, reference);
                let mut world = regroup_mission::SimWorld::new(inner, &params, &controller);
                let log = supervisor.run(inner, &mut world)?;
                let trace = world.finish()?;
                let plans = log
                    .decisions
                    .into_iter()
                    .map(|d| FlownPlan {
                        plan: d.plan,
                        time_s: d.time_s,
                        repair: d.repair,
                        planning_time_s: d.planning_time_s,
                    })
                    .collect();
                Ok((trace, plans, log.unreached_events))
            }
        }
    };
    let flown = interruptible(py, fly)?;
    let (trace, plans, unreached) = flown.map_err(mission_error)?;
    let required = inner.min_separation();
    let collision = regroup_metrics::min_separation(&regroup_metrics::pair_min_distances_within(
        &trace, required,
    ))
    .filter(|p| p.distance <= required)
    .map(|p| (p.p, p.q, p.distance, p.time_s));
    let unreached = unreached
        .into_iter()
        .map(|e| (e.time_s, e.drones))
        .collect();
    let refs: Vec<&regroup_plan::Plan> = plans.iter().map(|p| &p.plan).collect();
    // As the CLI: every pair's D_C, or above 200 survivors those that came within 10 m.
    let pairs_within = pairs_within.or_else(|| (inner.survivor_count() > 200).then_some(10.0));
    let metrics = regroup_metrics::evaluate_phases(&refs, &trace, pairs_within);
    let metrics_json = serde_json::to_string(&regroup_metrics::json::MetricsJson::new(&metrics))
        .map_err(value_error)?;
    Ok(PyFlight {
        metrics_json,
        trace,
        plans,
        scenario: inner.name().to_owned(),
        collision,
        unreached,
    })
}

/// Runs `work` on another thread, without the interpreter, while this one looks at Python's
/// signals every 50 ms: on one (Ctrl-C: KeyboardInterrupt) it asks the simulator's flights and
/// the planners' long searches to stop (`regroup_sim::request_stop`, `regroup_plan::
/// request_stop`: within half a second of flight, or 4,096 nodes of doa's and toa's search),
/// waits for `work` to return, withdraws the request and raises the signal's exception.
fn interruptible<T: Send>(py: Python<'_>, work: impl FnOnce() -> T + Send) -> PyResult<T> {
    let mut interrupt: Option<PyErr> = None;
    let done = py.detach(|| {
        std::thread::scope(|scope| {
            let (done, finished) = std::sync::mpsc::channel();
            scope.spawn(move || {
                // (The receiver outlives the scope's threads: a send cannot fail.)
                let _ = done.send(work());
            });
            loop {
                match finished.recv_timeout(std::time::Duration::from_millis(50)) {
                    Ok(result) => break Some(result),
                    // The work's thread panicked (the scope re-raises it).
                    Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break None,
                    Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                }
                if interrupt.is_none()
                    && let Err(e) = Python::attach(|py| py.check_signals())
                {
                    interrupt = Some(e);
                    regroup_sim::request_stop(true);
                    regroup_plan::request_stop(true);
                }
            }
        })
    });
    if let Some(e) = interrupt {
        regroup_sim::request_stop(false);
        regroup_plan::request_stop(false);
        return Err(e);
    }
    done.ok_or_else(|| value_error("the work's thread stopped without a result"))
}

/// The native module.
#[pymodule]
fn _regroup(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyPlan>()?;
    m.add_class::<PyFlight>()?;
    m.add_function(wrap_pyfunction!(scenario_from_text, m)?)?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(builtin_names, m)?)?;
    m.add_function(wrap_pyfunction!(generate, m)?)?;
    m.add_function(wrap_pyfunction!(random_trial, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(place, m)?)?;
    m.add_function(wrap_pyfunction!(assign, m)?)?;
    m.add_function(wrap_pyfunction!(linear_sum_assignment, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(set_cache_dir, m)?)?;
    m.add_function(wrap_pyfunction!(cache_dir, m)?)?;
    // As the CLI: min-energy's tables on disk, where REGROUP_CACHE_DIR or the user's cache
    // directory says (regroup_plan::table_cache).
    regroup_plan::table_cache::set_table_cache_dir(
        regroup_plan::table_cache::default_table_cache_dir(),
    );
    Ok(())
}
