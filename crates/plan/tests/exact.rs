//! The exact planners against independent references: a brute-force search over every
//! assignment on small random scenarios, and the `lsap` crate (a port of scipy's solver) on
//! larger random matrices; plus the ordering properties every planner must respect.

use proptest::prelude::*;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use regroup_core::{Scenario, ScenarioSpec};
use regroup_plan::{FillPolicy, Plan, Planner, PlannerKind, Problem};

/// A random valid scenario: `drones` slots in a 12 m box (3D when `three_d`), `failed` random
/// failures, drones on their slots or (when `displaced`) up to 1.5 m off them.
fn random_scenario(
    seed: u64,
    drones: usize,
    failed: usize,
    three_d: bool,
    displaced: bool,
) -> Scenario {
    let mut rng = StdRng::seed_from_u64(seed);
    loop {
        let point = |rng: &mut StdRng| {
            let mut p = vec![rng.random_range(0.0..12.0), rng.random_range(0.0..12.0)];
            if three_d {
                p.push(rng.random_range(5.0..15.0));
            }
            p
        };
        let slots: Vec<Vec<f64>> = (0..drones).map(|_| point(&mut rng)).collect();
        let mut order: Vec<i64> = (1..=drones as i64).collect();
        for i in (1..order.len()).rev() {
            order.swap(i, rng.random_range(0..=i));
        }
        let positions = displaced.then(|| {
            slots
                .iter()
                .map(|s| s.iter().map(|x| x + rng.random_range(-1.5..1.5)).collect())
                .collect()
        });
        let spec = ScenarioSpec::from_slots(slots, order[..failed].to_vec(), positions);
        if let Ok(s) = Scenario::from_spec(spec, "random", "random") {
            return s;
        }
    }
}

/// The optima over every assignment, by enumeration: least total, least maximum then least sum
/// of squares under it, least sum of squares.
struct BruteForce {
    min_total: f64,
    min_max: f64,
    min_squares_under_min_max: f64,
    min_squares: f64,
}

