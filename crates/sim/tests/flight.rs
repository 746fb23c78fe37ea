//! Flights through the nonlinear model with the LQR-I, against closed-form and published values.

//! The simulator takes legs, not plans (it knows no planner): the flights that start from a
//! plan are in `crates/mission/tests/flight.rs`.

use regroup_core::Point;
use regroup_sim::{Leg, SimParams, simulate};

mod common;
use common::{displaced_grid, move_east};

/// Drone 2 of two slots 2 sqrt 2 m apart on the diagonal steps from (2, 2) to slot 1 at (0, 0)
/// (the case where drone 1 failed), at the default altitude of 10 m.
fn diagonal_step() -> Leg {
    Leg {
        drone: 1,
        slot: 0,
        from: Point::new(2.0, 2.0, 10.0),
        to: Point::new(0.0, 0.0, 10.0),
    }
}

fn path_length(points: &[regroup_core::Point]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

#[test]
fn hover_is_an_equilibrium_for_60_seconds() {
    let scenario = regroup_core::load("paper-s1-c1").unwrap();
    // Legs in which nobody moves: drones 1 to 4 of swarm 1 hover on their own slots.
    let legs: Vec<Leg> = scenario.formation().slots()[..4]
        .iter()
        .enumerate()
        .map(|(k, &p)| Leg {
            drone: k,
            slot: k,
            from: p,
            to: p,
        })
        .collect();
    let params = SimParams {
        time_limit_s: 60.0,
        settle_distance_m: -1.0, // never settled: fly the whole minute
        ..SimParams::default()
    };
    let trace = simulate(&legs, &params).unwrap();
    assert_eq!(trace.drones.len(), 4);
    assert!((trace.end_time() - 60.0).abs() < 1e-9);
    for d in &trace.drones {
        let worst = d
            .position
            .iter()
            .map(|p| (p - d.start).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "drone {} drifted {worst:e} m", d.drone + 1);
    }
}

#[test]
fn diagonal_step_matches_the_paper_reading() {
    let leg = diagonal_step();
    assert!(((leg.to - leg.from).norm() - 8.0_f64.sqrt()).abs() < 1e-12);
    let trace = simulate(&[leg], &SimParams::default()).unwrap();
    let d = &trace.drones[0];
    let ke = d
        .velocity
        .iter()
        .map(|v| 0.5 * trace.mass * v.norm_squared())
        .fold(0.0, f64::max);
    let length = path_length(&d.position);
    assert!((ke - 0.4427).abs() <= 0.01 * 0.4427, "KE {ke} J");
    assert!((length - 2.832).abs() <= 0.005 * 2.832, "path {length} m");
    let settle = trace.settle_time_s.expect("settles");
    assert!(settle < 10.0, "settled at {settle} s");
    // No overshoot past the target along the direction of travel.
    let direction = (d.target - d.start).normalize();
    let beyond = d
        .position
        .iter()
        .map(|p| (p - d.target).dot(&direction))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(beyond < 0.01, "overshoot {beyond} m");
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let legs = displaced_grid(37);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| simulate(&legs, &SimParams::default()).unwrap())
    };
    assert_eq!(run(1), run(2));
}

/// Without the rotors' samples a flight is the same flight: the same positions, velocities,
/// energies and settling (equal samples), under either reference; only thrusts and power are empty.
#[test]
fn a_flight_without_rotor_samples_is_the_same_flight() {
    let legs = displaced_grid(13);
    for reference in [
        regroup_sim::ReferenceKind::Step,
        regroup_sim::ReferenceKind::Synchronized { max_speed: 1.5 },
    ] {
        let params = SimParams {
            reference,
            ..SimParams::default()
        };
        let whole = simulate(&legs, &params).unwrap();
        let lean = simulate(
            &legs,
            &SimParams {
                record_rotors: false,
                ..params
            },
        )
        .unwrap();
        assert!(
            whole
                .drones
                .iter()
                .all(|d| d.power.len() == d.position.len())
        );
        assert!(
            lean.drones
                .iter()
                .all(|d| d.thrusts.is_empty() && d.power.is_empty())
        );
        let mut stripped = whole.clone();
        for d in &mut stripped.drones {
            d.thrusts.clear();
            d.power.clear();
        }
        assert_eq!(lean, stripped, "{reference:?}");
    }
}

