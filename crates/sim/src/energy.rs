//! The energy of one drone's move, flown once with the model and kept as a table.
//!
//! In the simulator the drones do not interact, so a swarm's E (Eq. 12: rotor power above hover,
//! integrated until the swarm settles) is the sum of each drone's own E; and under the paper's
//! step reference a drone's E depends only on its own move: the model (Eqs. 4-7) does not depend
//! on where the drone is, only on the vector from its hover to its slot. So the E of any move can
//! be flown once and looked up. [`EnergyTable::fly`] flies a grid of moves with the nonlinear
//! model and the LQR-I, over the move's length L, its azimuth (its heading from body x, the
//! drones hovering at yaw 0) and its elevation (its angle above the horizontal), and
//! [`EnergyTable::energy`] interpolates.
//!
//! What the flights show, and the table is built on (`cargo run --release -p regroup-sim
//! --example energy_table` prints them):
//! - E grows like L^2 for short moves (the closed loop is linear near hover, and the first-order
//!   term of the power, proportional to the extra thrust, integrates to the change of vertical
//!   momentum, zero): 0.0252 J at 1 m, 0.1014 J at 2 m east. Past the tracking error's clamp
//!   ([`SimParams::max_tracking_error_m`], 12 m) a horizontal move cruises at constant speed,
//!   and since the model has no drag, the cruise costs nothing above hover: E levels off near 5 J
//!   east whatever the length. So ln E is interpolated linearly in ln L (exact for any power
//!   law, both regimes included), below the shortest length flown as L^2.
//! - E depends on the heading: 4.92 J east and 5.62 J north at 12 m (the rotor arms and the
//!   yaw moments make x and y differ), symmetric under a heading's reflection (a and -a) and
//!   reversal (a and 180 deg - a). So the azimuth is folded into [0, 90 deg].
//!
//! The table's error is not assumed: [`EnergyTable::fly`] also flies a second set of moves (the
//! middles of the cells, headings all round the circle) and keeps the largest relative
//! difference as [`EnergyTable::relative_error`].

use regroup_core::Point;

use crate::reference::ReferenceKind;
use crate::swarm::{SimError, SimParams, simulate};
use crate::trace::Leg;

/// Which moves an [`EnergyTable`] is flown for.
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyGrid {
    /// Move lengths, m, increasing, all above 0 ([`EnergyGrid::lengths_to`]).
    pub lengths: Vec<f64>,
    /// Azimuths, radians, increasing within [0, pi/2] (headings are folded into it). Default
    /// every 7.5 degrees (13).
    pub azimuths: Vec<f64>,
    /// Elevations, radians, increasing within [-pi/2, pi/2]: every 15 degrees (13) for
    /// [`EnergyGrid::full`], `[0.0]` alone for [`EnergyGrid::horizontal`].
    pub elevations: Vec<f64>,
}

impl EnergyGrid {
    /// Horizontal moves only, up to `longest` m, for the model of `params`.
    pub fn horizontal(params: &SimParams, longest: f64) -> Self {
        EnergyGrid {
            elevations: vec![0.0],
            ..EnergyGrid::full(params, longest)
        }
    }

    /// Moves in every direction up to `longest` m, for the model of `params`. Not fit for use:
    /// at 15 degrees between elevations its measured error was 88 %, at 5 degrees 85 % (under
    /// the step reference climbs of 12 m and more at 25 to 85 degrees saturate the rotors, and
    /// E jumps with the elevation; under the synchronized reference slow descents have E below
    /// 0, which ln E cannot hold: `cargo run --release -p regroup-sim --example
    /// energy_climbs`); the min-energy planner flies [`EnergyGrid::horizontal`] only.
    pub fn full(params: &SimParams, longest: f64) -> Self {
        EnergyGrid {
            lengths: EnergyGrid::lengths_to(longest, params.max_tracking_error_m),
            azimuths: (0..=12)
                .map(|k| f64::from(k) * 7.5_f64.to_radians())
                .collect(),
            elevations: (-6..=6).map(|k| f64::from(k * 15).to_radians()).collect(),
        }
    }

