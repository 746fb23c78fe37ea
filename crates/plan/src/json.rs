//! Plans as JSON: the form `regroup plan --json` prints and the Python package's `to_dict`
//! returns (one definition for both). Drones and slots are 1-based, as everywhere a user sees
//! them; distances in metres.

use regroup_core::{Point, number};
use serde::Serialize;

use crate::Plan;

/// A point as a JSON triple.
pub fn xyz(p: &Point) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// The JSON form of a plan: drones and slots 1-based, metres.
#[derive(Serialize)]
pub struct PlanJson<'a> {
    planner: &'static str,
    scenario: &'a str,
    fill: &'static str,
    parameters: std::collections::BTreeMap<&'static str, f64>,
    valid: bool,
    problems: &'a [String],
    assignment: Vec<TargetJson>,
    moves: Vec<MoveJson>,
    total_distance: f64,
    max_distance: f64,
    sum_squared_distance: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    capt: Option<CaptJson>,
    separation: SeparationJson,
    /// With `--safe`: what was changed to get a certified plan ([`PlanJson::repaired`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    repair: Option<RepairJson<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    explored_nodes: Option<u64>,
    /// `--placement translate`: the formation's translation and the objective before and after.
    #[serde(skip_serializing_if = "Option::is_none")]
    placement: Option<PlacementJson>,
    /// min-energy: the plan's E from its table (J) and the table's measured relative error.
    #[serde(skip_serializing_if = "Option::is_none")]
    energy: Option<EnergyJson>,
    planning_time_s: f64,
}

impl<'a> PlanJson<'a> {
    /// With the placement `--placement translate` or `free` made; nothing when `placed` is
    /// `None`.
    pub fn placed(mut self, placed: Option<&crate::Placed>) -> Self {
        self.placement = placed.map(PlacementJson::of);
        self
    }

    /// With the repair `--safe` made (`change`, from [`crate::make_safe`]); nothing when
    /// `change` is `None`.
    pub fn repaired(mut self, plan: &'a Plan, change: Option<&'a str>) -> Self {
        self.repair = RepairJson::of(plan, change, 1.0);
        self
    }
}

/// `--placement translate` or `free`, in JSON: every slot s went to
/// pivot + translation + scale R(rotation_deg) (s - pivot) (m; R about the vertical axis,
/// x towards y), the planner's objective with the formation where it was and placed, and
/// whether the placement is the proven joint optimum.
#[derive(Serialize)]
pub struct PlacementJson {
    kind: &'static str,
    translation: [f64; 3],
    rotation_deg: f64,
    scale: f64,
    pivot: [f64; 3],
    objective_fixed: f64,
    objective_placed: f64,
    global: bool,
}

impl PlacementJson {
    /// What `placed` did.
    pub fn of(placed: &crate::Placed) -> PlacementJson {
        let s = &placed.similarity;
        PlacementJson {
            kind: placed.placement.name(),
            translation: [s.translation.x, s.translation.y, s.translation.z],
            rotation_deg: s.rotation_rad.to_degrees(),
            scale: s.scale,
            pivot: [s.pivot.x, s.pivot.y, s.pivot.z],
            objective_fixed: placed.objective_fixed,
            objective_placed: placed.objective_placed,
            global: placed.global,
        }
    }
}

/// The min-energy planner's energy, in JSON.
#[derive(Serialize)]
pub struct EnergyJson {
    planned_energy_j: f64,
    table_relative_error: f64,
    /// Out of the horizontal plane: the distinct moves flown (no table); else null.
    flown_moves: Option<usize>,
    /// Of those, the moves the model cannot fly (it diverges), not used.
    unflyable_moves: usize,
}

/// What `--safe` changed, in JSON: `kind` (`capt`, `delays` or `layers`), the sentence, and for
/// a staged plan its delays or layers and its stages (drones 1-based, metres; only the legs that
/// move). `added_time_s` is the stages' reference time beyond the one synchronized move at the
/// reference's peak speed (`plan --json`, which flies nothing: the default 1 m/s; it scales as
/// 1 / speed; the waits for rest between stages come on top, in flight).
#[derive(Serialize)]
pub struct RepairJson<'a> {
    kind: &'static str,
    description: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    stages: Option<Vec<Vec<LegJson>>>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    delays: Vec<DelayJson>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    layers: Vec<LayerJson>,
    #[serde(skip_serializing_if = "Option::is_none")]
    layer_spacing: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    path_length: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    added_time_s: Option<f64>,
    /// The stage of the closest pair, 1-based.
    #[serde(skip_serializing_if = "Option::is_none")]
    worst_stage: Option<usize>,
}

/// A delayed drone: the wave it moves in, 1-based (2 = the second wave; drones not listed move
/// in wave 1).
#[derive(Serialize)]
pub struct DelayJson {
    drone: usize,
    wave: usize,
}

/// A lifted drone: its layer (1 = the lowest) and the layer's altitude, m.
#[derive(Serialize)]
pub struct LayerJson {
    drone: usize,
    layer: usize,
    altitude: f64,
}

/// One leg of a stage, drone 1-based, metres.
#[derive(Serialize)]
pub struct LegJson {
    drone: usize,
    from: [f64; 3],
    to: [f64; 3],
}