/// A flight stepped in pieces (run to 0.37 s, to 1.2 s, then until settled) is the flight flown
/// in one go, sample for sample: chunking and stepping do not change the physics.
#[test]
fn a_stepped_flight_is_the_flight_flown_at_once() {
    use regroup_sim::{Controller, Flight, FlightStatus, Timing};
    let legs = displaced_grid(11);
    let params = SimParams::default();
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let whole = simulate(&legs, &params).unwrap();
    let timing = Timing::for_legs(params.reference, &legs);
    let mut flight = Flight::new(legs, timing, &params, &controller).unwrap();
    assert_eq!(
        flight.run_until(0.37, &|_| {}).unwrap(),
        FlightStatus::Reached
    );
    assert!((flight.time_s() - 0.37).abs() < 1e-9);
    assert_eq!(
        flight.run_until(1.2, &|_| {}).unwrap(),
        FlightStatus::Reached
    );
    let settled = flight.run_until_settled(&|_| {}).unwrap();
    assert_eq!(settled, FlightStatus::Settled(whole.settle_time_s.unwrap()));
    // The time flown is the last sample kept, not the end of the chunk flown past it.
    assert!((flight.time_s() - whole.end_time()).abs() < 1e-12);
    assert_eq!(flight.finish(), whole);
}

/// Removing a drone ends its trace at that sample; retargeting the rest starts a new phase
/// from where they are, and a drone that is not flying cannot be removed.
#[test]
fn remove_and_retarget_start_a_new_phase() {
    use regroup_sim::{Controller, Flight, SimError, Timing};
    let legs = displaced_grid(4);
    let params = SimParams::default();
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let timing = Timing::for_legs(params.reference, &legs);
    let mut flight = Flight::new(legs.clone(), timing, &params, &controller).unwrap();
    flight.run_until(1.0, &|_| {}).unwrap();
    flight.remove(&[2]).unwrap();
    assert!(matches!(
        flight.remove(&[2]),
        Err(SimError::NotFlying { drone: 3 })
    ));
    let now = flight.snapshot();
    assert_eq!(now.iter().map(|d| d.drone).collect::<Vec<_>>(), [0, 1, 3]);
    // Everyone left to slot 1's neighbour of its own: drone 4 to slot 3 (the failed drone's).
    let new_legs: Vec<Leg> = now
        .iter()
        .map(|d| {
            let slot = if d.drone == 3 { 2 } else { d.drone };
            Leg {
                drone: d.drone,
                slot,
                from: d.position,
                to: legs[slot].to,
            }
        })
        .collect();
    // Too few legs is refused.
    assert!(matches!(
        flight.retarget(new_legs[..2].to_vec(), timing),
        Err(SimError::InvalidParameter {
            parameter: "legs",
            ..
        })
    ));
    // A synchronized timing with no speed is refused, not flown.
    let stalled = Timing::new(
        regroup_sim::ReferenceKind::Synchronized { max_speed: 0.0 },
        1.0,
    );
    assert!(matches!(
        flight.retarget(new_legs.clone(), stalled),
        Err(SimError::InvalidParameter {
            parameter: "max_speed",
            ..
        })
    ));
    flight.retarget(new_legs, timing).unwrap();
    flight.run_until_settled(&|_| {}).unwrap();
    let trace = flight.finish();
    assert_eq!(trace.phases.len(), 2);
    assert_eq!(trace.phases[1].failed, vec![2]);
    assert!((trace.phases[1].start_s - 1.0).abs() < 1e-9);
    let gone = &trace.drones[2];
    assert_eq!(gone.position.len(), 101, "0 to 1 s at 100 Hz");
    let moved = &trace.drones[3];
    assert_eq!(moved.slot, 2);
    assert!((moved.position.last().unwrap() - legs[2].to).norm() <= 0.01);
    assert!(trace.settled);
}