fn brute_force(problem: &Problem<'_>) -> BruteForce {
    let (rows, columns) = (problem.rows(), problem.columns());
    let mut all: Vec<(f64, f64, f64)> = Vec::new();
    fn go(
        row: usize,
        p: &Problem<'_>,
        used: &mut Vec<bool>,
        acc: (f64, f64, f64),
        all: &mut Vec<(f64, f64, f64)>,
    ) {
        if row == p.rows() {
            all.push(acc);
            return;
        }
        for c in 0..p.columns() {
            if !used[c] {
                used[c] = true;
                let d = p.distance(row, c);
                go(
                    row + 1,
                    p,
                    used,
                    (acc.0 + d, acc.1.max(d), acc.2 + d * d),
                    all,
                );
                used[c] = false;
            }
        }
    }
    go(
        0,
        problem,
        &mut vec![false; columns],
        (0.0, 0.0, 0.0),
        &mut all,
    );
    assert!(rows == 0 || !all.is_empty());
    let min_total = all.iter().map(|a| a.0).fold(f64::INFINITY, f64::min);
    let min_max = all.iter().map(|a| a.1).fold(f64::INFINITY, f64::min);
    let min_squares_under_min_max = all
        .iter()
        .filter(|a| a.1 <= min_max + 1e-9)
        .map(|a| a.2)
        .fold(f64::INFINITY, f64::min);
    let min_squares = all.iter().map(|a| a.2).fold(f64::INFINITY, f64::min);
    BruteForce {
        min_total,
        min_max,
        min_squares_under_min_max,
        min_squares,
    }
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

fn plan(kind: PlannerKind, scenario: &Scenario, fill: FillPolicy) -> Plan {
    kind.with_defaults().plan(scenario, fill).unwrap()
}

#[test]
fn exact_planners_equal_brute_force_on_240_random_scenarios() {
    let mut cases = 0;
    for seed in 0..240_u64 {
        let three_d = seed % 2 == 1;
        let displaced = seed % 3 == 0;
        let fill = if seed % 4 < 2 {
            FillPolicy::First
        } else {
            FillPolicy::Best
        };
        // Survivors: up to 8 with `first` (8! assignments), up to 6 among up to 9 slots with
        // `best`.
        let (survivors, failed) = match fill {
            FillPolicy::First => (1 + (seed as usize % 8), 1 + (seed as usize / 8) % 3),
            FillPolicy::Best => (1 + (seed as usize % 6), 1 + (seed as usize / 6) % 3),
        };
        let scenario = random_scenario(seed, survivors + failed, failed, three_d, displaced);
        let reference = brute_force(&Problem::new(&scenario, fill));

        let total = plan(PlannerKind::MinTotal, &scenario, fill);
        let max = plan(PlannerKind::MinMax, &scenario, fill);
        let capt = plan(PlannerKind::Capt, &scenario, fill);
        for p in [&total, &max, &capt] {
            assert!(p.valid(), "seed {seed} {}: {:?}", p.planner, p.problems);
        }
        assert!(
            close(total.total_distance, reference.min_total),
            "seed {seed} min-total"
        );
        assert!(
            close(max.max_distance, reference.min_max),
            "seed {seed} min-max D_M"
        );
        assert!(
            close(
                max.sum_squared_distance,
                reference.min_squares_under_min_max
            ),
            "seed {seed} min-max second stage: {} vs {}",
            max.sum_squared_distance,
            reference.min_squares_under_min_max
        );
        assert!(
            close(capt.sum_squared_distance, reference.min_squares),
            "seed {seed} capt"
        );
        cases += 1;
    }
    assert_eq!(cases, 240);
}

fn random_costs(rows: usize, columns: usize, seed: u64) -> Vec<f64> {
    // Euclidean costs between random points in a 1 km square, as in a real swarm.
    let mut rng = StdRng::seed_from_u64(seed);
    let mut point = || (rng.random_range(0.0..1000.0), rng.random_range(0.0..1000.0));
    let starts: Vec<(f64, f64)> = (0..rows).map(|_| point()).collect();
    let goals: Vec<(f64, f64)> = (0..columns).map(|_| point()).collect();
    starts
        .iter()
        .flat_map(|a| {
            goals
                .iter()
                .map(move |b| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt())
        })
        .collect()
}

#[test]
fn lsap_equals_the_lsap_crate_on_300_by_300_and_200_by_350() {
    for (rows, columns, seed) in [(300, 300, 1), (200, 350, 2), (300, 300, 3)] {
        let cost = random_costs(rows, columns, seed);
        let ours = regroup_plan::lsap::solve(rows, columns, |r, c| cost[r * columns + c]).unwrap();
        let (row_index, column_index) = lsap::solve(rows, columns, &cost, false).unwrap();
        let theirs: f64 = row_index
            .iter()
            .zip(&column_index)
            .map(|(&r, &c)| cost[r * columns + c])
            .sum();
        assert!(
            (ours.total - theirs).abs() <= 1e-9 * theirs,
            "{rows}x{columns}: {} vs {theirs}",
            ours.total
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Every valid plan is an assignment, and the exact planners are at least as good as every
    /// other planner at their own objective.
    #[test]
    fn planners_respect_each_others_optima(
        seed in any::<u64>(),
        survivors in 1usize..9,
        failed in 1usize..4,
        three_d in any::<bool>(),
    ) {
        let scenario = random_scenario(seed, survivors + failed, failed, three_d, false);
        let plans: Vec<Plan> = PlannerKind::ALL
            .iter()
            .filter_map(|k| k.with_defaults().plan(&scenario, FillPolicy::First).ok())
            .filter(Plan::valid)
            .collect();
        let find = |kind: PlannerKind| plans.iter().find(|p| p.planner == kind).unwrap();
        let (total, max, capt) = (
            find(PlannerKind::MinTotal),
            find(PlannerKind::MinMax),
            find(PlannerKind::Capt),
        );
        for p in &plans {
            let mut slots: Vec<usize> = p.assignment.iter().map(|t| t.slot).collect();
            slots.sort_unstable();
            prop_assert_eq!(slots, (0..scenario.survivor_count()).collect::<Vec<_>>());
            prop_assert_eq!(p.assignment.len(), scenario.survivor_count());
            prop_assert!(total.total_distance <= p.total_distance + 1e-9, "{}", p.planner);
            prop_assert!(max.max_distance <= p.max_distance + 1e-9, "{}", p.planner);
            prop_assert!(capt.sum_squared_distance <= p.sum_squared_distance + 1e-9, "{}", p.planner);
        }
    }

    /// With `best`, the exact planners may choose any slots, so they do at least as well as
    /// with `first`.
    #[test]
    fn fill_best_is_never_worse_than_fill_first(seed in any::<u64>(), survivors in 1usize..7) {
        let scenario = random_scenario(seed, survivors + 2, 2, false, true);
        for kind in [PlannerKind::MinTotal, PlannerKind::MinMax, PlannerKind::Capt] {
            let first = plan(kind, &scenario, FillPolicy::First);
            let best = plan(kind, &scenario, FillPolicy::Best);
            prop_assert!(best.valid());
            prop_assert!(best.total_distance <= first.total_distance + 1e-9 || kind != PlannerKind::MinTotal);
            prop_assert!(best.max_distance <= first.max_distance + 1e-9 || kind != PlannerKind::MinMax);
            prop_assert!(best.sum_squared_distance <= first.sum_squared_distance + 1e-9 || kind != PlannerKind::Capt);
        }
    }
}

#[test]
fn capt_certificate_matches_its_definition() {
    // Swarm 1 case 1: survivors 2, 3, 4 at (-2,2), (2,2), (-4,4); targets slots 1-3.
    let scenario = regroup_core::load("paper-s1-c1").unwrap();
    let p = plan(PlannerKind::Capt, &scenario, FillPolicy::First);
    let c = p.capt().unwrap();
    // Starts: |(-2,2)-(-4,4)| = 2.828; goals (0,0), (-2,2), (2,2): 2.828. Delta = 2 sqrt 2.
    assert!((c.delta.unwrap() - 8.0_f64.sqrt()).abs() < 1e-12);
    assert!((c.separation_bound.unwrap() - 2.0).abs() < 1e-12);
    assert!(c.holds, "2 m > 2 r_d = 1 m");
}

#[test]
fn search_budget_is_enforced() {
    let scenario = regroup_core::load("paper-s6-c2").unwrap();
    let tiny = regroup_plan::ChainSearch {
        budget: 3,
        ..regroup_plan::ChainSearch::doa()
    };
    let error = tiny.plan(&scenario, FillPolicy::First).unwrap_err();
    assert!(
        matches!(
            error,
            regroup_plan::PlanError::SearchBudgetExceeded {
                planner: "doa",
                budget: 3
            }
        ),
        "{error}"
    );
    // The message points to the exact planners.
    assert!(error.to_string().contains("min-total"), "{error}");
}