    /// Lengths from 5 cm, each [`LENGTH_RATIO`] times the last (1.05 between half and twice
    /// `clamp`, the tracking error's clamp, where E's growth breaks off), until `longest` m is
    /// covered (at least 48 m), with `clamp` a length of its own when it is finite.
    pub fn lengths_to(longest: f64, clamp: f64) -> Vec<f64> {
        let longest = longest.max(48.0);
        let near_clamp = |l: f64| clamp.is_finite() && l >= 0.5 * clamp && l < 2.0 * clamp;
        let mut lengths = vec![0.05];
        while lengths[lengths.len() - 1] < longest {
            let last = lengths[lengths.len() - 1];
            let ratio = if near_clamp(last) { 1.05 } else { LENGTH_RATIO };
            lengths.push(last * ratio);
        }
        if clamp.is_finite() && clamp > 0.05 && clamp < longest {
            let at = lengths.partition_point(|&l| l < clamp);
            if (lengths[at] - clamp).abs() > 1e-9 * clamp {
                lengths.insert(at, clamp);
            }
        }
        lengths
    }

    /// The grid without the lengths past the first that covers `longest` m (lengths_to flies
    /// at least 48 m; a synchronized table needs no move longer than the plan's longest, and
    /// long moves in a short duration are fast ones the model need not be asked to fly).
    pub fn up_to(mut self, longest: f64) -> Self {
        let keep = self.lengths.partition_point(|&l| l < longest) + 1;
        self.lengths.truncate(keep.max(2));
        self
    }

    /// Whether it holds horizontal moves only.
    pub fn is_horizontal(&self) -> bool {
        self.elevations.len() == 1 && self.elevations[0] == 0.0
    }
}

/// The ratio of one length of [`EnergyGrid::lengths_to`] to the one before.
pub const LENGTH_RATIO: f64 = 1.15;

/// E of one drone's move by its length, azimuth and elevation, flown with the model.
#[derive(Debug, Clone, PartialEq)]
pub struct EnergyTable {
    params: SimParams,
    grid: EnergyGrid,
    /// ln E at each (length, azimuth, elevation), by length, then azimuth, then elevation.
    log_energy: Vec<f64>,
    ln_lengths: Vec<f64>,
    relative_error: f64,
    worst_move: Point,
    /// The synchronized reference's duration every move was flown with, s (`None`: the step).
    duration_s: Option<f64>,
}

/// The least E a table holds, J: below it (slow, short moves under the synchronized reference)
/// E is rounding.
const E_FLOOR_J: f64 = 1e-15;

/// Moves flown side by side in one simulation start this far apart, m: they never interact (the
/// model has no interaction); the spacing only keeps them apart in the trace.
const SPACING: f64 = 10_000.0;

impl EnergyTable {
    /// Flies every move of `grid` with `params` under the step reference (E then depends on the
    /// move alone), and the validation moves, to build the table and measure its error. The
    /// time limit is raised so that the longest move settles (600 s, plus 1 s per metre).
    pub fn fly(params: &SimParams, grid: EnergyGrid) -> Result<EnergyTable, SimError> {
        EnergyTable::fly_timed(params, grid, None)
    }