/// Issue 14: the default `simulate` diverged once a drone had to move about 25 m (`drone 2
/// diverged at t = 8.37 s`); the LQR-I is linear about hover and a long step asked it for tilts
/// and thrusts no quadcopter has. With the tracking error clamped and the rotors limited, single
/// moves of 1 m to 1 km settle with both references, fly close to their planned length, and keep
/// every rotor within [0, T_max].
#[test]
fn moves_of_any_length_settle_with_both_references() {
    use regroup_sim::ReferenceKind;
    for length in [1.0, 10.0, 25.0, 100.0, 1000.0] {
        for reference in [ReferenceKind::Step, ReferenceKind::synchronized()] {
            let params = SimParams {
                reference,
                time_limit_s: 3000.0,
                sample_rate_hz: 10.0,
                ..SimParams::default()
            };
            let leg = move_east(length);
            let what = format!("{length} m, {}", reference.name());
            let trace = simulate(&[leg], &params).unwrap_or_else(|e| panic!("{what}: {e}"));
            assert!(trace.settled, "{what}: not settled");
            let d = &trace.drones[0];
            assert!(
                (d.position.last().unwrap() - leg.to).norm() <= 0.01,
                "{what}"
            );
            let flown = path_length(&d.position);
            assert!(flown <= 1.02 * length, "{what}: flew {flown} m");
            let top = params.quad.max_rotor_thrust();
            assert!(
                d.thrusts
                    .iter()
                    .flatten()
                    .all(|&t| (0.0..=top).contains(&t)),
                "{what}: a rotor left [0, {top}] N"
            );
        }
    }
}

/// With little thrust to spare (thrust-to-weight 1.2: 34 degrees of tilt at most while holding
/// altitude) the limits act on a 25 m step: the mixer keeps the attitude and gives up collective
/// thrust, the integrators hold while a rotor saturates, and the drone still arrives.
#[test]
fn a_drone_with_little_spare_thrust_still_flies_a_long_step() {
    let params = SimParams {
        quad: regroup_sim::QuadParams {
            thrust_to_weight: 1.2,
            ..regroup_sim::QuadParams::default()
        },
        sample_rate_hz: 10.0,
        ..SimParams::default()
    };
    let leg = move_east(25.0);
    let trace = simulate(&[leg], &params).unwrap();
    assert!(trace.settled);
    let d = &trace.drones[0];
    let top = params.quad.max_rotor_thrust();
    let saturated = d
        .thrusts
        .iter()
        .flatten()
        .filter(|&&t| t >= top - 1e-9)
        .count();
    assert!(saturated > 0, "the premise: the limit acts");
    assert!(
        d.thrusts
            .iter()
            .flatten()
            .all(|&t| (0.0..=top + 1e-9).contains(&t))
    );
    assert!(
        d.position.iter().all(|p| p.z > 8.0),
        "lost more than 2 m of altitude"
    );
}

/// A drone whose rotors cannot lift it cannot fly any move: refused before anything is flown.
#[test]
fn rotors_that_cannot_lift_the_drone_are_refused() {
    use regroup_sim::SimError;
    let params = SimParams {
        quad: regroup_sim::QuadParams {
            thrust_to_weight: 0.9,
            ..regroup_sim::QuadParams::default()
        },
        ..SimParams::default()
    };
    let err = simulate(&displaced_grid(2), &params).unwrap_err();
    assert!(
        matches!(
            err,
            SimError::InvalidParameter {
                parameter: "thrust_to_weight",
                ..
            }
        ),
        "{err}"
    );
    assert!(err.is_input_error());
}