impl<'a> RepairJson<'a> {
    /// The repair of `plan` described by `change`, its added time at a peak reference speed of
    /// `max_speed` m/s; `None` when nothing was changed.
    pub fn of(plan: &Plan, change: Option<&'a str>, max_speed: f64) -> Option<Self> {
        let description = change?;
        let kind = crate::RepairKind::of(plan, change)?;
        let staging = plan.staging.as_ref();
        Some(RepairJson {
            kind: kind.name(),
            description,
            stages: staging.map(|s| {
                s.stages
                    .iter()
                    .map(|legs| {
                        legs.iter()
                            .filter(|l| l.from != l.to)
                            .map(|l| LegJson {
                                drone: number(l.drone),
                                from: xyz(&l.from),
                                to: xyz(&l.to),
                            })
                            .collect()
                    })
                    .collect()
            }),
            delays: staging
                .map(|s| {
                    s.delays
                        .iter()
                        .map(|&(d, w)| DelayJson {
                            drone: number(d),
                            wave: w + 1,
                        })
                        .collect()
                })
                .unwrap_or_default(),
            layers: staging
                .map(|s| {
                    s.lifts
                        .iter()
                        .map(|l| LayerJson {
                            drone: number(l.drone),
                            layer: l.layer,
                            altitude: l.altitude,
                        })
                        .collect()
                })
                .unwrap_or_default(),
            layer_spacing: staging
                .filter(|s| !s.lifts.is_empty())
                .map(|s| s.layer_spacing),
            path_length: staging.map(|s| s.path_length()),
            added_time_s: staging.map(|s| s.added_time_s(plan.max_distance, max_speed)),
            worst_stage: staging.and_then(|s| s.worst_stage.map(number)),
        })
    }
}

/// The separation check of a plan in JSON, drones 1-based.
#[derive(Serialize)]
pub struct SeparationJson {
    certified: bool,
    /// 2 r_d, m.
    required: f64,
    /// The worst pair's flight margin kept beyond 2 r_d, m (the plan is certified when its
    /// distance exceeds `required + margin`).
    margin: f64,
    /// How each pair's margin follows its relative speed.
    margin_rule: MarginRuleJson,
    /// The pair of least clearance (distance minus its margin) under synchronized straight
    /// moves; `null` for a single survivor.
    worst: Option<WorstPairJson>,
}

/// A pair's flight margin, `min(cap, base + per_speed * relative peak speed)`, the relative
/// peak speed being `peak_speed * relative displacement / longest move`.
#[derive(Serialize)]
pub struct MarginRuleJson {
    /// m.
    base: f64,
    /// m per m/s.
    per_speed: f64,
    /// m.
    cap: f64,
    /// m/s.
    peak_speed: f64,
}

/// The worst pair of a separation check, drones 1-based.
#[derive(Serialize)]
pub struct WorstPairJson {
    drones: [usize; 2],
    distance: f64,
    fraction: f64,
    /// This pair's flight margin, m.
    margin: f64,
}

impl SeparationJson {
    /// The JSON form of `plan`'s separation check.
    pub fn of(plan: &Plan) -> Self {
        let c = plan.separation;
        SeparationJson {
            certified: c.certified,
            required: c.required,
            margin: c.worst_margin(),
            margin_rule: MarginRuleJson {
                base: c.margin.base,
                per_speed: c.margin.per_speed,
                cap: c.margin.cap,
                peak_speed: c.margin.peak_speed,
            },
            worst: c.worst.map(|w| WorstPairJson {
                drones: [number(w.first), number(w.second)],
                distance: w.distance,
                fraction: w.fraction,
                margin: w.margin,
            }),
        }
    }
}

/// One survivor's target in JSON, 1-based.
#[derive(Serialize)]
pub struct TargetJson {
    drone: usize,
    slot: usize,
}

impl TargetJson {
    /// Every survivor's target in `plan`.
    pub fn all(plan: &Plan) -> Vec<TargetJson> {
        plan.assignment
            .iter()
            .map(|t| TargetJson {
                drone: number(t.drone),
                slot: number(t.slot),
            })
            .collect()
    }
}

/// One move in JSON, drone and slot 1-based, metres.
#[derive(Serialize)]
pub struct MoveJson {
    drone: usize,
    from: [f64; 3],
    slot: usize,
    to: [f64; 3],
    distance: f64,
}

/// CAPT's separation condition in JSON.
#[derive(Serialize)]
pub struct CaptJson {
    delta: Option<f64>,
    separation_bound: Option<f64>,
    required: f64,
    holds: bool,
}

impl<'a> PlanJson<'a> {
    /// The JSON form of `plan` for scenario `scenario`, planned in `seconds`.
    pub fn new(plan: &'a Plan, scenario: &'a str, seconds: f64) -> Self {
        PlanJson {
            planner: plan.planner.name(),
            scenario,
            fill: plan.fill.name(),
            parameters: plan.parameters.iter().copied().collect(),
            valid: plan.valid(),
            problems: &plan.problems,
            assignment: TargetJson::all(plan),
            moves: plan
                .moves
                .iter()
                .map(|m| MoveJson {
                    drone: number(m.drone),
                    from: xyz(&m.from),
                    slot: number(m.slot),
                    to: xyz(&m.to),
                    distance: m.distance,
                })
                .collect(),
            total_distance: plan.total_distance,
            max_distance: plan.max_distance,
            sum_squared_distance: plan.sum_squared_distance,
            capt: plan.capt().map(|c| CaptJson {
                delta: c.delta,
                separation_bound: c.separation_bound,
                required: c.required,
                holds: c.holds,
            }),
            separation: SeparationJson::of(plan),
            repair: None,
            explored_nodes: plan.explored_nodes(),
            placement: None,
            energy: plan.energy().map(|e| EnergyJson {
                planned_energy_j: e.planned_energy_j,
                table_relative_error: e.table_relative_error,
                flown_moves: e.flown_moves,
                unflyable_moves: e.unflyable_moves,
            }),
            planning_time_s: seconds,
        }
    }
}