    /// As [`EnergyTable::fly`], but every move flown with the synchronized reference's
    /// minimum-jerk profile over `duration_s` seconds, whatever its length: the E of a move in a
    /// swarm whose common duration is `duration_s` (set by the plan's longest move).
    pub fn fly_synchronized(
        params: &SimParams,
        grid: EnergyGrid,
        duration_s: f64,
    ) -> Result<EnergyTable, SimError> {
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(SimError::InvalidParameter {
                parameter: "energy table duration",
                reason: format!("must be a positive number of seconds, not {duration_s}"),
            });
        }
        EnergyTable::fly_timed(params, grid, Some(duration_s))
    }

    fn fly_timed(
        params: &SimParams,
        grid: EnergyGrid,
        duration_s: Option<f64>,
    ) -> Result<EnergyTable, SimError> {
        check_grid(&grid)?;
        let params = flight_params(params, grid.lengths[grid.lengths.len() - 1], duration_s);
        let mut knots = Vec::new();
        for &l in &grid.lengths {
            for &a in &grid.azimuths {
                for &e in &grid.elevations {
                    knots.push(Move {
                        length: l,
                        azimuth: a,
                        elevation: e,
                    });
                }
            }
        }
        let flown = fly_moves(&params, &displacements(&knots), duration_s, Until::End)?;
        let mut log_energy = Vec::with_capacity(flown.len());
        for (m, &e) in knots.iter().zip(&flown) {
            // A slow, short move's E is a few picojoules and its rounding may leave it a hair
            // below 0: floored (ln E needs E > 0); a clearly negative E is an error.
            let e = if e.is_finite() && e > -1e-9 {
                e.max(E_FLOOR_J)
            } else {
                e
            };
            if !(e > 0.0 && e.is_finite()) {
                return Err(SimError::InvalidParameter {
                    parameter: "energy grid",
                    reason: format!(
                        "the model's E of a move of {} m (azimuth {:.1} deg, elevation {:.1} \
                         deg) is {e} J, not above 0: the table interpolates ln E",
                        m.length,
                        m.azimuth.to_degrees(),
                        m.elevation.to_degrees()
                    ),
                });
            }
            log_energy.push(e.ln());
        }
        let ln_lengths = grid.lengths.iter().map(|l| l.ln()).collect();
        let mut table = EnergyTable {
            params,
            grid,
            log_energy,
            ln_lengths,
            relative_error: 0.0,
            worst_move: Point::zeros(),
            duration_s,
        };
        let validation = table.validation_moves();
        let flown = fly_moves(
            &table.params,
            &displacements(&validation),
            duration_s,
            Until::End,
        )?;
        for (m, &e) in validation.iter().zip(&flown) {
            let e = e.max(E_FLOOR_J);
            let error = (table.energy(m.displacement()) - e).abs() / e;
            if error > table.relative_error {
                table.relative_error = error;
                table.worst_move = m.displacement();
            }
        }
        Ok(table)
    }

    /// ln E of each of the grid's moves, J, by length, then azimuth, then elevation: what
    /// [`EnergyTable::from_flown`] takes back (a table kept on disk).
    pub fn log_energies(&self) -> &[f64] {
        &self.log_energy
    }

    /// The table [`EnergyTable::fly`] (`duration_s` `None`) or [`EnergyTable::fly_synchronized`]
    /// flew for `params` and `grid`, rebuilt from what it measured: its
    /// [`EnergyTable::log_energies`], [`EnergyTable::relative_error`] and
    /// [`EnergyTable::worst_move`]. Nothing is flown: the caller vouches that these came from
    /// that flight (the min-energy planner's disk cache keys them by the model). The values are
    /// checked for shape and finiteness only.
    pub fn from_flown(
        params: &SimParams,
        grid: EnergyGrid,
        duration_s: Option<f64>,
        log_energy: Vec<f64>,
        relative_error: f64,
        worst_move: Point,
    ) -> Result<EnergyTable, SimError> {
        check_grid(&grid)?;
        let knots = grid.lengths.len() * grid.azimuths.len() * grid.elevations.len();
        if log_energy.len() != knots || !log_energy.iter().all(|e| e.is_finite()) {
            return Err(SimError::InvalidParameter {
                parameter: "energy table",
                reason: format!(
                    "needs {knots} finite values of ln E for its grid, not {} ({} finite)",
                    log_energy.len(),
                    log_energy.iter().filter(|e| e.is_finite()).count()
                ),
            });
        }
        let finite_move = worst_move.iter().all(|v| v.is_finite());
        if !(relative_error.is_finite() && relative_error >= 0.0 && finite_move) {
            return Err(SimError::InvalidParameter {
                parameter: "energy table",
                reason: format!(
                    "its error ({relative_error}) and worst move ({worst_move:?}) must be finite"
                ),
            });
        }
        let params = flight_params(params, grid.lengths[grid.lengths.len() - 1], duration_s);
        let ln_lengths = grid.lengths.iter().map(|l| l.ln()).collect();
        Ok(EnergyTable {
            params,
            grid,
            log_energy,
            ln_lengths,
            relative_error,
            worst_move,
            duration_s,
        })
    }

    /// The simulation parameters the table was flown with (the step reference).
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The synchronized reference's duration its moves were flown with, s; `None` for the
    /// step reference ([`EnergyTable::fly`]).
    pub fn duration_s(&self) -> Option<f64> {
        self.duration_s
    }

    /// The moves it was flown for.
    pub fn grid(&self) -> &EnergyGrid {
        &self.grid
    }

    /// The longest move flown, m. Longer moves are extrapolated (ln E straight in ln L, as over
    /// the last two lengths) and are not covered by [`EnergyTable::relative_error`].
    pub fn longest(&self) -> f64 {
        self.grid.lengths[self.grid.lengths.len() - 1]
    }

    /// The largest relative difference between the table and the model over the validation
    /// moves (the middle of every cell in length and elevation, at headings all round the
    /// circle): on them, [`EnergyTable::energy`] is within this fraction of the E flown.
    pub fn relative_error(&self) -> f64 {
        self.relative_error
    }

    /// The validation move of the largest relative error, m.
    pub fn worst_move(&self) -> Point {
        self.worst_move
    }

    /// E, joules, of the move `displacement` (from the drone's hover to its slot), from the
    /// table; NaN for a displacement that is not finite. A horizontal-only table ([`EnergyGrid::horizontal`]) answers every move as if it
    /// were horizontal.
    pub fn energy(&self, displacement: Point) -> f64 {
        if !displacement.iter().all(|v| v.is_finite()) {
            return f64::NAN;
        }
        let length = displacement.norm();
        if length == 0.0 {
            return 0.0;
        }
        // Fold the heading: E(a) = E(-a) = E(pi - a).
        let mut azimuth = displacement.y.atan2(displacement.x).abs();
        if azimuth > std::f64::consts::FRAC_PI_2 {
            azimuth = std::f64::consts::PI - azimuth;
        }
        let elevation = (displacement.z / length).clamp(-1.0, 1.0).asin();
        self.energy_at(length, azimuth, elevation)
    }

    /// E, joules, of a move of `length` m at `azimuth` (in [0, pi/2]) and `elevation` rad.
    fn energy_at(&self, length: f64, azimuth: f64, elevation: f64) -> f64 {
        let ln_l = length.ln();
        let knots = &self.ln_lengths;
        let (i, t) = segment(knots, ln_l);
        let a = bracket(&self.grid.azimuths, azimuth);
        let e = bracket(&self.grid.elevations, elevation);
        let lo = self.log_energy_at(i, a, e);
        if knots.len() == 1 {
            // One length: E scales as L^2 from it.
            return (lo + 2.0 * (ln_l - knots[0])).exp();
        }
        let hi = self.log_energy_at(i + 1, a, e);
        if ln_l < knots[0] {
            // Shorter than any move flown: E scales as L^2 (the linear regime).
            return (lo + 2.0 * (ln_l - knots[0])).exp();
        }
        (lo + (hi - lo) * t).exp()
    }

    /// ln E at length knot `i`, interpolated in azimuth and elevation.
    fn log_energy_at(&self, i: usize, (a, ta): (usize, f64), (e, te): (usize, f64)) -> f64 {
        let (na, ne) = (self.grid.azimuths.len(), self.grid.elevations.len());
        let at = |a: usize, e: usize| self.log_energy[(i * na + a) * ne + e];
        let along = |a: usize| {
            if te > 0.0 {
                at(a, e) * (1.0 - te) + at(a, e + 1) * te
            } else {
                at(a, e)
            }
        };
        if ta > 0.0 {
            along(a) * (1.0 - ta) + along(a + 1) * ta
        } else {
            along(a)
        }
    }

    /// The moves that measure the table's error: each length cell's middle (geometric) and
    /// half the shortest length, each elevation cell's middle and each elevation knot, at
    /// headings that step round the whole circle by an irrational angle.
    fn validation_moves(&self) -> Vec<Move> {
        let lengths = &self.grid.lengths;
        let mut mid_lengths: Vec<f64> = lengths.windows(2).map(|w| (w[0] * w[1]).sqrt()).collect();
        mid_lengths.push(0.5 * lengths[0]);
        let elevations = &self.grid.elevations;
        let mut mid_elevations: Vec<f64> =
            elevations.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
        mid_elevations.extend(elevations.iter().copied());
        let mut moves = Vec::new();
        for &length in &mid_lengths {
            for &elevation in &mid_elevations {
                for _ in 0..if elevations.len() == 1 { 12 } else { 2 } {
                    // The golden angle: no two headings alike, spread round the circle.
                    let azimuth = (moves.len() as f64 * 2.399_963_229_728_653)
                        % std::f64::consts::TAU
                        - std::f64::consts::PI;
                    moves.push(Move {
                        length,
                        azimuth,
                        elevation,
                    });
                }
            }
        }
        moves
    }
}

/// One move to fly: its length (m), heading and elevation (rad).
#[derive(Debug, Clone, Copy)]
struct Move {
    length: f64,
    azimuth: f64,
    elevation: f64,
}

impl Move {
    fn displacement(&self) -> Point {
        Point::new(
            self.azimuth.cos() * self.elevation.cos(),
            self.azimuth.sin() * self.elevation.cos(),
            self.elevation.sin(),
        ) * self.length
    }
}

/// The knot segment `[i, i + 1]` that holds `x` and the fraction of the way along it, for the
/// increasing `knots` (at least two): below the first, the first segment with fraction 0;
/// beyond the last, the last segment with the fraction past 1 (linear extrapolation).
fn segment(knots: &[f64], x: f64) -> (usize, f64) {
    if knots.len() == 1 {
        return (0, 0.0);
    }
    let i = knots
        .partition_point(|&k| k <= x)
        .saturating_sub(1)
        .min(knots.len() - 2);
    let t = ((x - knots[i]) / (knots[i + 1] - knots[i])).max(0.0);
    (i, t)
}

/// The knot at or below `x` and the fraction of the way to the next, in [0, 1), for the
/// increasing `knots`; `x` outside them is clamped to the nearest end.
fn bracket(knots: &[f64], x: f64) -> (usize, f64) {
    let last = knots.len() - 1;
    if x <= knots[0] {
        return (0, 0.0);
    }
    if x >= knots[last] {
        return (last, 0.0);
    }
    let i = knots.partition_point(|&k| k <= x) - 1;
    (i, (x - knots[i]) / (knots[i + 1] - knots[i]))
}

fn check_grid(grid: &EnergyGrid) -> Result<(), SimError> {
    let increasing = |v: &[f64]| !v.is_empty() && v.windows(2).all(|w| w[0] < w[1]);
    if !increasing(&grid.lengths) || !grid.lengths.iter().all(|l| l.is_finite() && *l > 0.0) {
        return Err(SimError::InvalidParameter {
            parameter: "energy grid lengths",
            reason: "must be finite, above 0 and increasing".into(),
        });
    }
    let half_pi = std::f64::consts::FRAC_PI_2 + 1e-12;
    if !increasing(&grid.azimuths) || !grid.azimuths.iter().all(|a| (0.0..=half_pi).contains(a)) {
        return Err(SimError::InvalidParameter {
            parameter: "energy grid azimuths",
            reason: "must be increasing, within 0 to pi/2 radians".into(),
        });
    }
    if !increasing(&grid.elevations) || !grid.elevations.iter().all(|e| e.abs() <= half_pi) {
        return Err(SimError::InvalidParameter {
            parameter: "energy grid elevations",
            reason: "must be increasing, within -pi/2 to pi/2 radians".into(),
        });
    }
    Ok(())
}

/// E of each move, flown side by side in one simulation until every one has settled. One
/// flight for all: a short move's E is only complete once its integrators have converged, long
/// after the move itself has settled (flown in bands by length, each band stopping when its own
/// moves settle, the short ones came out 13 % low).
/// The simulation moves are flown with to measure their E: the step reference (a synchronized
/// duration is set per batch by `fly_moves`), a tenth of a second between samples (only the
/// energy is kept; nor the rotors' samples), and a time limit the longest move (`longest` m)
/// settles within (600 s, plus 1 s per metre, plus the duration).
fn flight_params(params: &SimParams, longest: f64, duration_s: Option<f64>) -> SimParams {
    SimParams {
        reference: ReferenceKind::Step,
        sample_rate_hz: 10.0,
        record_rotors: false,
        time_limit_s: params
            .time_limit_s
            .max(600.0 + longest + duration_s.unwrap_or(0.0)),
        ..*params
    }
}

fn displacements(moves: &[Move]) -> Vec<Point> {
    moves.iter().map(Move::displacement).collect()
}

/// Moves flown in one simulation by [`fly_displacements`] at most: each simulation runs (and
/// holds every drone's samples) until its slowest move settles, and a move that saturates the
/// rotors can wander for minutes before it settles or diverges. Measured on 32,239 moves of a
/// 200-slot sphere (2 cores): 1,024 a simulation took 62.8 s and 736 MB, 256 30.6 s and 33 MB,
/// 64 27.8 s and 14 MB.
pub const FLOWN_PER_SIMULATION: usize = 64;

/// The model's own E of each move, J (`displacements[k]`: from hover to hover, m), with no table:
/// each flown from hover with the nonlinear model and the LQR-I of `params` under the step
/// reference, or, with `duration_s`, over that common duration under the synchronized one (its
/// E can then be below 0: a slow descent gives back some of its height). Moves are flown side
/// by side, [`FLOWN_PER_SIMULATION`] at a time, and each move's E is taken at the sample from
/// which it stays settled (within the settling distance and speed of its slot), so that it does
/// not depend on the moves flown beside it. A move the model cannot fly (it diverges) gets an E
/// of infinity. (A swarm's E runs on until its slowest drone
/// settles: a few tenths of a per cent more, measured in BENCHMARKS.md.)
pub fn fly_displacements(
    params: &SimParams,
    displacements: &[Point],
    duration_s: Option<f64>,
) -> Result<Vec<f64>, SimError> {
    if let Some(d) = duration_s
        && !(d.is_finite() && d > 0.0)
    {
        return Err(SimError::InvalidParameter {
            parameter: "flown moves' duration",
            reason: format!("must be a positive number of seconds, not {d}"),
        });
    }
    if let Some(bad) = displacements
        .iter()
        .find(|d| !d.iter().all(|v| v.is_finite()))
    {
        return Err(SimError::InvalidParameter {
            parameter: "flown moves",
            reason: format!("a move is not a finite vector: {bad:?}"),
        });
    }
    let longest = displacements.iter().map(|d| d.norm()).fold(0.0, f64::max);
    let params = flight_params(params, longest, duration_s);
    let mut energy = Vec::with_capacity(displacements.len());
    for batch in displacements.chunks(FLOWN_PER_SIMULATION) {
        // A batch whose moves are all 0 has nothing to fly (and no duration to set).
        if batch.iter().all(|d| d.norm() == 0.0) {
            energy.extend(std::iter::repeat_n(0.0, batch.len()));
            continue;
        }
        // A move the model cannot fly (it diverges: a steep climb's step asks for more than
        // the rotors give) costs nothing finite: it is taken out, given an E of infinity, and
        // the others flown again (each move's E is its own, whatever is flown beside it).
        let mut flyable: Vec<usize> = (0..batch.len()).collect();
        let mut batch_energy = vec![f64::INFINITY; batch.len()];
        loop {
            let moves: Vec<Point> = flyable.iter().map(|&k| batch[k]).collect();
            match fly_moves(&params, &moves, duration_s, Until::OwnSettling) {
                Ok(flown) => {
                    for (&k, e) in flyable.iter().zip(flown) {
                        batch_energy[k] = e;
                    }
                    break;
                }
                Err(SimError::Diverged { drone, .. }) if (1..=moves.len()).contains(&drone) => {
                    flyable.remove(drone - 1);
                    if flyable.is_empty() {
                        break;
                    }
                }
                Err(e) => return Err(e),
            }
        }
        energy.extend(batch_energy);
    }
    Ok(energy)
}

/// Until when a flown move's E is integrated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Until {
    /// The end of the simulation (the slowest move of the batch settled): the tables'.
    End,
    /// The sample from which the drone stays settled (within the settling distance and speed
    /// of its slot): the same whatever else is flown beside it.
    OwnSettling,
}

fn fly_moves(
    params: &SimParams,
    moves: &[Point],
    duration_s: Option<f64>,
    until: Until,
) -> Result<Vec<f64>, SimError> {
    // A synchronized reference's duration is set by the longest move flown with it
    // (`Timing::new`): the peak speed that makes it `duration_s` for this batch.
    let params = &match duration_s {
        None => *params,
        Some(duration) => SimParams {
            reference: ReferenceKind::Synchronized {
                max_speed: crate::reference::MIN_JERK_PEAK_RATE
                    * moves.iter().map(|m| m.norm()).fold(0.0, f64::max)
                    / duration,
            },
            ..*params
        },
    };
    let side = (moves.len() as f64).sqrt().ceil() as usize;
    let legs: Vec<Leg> = moves
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let from = Point::new(
                SPACING * (k % side) as f64,
                SPACING * (k / side) as f64,
                SPACING,
            );
            Leg {
                drone: k,
                slot: k,
                from,
                to: from + m,
            }
        })
        .collect();
    let trace = simulate(&legs, params)?;
    if !trace.settled {
        return Err(SimError::InvalidParameter {
            parameter: "energy table",
            reason: format!(
                "a move of the energy table did not settle within {} s (the table covers moves \
                 up to {:.0} m: as far as the survivors and slots are spread)",
                params.time_limit_s,
                moves.iter().map(|m| m.norm()).fold(0.0, f64::max)
            ),
        });
    }
    Ok(trace
        .drones
        .iter()
        .map(|d| {
            let at = match until {
                Until::End => d.energy.len().saturating_sub(1),
                Until::OwnSettling => {
                    let settled = |k: usize| {
                        (d.position[k] - d.target).norm() <= params.settle_distance_m
                            && d.velocity[k].norm() <= params.settle_speed_m_s
                    };
                    let samples = d.energy.len();
                    (0..samples)
                        .rposition(|k| !settled(k))
                        .map_or(0, |k| (k + 1).min(samples.saturating_sub(1)))
                }
            };
            d.energy.get(at).copied().unwrap_or(0.0)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synchronized table at duration T against a swarm flown as the simulator flies plans:
    /// three moves whose longest (10 m) sets T = 1.875 x 10 m / 1 m/s; each drone's E is the
    /// table's at T within its error (and a margin for when the swarm settles).
    #[test]
    fn a_synchronized_table_gives_each_drone_of_a_swarm_its_energy() {
        let params = SimParams {
            reference: ReferenceKind::Synchronized { max_speed: 1.0 },
            ..SimParams::default()
        };
        let duration = crate::reference::MIN_JERK_PEAK_RATE * 10.0;
        let grid = EnergyGrid::horizontal(&params, 10.0).up_to(10.0);
        assert!(grid.lengths[grid.lengths.len() - 1] >= 10.0);
        assert!(grid.lengths[grid.lengths.len() - 2] < 10.0);
        let table = EnergyTable::fly_synchronized(&params, grid, duration).unwrap();
        assert_eq!(table.duration_s(), Some(duration));
        assert!(table.relative_error() < 0.05, "{}", table.relative_error());
        let moves = [
            Point::new(10.0, 0.0, 0.0),
            Point::new(3.0 * 0.766, 3.0 * 0.643, 0.0),
            Point::new(-6.0 * 0.174, 6.0 * 0.985, 0.0),
        ];
        let legs: Vec<Leg> = moves
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let from = Point::new(100.0 * k as f64, 0.0, 10.0);
                Leg {
                    drone: k,
                    slot: k,
                    from,
                    to: from + m,
                }
            })
            .collect();
        let trace = simulate(&legs, &params).unwrap();
        for (k, m) in moves.iter().enumerate() {
            let flown = *trace.drones[k].energy.last().unwrap();
            let tabled = table.energy(*m);
            assert!(
                (tabled - flown).abs() <= (table.relative_error() + 0.01) * flown,
                "move {k}: table {tabled} J, flown {flown} J"
            );
        }
        // The same moves under the step reference cost more: the synchronized profile is gentle.
        let step =
            EnergyTable::fly(&SimParams::default(), EnergyGrid::horizontal(&params, 10.0)).unwrap();
        assert!(step.energy(moves[0]) > 2.0 * table.energy(moves[0]));
    }

    /// Independent of the table's own validation: horizontal moves at random lengths and
    /// headings, flown one by one with `simulate` at the default parameters (100 samples per
    /// second, not the table's 10), agree with the table within its stated error (and a margin
    /// for the E the default flight's earlier settling leaves out).
    #[test]
    fn the_table_agrees_with_moves_flown_on_their_own() {
        let params = SimParams::default();
        let table = EnergyTable::fly(&params, EnergyGrid::horizontal(&params, 48.0)).unwrap();
        assert!(table.relative_error() < 0.02, "{}", table.relative_error());
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(15);
        let mut uniform = || rng.random_range(0.0..1.0);
        for k in 0..40 {
            let length = 0.2 * (40.0_f64 / 0.2).powf(uniform());
            let azimuth = std::f64::consts::TAU * uniform();
            let elevation = 0.0;
            let m = Move {
                length,
                azimuth,
                elevation,
            };
            let from = Point::new(0.0, 0.0, 50.0);
            let leg = Leg {
                drone: 0,
                slot: 0,
                from,
                to: from + m.displacement(),
            };
            let trace = simulate(&[leg], &params).unwrap();
            let flown = trace.drones[0].energy.last().copied().unwrap();
            let looked_up = table.energy(m.displacement());
            assert!(
                (looked_up - flown).abs() <= (table.relative_error() + 0.01) * flown,
                "move {k}: {length} m, azimuth {azimuth}: table {looked_up} J, flown {flown} J"
            );
        }
    }

    /// Closed forms of the interpolation: at a knot the flown value; below the shortest
    /// length, L^2 scaling; a heading and its reflections give the same E.
    #[test]
    fn knots_scaling_and_symmetry() {
        let params = SimParams::default();
        let grid = EnergyGrid {
            lengths: vec![0.5, 1.0, 2.0],
            azimuths: vec![0.0, std::f64::consts::FRAC_PI_2],
            elevations: vec![0.0],
        };
        let table = EnergyTable::fly(&params, grid).unwrap();
        let east = |l: f64| table.energy(Point::new(l, 0.0, 0.0));
        let flown = |to: Point| {
            let leg = Leg {
                drone: 0,
                slot: 0,
                from: Point::new(0.0, 0.0, 10.0),
                to: Point::new(0.0, 0.0, 10.0) + to,
            };
            let p = SimParams {
                sample_rate_hz: 10.0,
                ..params
            };
            *simulate(&[leg], &p).unwrap().drones[0]
                .energy
                .last()
                .unwrap()
        };
        let one = flown(Point::new(1.0, 0.0, 0.0));
        // The same move but for the tail: the table's flight ends when its slowest move has
        // settled, this one's when the 1 m move has, and a settled drone's E still changes a
        // little (here 0.3 %) while its integrators finish converging.
        assert!(
            (east(1.0) - one).abs() <= 1e-2 * one,
            "{} vs {one}",
            east(1.0)
        );
        assert!((east(0.25) - east(0.5) / 4.0).abs() <= 1e-12);
        assert!((east(0.0)).abs() <= 0.0);
        let north = table.energy(Point::new(0.0, 1.0, 0.0));
        assert!((north - flown(Point::new(0.0, 1.0, 0.0))).abs() <= 1e-2 * north);
        assert!(
            north > 1.05 * east(1.0),
            "north {north} J, east {} J",
            east(1.0)
        );
        for (x, y) in [(1.0, 0.7), (-1.0, 0.7), (1.0, -0.7), (-1.0, -0.7)] {
            let e = table.energy(Point::new(x, y, 0.0));
            assert!((e - table.energy(Point::new(1.0, 0.7, 0.0))).abs() <= 1e-12);
        }
    }

    #[test]
    fn bad_grids_are_refused() {
        let params = SimParams::default();
        let bad = EnergyGrid {
            lengths: vec![1.0, 0.5],
            ..EnergyGrid::horizontal(&params, 48.0)
        };
        let err = EnergyTable::fly(&params, bad).unwrap_err();
        assert!(err.to_string().contains("lengths"), "{err}");
        let bad = EnergyGrid {
            azimuths: vec![0.0, 2.0],
            ..EnergyGrid::horizontal(&params, 48.0)
        };
        assert!(EnergyTable::fly(&params, bad).is_err());
    }
}
