//! Plans flown in stages: the repairs `--safe` makes when no plan of straight synchronized moves
//! is certified (issue 19): start delays and altitude layers.
//!
//! A staged plan is flown as a sequence of stages. In each stage some survivors move along
//! straight segments on one shared synchronized profile while the others hover, and the next
//! stage begins only when every drone has come to rest at the end of its leg. Within a stage the
//! motion is therefore exactly the synchronized straight-line motion of [`mod@crate::certify`]
//! (drones that hover are points that do not move), so a staged plan's certificate is the worst
//! of its stages' certificates: exact, closed form per pair and stage. Each stage also starts from
//! rest, as every flight the flight margin was measured on did, so the same margin applies
//! (docs/SAFETY.md).
//!
//! - [`delay`]: the plan's straight moves unchanged, flown in waves. A delayed drone hovers at its
//!   start until the wave before it has arrived. For two drones a and b only the order of their
//!   waves matters (same wave: their synchronized closest approach; a first: b's start against
//!   a's segment, then a's slot against b's segment), so the waves solve difference constraints:
//!   the least solution for each choice of order, every choice tried for small conflicting
//!   groups.
//! - [`lift`]: drones in conflict climb vertically to altitude layers above everything, cross
//!   horizontally, and descend onto their slots, in three stages; the drones left in the
//!   formation's own altitude cross in the middle stage. Conflicting pairs left in the plane, and
//!   the drones of one layer, must clear each other on their own.

use regroup_core::Point;
use regroup_core::geometry::{closest_approach, point_segment_distance, segment_segment_distance};

/// A point's horizontal projection (z = 0).
fn flat(p: &Point) -> Point {
    Point::new(p.x, p.y, 0.0)
}

use crate::certify::{FlightMargin, SeparationCertificate, certify};

/// One survivor's leg in one stage: a straight move on the stage's synchronized profile, or a
/// hover (`from == to`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageLeg {
    /// The drone (0-based).
    pub drone: usize,
    /// Where its reference starts the stage, metres.
    pub from: Point,
    /// Where its reference ends the stage, metres.
    pub to: Point,
}

/// Which staging a repaired plan uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StagingKind {
    /// Start delays: the straight moves in waves.
    Delays,
    /// Altitude layers: climb, cross, descend.
    Layers,
}

impl StagingKind {
    /// The name used in JSON and messages: `delays` or `layers`.
    pub fn name(self) -> &'static str {
        match self {
            StagingKind::Delays => "delays",
            StagingKind::Layers => "layers",
        }
    }
}

/// A drone sent through an altitude layer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lift {
    /// The drone (0-based).
    pub drone: usize,
    /// Its layer, 1 for the lowest.
    pub layer: usize,
    /// The layer's altitude, metres.
    pub altitude: f64,
}

/// How a repaired plan is flown: its stages, and what they delay or lift.
#[derive(Debug, Clone, PartialEq)]
pub struct Staging {
    /// Delays or layers.
    pub kind: StagingKind,
    /// The stages in order; each has one leg per survivor, by ascending drone.
    pub stages: Vec<Vec<StageLeg>>,
    /// Delays: every delayed drone and the wave it moves in (1 for the second wave), by
    /// ascending drone. Drones not listed move in the first wave.
    pub delays: Vec<(usize, usize)>,
    /// Layers: every lifted drone, by ascending drone. Drones not listed stay at their own
    /// altitude and cross in the middle stage.
    pub lifts: Vec<Lift>,
    /// Layers: the vertical distance between layers, and from the highest start or slot to the
    /// first layer, metres (0 for delays).
    pub layer_spacing: f64,
    /// The stage of the plan's worst pair (of least clearance; 0-based), `None` with fewer than
    /// two survivors.
    pub worst_stage: Option<usize>,
}

impl Staging {
    /// Each stage's longest leg, metres: with a synchronized reference of peak speed v, stage k
    /// lasts 1.875 x longest_k / v ([`MIN_JERK_PEAK_RATE`]).
    pub fn longest_legs(&self) -> Vec<f64> {
        self.stages
            .iter()
            .map(|legs| {
                legs.iter()
                    .map(|l| (l.to - l.from).norm())
                    .fold(0.0, f64::max)
            })
            .collect()
    }

    /// The length of every leg of every stage, metres: the distance the references travel (for
    /// layers more than the straight moves' D_T).
    pub fn path_length(&self) -> f64 {
        self.stages
            .iter()
            .flatten()
            .map(|l| (l.to - l.from).norm())
            .sum()
    }

    /// The time the stages' references take beyond the one synchronized move of the unstaged
    /// plan (whose longest move is `longest_move` metres), s, at a peak reference speed of
    /// `max_speed` m/s. Flown, each stage also waits for the drones to come to rest, which this
    /// leaves out (the simulation measures it).
    pub fn added_time_s(&self, longest_move: f64, max_speed: f64) -> f64 {
        let staged: f64 = self.longest_legs().iter().sum();
        MIN_JERK_PEAK_RATE * (staged - longest_move).max(0.0) / max_speed
    }
}

/// The peak of the minimum-jerk profile's rate, ds/dτ at τ = 1/2 (regroup-sim's synchronized
/// reference): a move of L metres at peak speed v lasts 1.875 L / v.
pub const MIN_JERK_PEAK_RATE: f64 = 1.875;

/// The separation certificate of `stages` (each one leg per survivor): the worst of the stages'
/// certificates (least clearance), and the stage it is in. Each stage is its own synchronized
/// move, so a pair's margin there follows its relative speed in that stage.
pub fn certify_stages(
    stages: &[Vec<StageLeg>],
    required: f64,
    margin: FlightMargin,
) -> (SeparationCertificate, Option<usize>) {
    let mut worst: Option<(SeparationCertificate, usize)> = None;
    let mut certified = true;
    for (k, legs) in stages.iter().enumerate() {
        let drones: Vec<usize> = legs.iter().map(|l| l.drone).collect();
        let from: Vec<Point> = legs.iter().map(|l| l.from).collect();
        let to: Vec<Point> = legs.iter().map(|l| l.to).collect();
        let c = certify(&drones, &from, &to, required, margin);
        certified &= c.certified;
        let closer = match (&worst, c.worst) {
            (None, _) => true,
            (Some((w, _)), Some(p)) => w.worst.is_none_or(|q| p.clearance() < q.clearance()),
            (Some(_), None) => false,
        };
        if closer {
            worst = Some((c, k));
        }
    }
    match worst {
        Some((mut c, k)) => {
            c.certified = certified;
            (c, c.worst.map(|_| k))
        }
        None => (certify(&[], &[], &[], required, margin), None),
    }
}

/// The straight moves a repair starts from: survivor `drones[k]` from `from[k]` to `to[k]`.
#[derive(Debug, Clone, Copy)]
pub struct Moves<'a> {
    /// The survivors (0-based), ascending.
    pub drones: &'a [usize],
    /// Where each starts, metres.
    pub from: &'a [Point],
    /// Its slot's position, metres.
    pub to: &'a [Point],
}

/// Pairs (a, b), a < b, whose moves' horizontal bounding boxes come within `reach` of each
/// other: every pair that can come within `reach` in any stage of a delay or layer plan (a
/// superset; a sweep along x over the boxes sorted by their lower x).
fn candidate_pairs(moves: &Moves<'_>, reach: f64) -> Vec<(usize, usize)> {
    let n = moves.drones.len();
    let boxes: Vec<(Point, Point)> = (0..n)
        .map(|k| {
            (
                moves.from[k].inf(&moves.to[k]),
                moves.from[k].sup(&moves.to[k]),
            )
        })
        .collect();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| boxes[a].0.x.total_cmp(&boxes[b].0.x).then(a.cmp(&b)));
    let mut pairs = Vec::new();
    for (i, &a) in order.iter().enumerate() {
        for &b in &order[i + 1..] {
            if boxes[b].0.x > boxes[a].1.x + reach {
                break;
            }
            if boxes[b].0.y <= boxes[a].1.y + reach
                && boxes[a].0.y <= boxes[b].1.y + reach
                // Every position of either drone in any stage lies above or below its segment:
                // pairs whose horizontal segments stay farther apart cannot conflict.
                && segment_segment_distance(
                    &flat(&moves.from[a]),
                    &flat(&moves.to[a]),
                    &flat(&moves.from[b]),
                    &flat(&moves.to[b]),
                ) <= reach
            {
                pairs.push((a.min(b), a.max(b)));
            }
        }
    }
    pairs.sort_unstable();
    pairs
}

/// For one pair of drones, which orders of their waves keep them more than the threshold apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Orders {
    /// In the same wave (their synchronized closest approach).
    same: bool,
    /// a's wave before b's (b's start against a's move, then a's slot against b's move).
    a_first: bool,
    /// b's wave before a's.
    b_first: bool,
}

/// The orders of `a` and `b` that keep them more than `required` plus their flight margin apart,
/// with each margin at the pair's own longest move as the stage's longest (`stage_longest`
/// `None`) or at `stage_longest`. A pair's margin depends on the longest move of the wave it is
/// measured in, unknown until the waves are chosen; that move is at least the pair's own and at
/// most the longest of all, so the first gives upper bounds of the margins (the orders found
/// safe are safe: [`FlightMargin::of_pair`] falls as the longest move grows) and the second,
/// with the longest of all moves, lower bounds (the orders found unsafe are unsafe).
fn orders(
    moves: &Moves<'_>,
    a: usize,
    b: usize,
    required: f64,
    margin: &FlightMargin,
    stage_longest: Option<f64>,
) -> Orders {
    let (a0, a1, b0, b1) = (&moves.from[a], &moves.to[a], &moves.from[b], &moves.to[b]);
    let (da, db) = (a1 - a0, b1 - b0);
    let (la, lb) = (da.norm(), db.norm());
    let together = required + margin.of_pair((da - db).norm(), stage_longest.unwrap_or(la.max(lb)));
    // One moves while the other hovers: their relative move is the mover's own.
    let a_moving = required + margin.of_pair(la, stage_longest.unwrap_or(la));
    let b_moving = required + margin.of_pair(lb, stage_longest.unwrap_or(lb));
    Orders {
        same: closest_approach(a0, a1, b0, b1).distance > together,
        a_first: point_segment_distance(b0, a0, a1) > a_moving
            && point_segment_distance(a1, b0, b1) > b_moving,
        b_first: point_segment_distance(a0, b0, b1) > b_moving
            && point_segment_distance(b1, a0, a1) > a_moving,
    }
}

/// Why a repair of one kind cannot exist, or was not found.
#[derive(Debug, Clone, PartialEq)]
pub struct NoRepair {
    /// In words, drones 1-based.
    pub reason: String,
    /// Whether this is a proof that no repair of the kind exists (`false`: the search is a
    /// heuristic and found none).
    pub proven: bool,
}

/// Groups of conflicting drones up to this many undecided orders are solved by trying every
/// order; larger ones by a few rules (docs on [`delay`]).
const EXHAUSTIVE_ORDERS: usize = 10;

/// The plan's straight moves flown in the fewest waves (then with the fewest drones delayed,
/// then the least total delay) such that every pair keeps more than `required` (2 r_d) plus its
/// flight margin apart, or why not. A pair's margin is known only once the waves are (the
/// wave's longest move sets it), so the rules bound it (see `orders`): from above unless
/// `optimistic` (then the waves found keep every pair apart), from below when `optimistic` (then
/// the waves found must be checked by the exact certificate, and may fail it). Either way
/// "none exists" ([`NoRepair::proven`]) is claimed only where the lower bounds prove it.
///
/// Exact for each group of drones linked by conflicts with at most 10 pairs whose order is free
/// (either order works but not the same wave): every order is tried, each giving the least
/// waves by a longest-path relaxation of the constraints "wave a < wave b" (only a first is
/// safe), "wave a <= wave b" (same wave or a first) and "wave a != wave b". Larger groups try
/// three rules (the longer move first, the shorter first, the lower drone first) and keep the
/// best. Proven impossible when some pair is unsafe in every order (a drone's move passes
/// within the separation of a hovering drone, or of another's start and slot both), or when
/// every order of a group ends in a cycle.
///
/// Returns each row's wave (0 for the first).
pub fn delay(
    moves: &Moves<'_>,
    required: f64,
    margin: &FlightMargin,
    optimistic: bool,
) -> Result<Vec<usize>, NoRepair> {
    let n = moves.drones.len();
    // Edges u -> v with weight c: wave v >= wave u + c. `choices`: pairs needing a != b.
    let mut fixed: Vec<(usize, usize, usize)> = Vec::new();
    let mut choices: Vec<(usize, usize)> = Vec::new();
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut k: usize) -> usize {
        while parent[k] != k {
            parent[k] = parent[parent[k]];
            k = parent[k];
        }
        k
    }
    let longest = (0..n)
        .map(|k| (moves.to[k] - moves.from[k]).norm())
        .fold(0.0, f64::max);
    // Rows in a pair whose orders differ between the margins' upper and lower bounds: a group
    // holding one proves nothing by running out of orders.
    let mut loose = vec![false; n];
    for (a, b) in candidate_pairs(moves, required + margin.largest()) {
        let lower = orders(moves, a, b, required, margin, Some(longest));
        let o = if optimistic {
            lower
        } else {
            orders(moves, a, b, required, margin, None)
        };
        if lower != o {
            loose[a] = true;
            loose[b] = true;
        }
        match (o.same, o.a_first, o.b_first) {
            (true, true, true) => continue,
            (false, false, false) => {
                let proven = lower == o;
                return Err(NoRepair {
                    reason: format!(
                        "drones {} and {} come within 2 r_d ({required} m) plus {} flight \
                         margin in every order of their moves",
                        moves.drones[a] + 1,
                        moves.drones[b] + 1,
                        if proven {
                            "the least"
                        } else {
                            "a bound of their"
                        }
                    ),
                    proven,
                });
            }
            (true, true, false) => fixed.push((a, b, 0)),
            (true, false, true) => fixed.push((b, a, 0)),
            (true, false, false) => {
                fixed.push((a, b, 0));
                fixed.push((b, a, 0));
            }
            (false, true, false) => fixed.push((a, b, 1)),
            (false, false, true) => fixed.push((b, a, 1)),
            (false, true, true) => choices.push((a, b)),
        }
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        parent[ra] = rb;
    }
    let mut waves = vec![0usize; n];
    // Per group (by its root): its rows, its fixed constraints, its free orders.
    #[derive(Default)]
    struct Group {
        members: Vec<usize>,
        fixed: Vec<usize>,
        free: Vec<usize>,
    }
    let mut groups: std::collections::BTreeMap<usize, Group> = Default::default();
    for k in 0..n {
        let r = root(&mut parent, k);
        groups.entry(r).or_default().members.push(k);
    }
    for (i, &(u, _, _)) in fixed.iter().enumerate() {
        let r = root(&mut parent, u);
        groups.entry(r).or_default().fixed.push(i);
    }
    for (i, &(u, _)) in choices.iter().enumerate() {
        let r = root(&mut parent, u);
        groups.entry(r).or_default().free.push(i);
    }
    let length = |k: usize| (moves.to[k] - moves.from[k]).norm();
    // Each group's feasible wave assignments (one per order tried): (waves used, drones
    // delayed, total delay, the members' waves).
    type Option_ = (usize, usize, usize, Vec<usize>);
    let mut options: Vec<(&Vec<usize>, Vec<Option_>)> = Vec::new();
    for group in groups.values() {
        let (members, fixed_of, choices_of) = (&group.members, &group.fixed, &group.free);
        if fixed_of.is_empty() && choices_of.is_empty() {
            continue;
        }
        let base: Vec<(usize, usize, usize)> = fixed_of.iter().map(|&i| fixed[i]).collect();
        let free: Vec<(usize, usize)> = choices_of.iter().map(|&i| choices[i]).collect();
        let mut found: Vec<Option_> = Vec::new();
        let mut consider = |orientation: &dyn Fn(usize, (usize, usize)) -> bool| {
            let mut edges = base.clone();
            for (i, &(a, b)) in free.iter().enumerate() {
                edges.push(if orientation(i, (a, b)) {
                    (a, b, 1)
                } else {
                    (b, a, 1)
                });
            }
            if let Some(w) = least_waves(members, &edges, n) {
                let w: Vec<usize> = members.iter().map(|&k| w[k]).collect();
                found.push((
                    w.iter().copied().max().unwrap_or(0) + 1,
                    w.iter().filter(|&&x| x > 0).count(),
                    w.iter().sum(),
                    w,
                ));
            }
        };
        if free.len() <= EXHAUSTIVE_ORDERS {
            for mask in 0..1usize << free.len() {
                consider(&|i, _| mask & (1 << i) == 0);
            }
        } else {
            consider(&|_, (a, b)| length(a) >= length(b));
            consider(&|_, (a, b)| length(a) <= length(b));
            consider(&|_, _| true);
        }
        if found.is_empty() {
            let mut list: Vec<String> = members
                .iter()
                .take(10)
                .map(|&k| (moves.drones[k] + 1).to_string())
                .collect();
            if members.len() > 10 {
                list.push(format!("and {} more", members.len() - 10));
            }
            let exhaustive = free.len() <= EXHAUSTIVE_ORDERS;
            let exact = members.iter().all(|&k| !loose[k]);
            return Err(NoRepair {
                reason: format!(
                    "{} keeps drones {} apart",
                    if exhaustive {
                        "no order of waves"
                    } else {
                        "none of the orders of waves tried"
                    },
                    list.join(", ")
                ),
                proven: exhaustive && exact,
            });
        }
        options.push((members, found));
    }
    // The fewest waves is the largest group's least; every group then takes its fewest delayed
    // drones (then least total delay) within that many waves, which may be more waves than its
    // own least.
    let count = options
        .iter()
        .map(|(_, found)| found.iter().map(|o| o.0).min().unwrap_or(1))
        .max()
        .unwrap_or(1);
    for (members, found) in options {
        let chosen = found
            .into_iter()
            .filter(|o| o.0 <= count)
            .min_by_key(|o| (o.1, o.2))
            .expect("the group's least fits within the largest");
        for (&k, &wave) in members.iter().zip(&chosen.3) {
            waves[k] = wave;
        }
    }
    Ok(waves)
}

/// The least waves (indexed by row, for `members`) satisfying `edges` (wave v >= wave u + c),
/// or `None` for a cycle through a strict edge (no waves satisfy them).
fn least_waves(members: &[usize], edges: &[(usize, usize, usize)], n: usize) -> Option<Vec<usize>> {
    let mut w = vec![0usize; n];
    let mut out: std::collections::HashMap<usize, Vec<(usize, usize)>> = Default::default();
    for &(u, v, c) in edges {
        out.entry(u).or_default().push((v, c));
    }
    let mut queue: std::collections::VecDeque<usize> = members.iter().copied().collect();
    let mut queued = vec![false; n];
    for &k in members {
        queued[k] = true;
    }
    let limit = members.len();
    while let Some(u) = queue.pop_front() {
        queued[u] = false;
        for &(v, c) in out.get(&u).map(Vec::as_slice).unwrap_or(&[]) {
            if w[u] + c > w[v] {
                w[v] = w[u] + c;
                if w[v] >= limit {
                    return None; // more waves than drones: a cycle through a strict edge
                }
                if !queued[v] {
                    queued[v] = true;
                    queue.push_back(v);
                }
            }
        }
    }
    Some(w)
}

/// The stages of `waves` (one per row): in stage k the rows of wave k move, earlier ones hover
/// at their slots and later ones at their starts.
pub fn wave_stages(moves: &Moves<'_>, waves: &[usize]) -> Vec<Vec<StageLeg>> {
    let count = waves.iter().copied().max().map_or(1, |m| m + 1);
    (0..count)
        .map(|k| {
            (0..moves.drones.len())
                .map(|r| {
                    let (from, to) = match waves[r].cmp(&k) {
                        std::cmp::Ordering::Less => (moves.to[r], moves.to[r]),
                        std::cmp::Ordering::Equal => (moves.from[r], moves.to[r]),
                        std::cmp::Ordering::Greater => (moves.from[r], moves.from[r]),
                    };
                    StageLeg {
                        drone: moves.drones[r],
                        from,
                        to,
                    }
                })
                .collect()
        })
        .collect()
}

/// Which rows to lift to which layer (0: stays at its own altitude), so that the pairs left at
/// their own altitude, and the drones of each layer flying horizontally, keep more than
/// `required` (2 r_d) plus the largest flight margin apart (a pair's margin depends on the
/// stage it is measured in; the layered plan is checked again by the exact certificate); or
/// why not.
///
/// Greedy, not proven fewest: drones whose move passes within the threshold of a hovering drone
/// must be lifted; then, while two drones left in the plane conflict, the one in the most such
/// conflicts is lifted; then any drone hovering above a lifted drone's climb or descent (3D
/// formations) is lifted too, to a higher layer. The lifted drones are coloured into layers,
/// lower drones of a column first and otherwise most conflicts first, each taking the lowest
/// layer above those below it where it conflicts with no drone already there.
/// Proven impossible only when two starts or two slots are themselves within `required` plus
/// the base margin (no pair's margin is less).
pub fn lift(
    moves: &Moves<'_>,
    required: f64,
    margin: &FlightMargin,
) -> Result<Vec<usize>, NoRepair> {
    let threshold = required + margin.largest();
    let n = moves.drones.len();
    let moving: Vec<bool> = (0..n).map(|k| moves.from[k] != moves.to[k]).collect();
    let mut plane_conflicts: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut layer_conflicts: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut must_lift = vec![false; n];
    let pairs = candidate_pairs(moves, threshold);
    for &(a, b) in &pairs {
        let (a0, a1, b0, b1) = (&moves.from[a], &moves.to[a], &moves.from[b], &moves.to[b]);
        let ends = (a0 - b0).norm().min((a1 - b1).norm());
        if ends <= threshold {
            return Err(NoRepair {
                reason: format!(
                    "drones {} and {} start or end within {threshold} m of each other",
                    moves.drones[a] + 1,
                    moves.drones[b] + 1
                ),
                proven: ends <= required + margin.base.min(margin.cap),
            });
        }
        if closest_approach(a0, a1, b0, b1).distance <= threshold {
            match (moving[a], moving[b]) {
                (true, true) => {
                    plane_conflicts[a].push(b);
                    plane_conflicts[b].push(a);
                }
                (true, false) => must_lift[a] = true,
                (false, true) => must_lift[b] = true,
                (false, false) => unreachable!("two hovering drones apart at the start stay so"),
            }
        }
        // Any two drones that may share a layer, hovering ones too (a drone lifted because it
        // hovers over another's climb crosses nothing, but others cross its column).
        if closest_approach(&flat(a0), &flat(a1), &flat(b0), &flat(b1)).distance <= threshold {
            layer_conflicts[a].push(b);
            layer_conflicts[b].push(a);
        }
    }
    let mut lifted = must_lift;
    loop {
        let remaining =
            |k: usize, lifted: &[bool]| plane_conflicts[k].iter().filter(|&&o| !lifted[o]).count();
        let worst = (0..n)
            .filter(|&k| !lifted[k])
            .map(|k| (remaining(k, &lifted), k))
            .filter(|&(c, _)| c > 0)
            .max_by(|x, y| x.0.cmp(&y.0).then(y.1.cmp(&x.1)));
        match worst {
            Some((_, k)) => lifted[k] = true,
            None => break,
        }
    }
    // A lifted drone climbs straight up from its start and descends straight onto its slot; a
    // drone above either column, within the threshold of it horizontally, hovers in the way
    // (3D formations). It is lifted too, to a higher layer, so that the two climb (or descend)
    // together, the upper one ahead.
    let mut above: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(a, b) in &pairs {
        for (lower, upper) in [(a, b), (b, a)] {
            let over = |p: &[Point]| {
                (flat(&p[lower]) - flat(&p[upper])).norm() <= threshold && p[upper].z > p[lower].z
            };
            if over(moves.from) || over(moves.to) {
                above[lower].push(upper);
            }
        }
    }
    let mut queue: Vec<usize> = (0..n).filter(|&k| lifted[k]).collect();
    while let Some(k) = queue.pop() {
        for &upper in &above[k] {
            if !lifted[upper] {
                lifted[upper] = true;
                queue.push(upper);
            }
        }
    }
    // Layers in an order where every drone comes after those below it (Kahn's), most layer
    // conflicts first among those ready; each takes the lowest layer above theirs that no
    // conflicting drone of the same layer holds.
    let mut below_count = vec![0usize; n];
    for k in (0..n).filter(|&k| lifted[k]) {
        for &upper in &above[k] {
            below_count[upper] += 1;
        }
    }
    let mut ready: std::collections::BTreeSet<(std::cmp::Reverse<usize>, usize)> = (0..n)
        .filter(|&k| lifted[k] && below_count[k] == 0)
        .map(|k| (std::cmp::Reverse(layer_conflicts[k].len()), k))
        .collect();
    let mut layer = vec![0usize; n];
    let mut floor = vec![1usize; n];
    let mut placed = 0;
    while let Some(entry) = ready.pop_first() {
        let k = entry.1;
        let taken: Vec<usize> = layer_conflicts[k]
            .iter()
            .map(|&o| layer[o])
            .filter(|&l| l > 0)
            .collect();
        layer[k] = (floor[k]..)
            .find(|l| !taken.contains(l))
            .unwrap_or(floor[k]);
        placed += 1;
        for &upper in &above[k] {
            floor[upper] = floor[upper].max(layer[k] + 1);
            below_count[upper] -= 1;
            if below_count[upper] == 0 {
                ready.insert((std::cmp::Reverse(layer_conflicts[upper].len()), upper));
            }
        }
    }
    if placed < lifted.iter().filter(|&&l| l).count() {
        return Err(NoRepair {
            reason: "some lifted drones are each above the other's climb or descent".to_owned(),
            proven: false,
        });
    }
    Ok(layer)
}

/// The three stages of `layers` (one per row, 0: not lifted): the lifted drones climb straight
/// up to their layer's altitude (the highest start or slot plus `layer` x `spacing`), all cross,
/// the lifted ones descend onto their slots. Returns the stages and each lifted drone's layer.
pub fn layer_stages(
    moves: &Moves<'_>,
    layers: &[usize],
    spacing: f64,
) -> (Vec<Vec<StageLeg>>, Vec<Lift>) {
    let top = moves
        .from
        .iter()
        .chain(moves.to)
        .map(|p| p.z)
        .fold(f64::NEG_INFINITY, f64::max);
    let altitude = |l: usize| top + l as f64 * spacing;
    let at = |p: &Point, z: f64| Point::new(p.x, p.y, z);
    let n = moves.drones.len();
    let leg = |r: usize, from: Point, to: Point| StageLeg {
        drone: moves.drones[r],
        from,
        to,
    };
    let climb = (0..n)
        .map(|r| match layers[r] {
            0 => leg(r, moves.from[r], moves.from[r]),
            l => leg(r, moves.from[r], at(&moves.from[r], altitude(l))),
        })
        .collect();
    let cross = (0..n)
        .map(|r| match layers[r] {
            0 => leg(r, moves.from[r], moves.to[r]),
            l => leg(
                r,
                at(&moves.from[r], altitude(l)),
                at(&moves.to[r], altitude(l)),
            ),
        })
        .collect();
    let descend = (0..n)
        .map(|r| match layers[r] {
            0 => leg(r, moves.to[r], moves.to[r]),
            l => leg(r, at(&moves.to[r], altitude(l)), moves.to[r]),
        })
        .collect();
    let lifts = (0..n)
        .filter(|&r| layers[r] > 0)
        .map(|r| Lift {
            drone: moves.drones[r],
            layer: layers[r],
            altitude: altitude(layers[r]),
        })
        .collect();
    (vec![climb, cross, descend], lifts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Every assignment of waves 0..k to the rows, brute force: the fewest waves, then fewest
    /// delayed, then least sum, whose stages the certificate passes.
    fn brute_force_waves(moves: &Moves<'_>, threshold: f64) -> Option<(usize, usize, usize)> {
        let n = moves.drones.len();
        let mut best = None;
        for count in 1..=n {
            let mut waves = vec![0usize; n];
            loop {
                // Only the assignments that use all `count` waves are certified (the others
                // were at a smaller count).
                let uses_all = waves.iter().copied().max().unwrap_or(0) + 1 == count;
                let certified = uses_all && {
                    let stages = wave_stages(moves, &waves);
                    certify_stages(&stages, threshold, FlightMargin::constant(0.0))
                        .0
                        .certified
                };
                if certified {
                    let score = (
                        count,
                        waves.iter().filter(|&&w| w > 0).count(),
                        waves.iter().sum::<usize>(),
                    );
                    if best.is_none_or(|b| score < b) {
                        best = Some(score);
                    }
                }
                // Next assignment in base `count`.
                let mut i = 0;
                while i < n {
                    waves[i] += 1;
                    if waves[i] < count {
                        break;
                    }
                    waves[i] = 0;
                    i += 1;
                }
                if i == n {
                    break;
                }
            }
            if best.is_some() {
                return best;
            }
        }
        best
    }

    fn random_moves(
        rng: &mut rand::rngs::StdRng,
        n: usize,
    ) -> (Vec<usize>, Vec<Point>, Vec<Point>) {
        // Starts and slots on a jittered 1.5 m lattice, each drone to a random nearby slot.
        let mut spots: Vec<Point> = (0..n * 2)
            .map(|k| {
                Point::new(
                    1.5 * (k % 4) as f64 + rng.random_range(-0.1..0.1),
                    1.5 * (k / 4) as f64 + rng.random_range(-0.1..0.1),
                    10.0,
                )
            })
            .collect();
        for i in (1..spots.len()).rev() {
            spots.swap(i, rng.random_range(0..=i));
        }
        let from = spots[..n].to_vec();
        let to = spots[n..2 * n].to_vec();
        ((0..n).collect(), from, to)
    }

    #[test]
    fn waves_are_as_few_as_brute_force_finds_and_certified() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(19);
        let (mut solved, mut impossible) = (0, 0);
        for case in 0..160 {
            let n = rng.random_range(2..=5);
            let (drones, from, to) = random_moves(&mut rng, n);
            let moves = Moves {
                drones: &drones,
                from: &from,
                to: &to,
            };
            let threshold = 1.0;
            let truth = brute_force_waves(&moves, threshold);
            match delay(&moves, threshold, &FlightMargin::constant(0.0), false) {
                Ok(waves) => {
                    let stages = wave_stages(&moves, &waves);
                    assert!(
                        certify_stages(&stages, threshold, FlightMargin::constant(0.0))
                            .0
                            .certified,
                        "case {case}"
                    );
                    let got = (
                        waves.iter().max().unwrap() + 1,
                        waves.iter().filter(|&&w| w > 0).count(),
                        waves.iter().sum::<usize>(),
                    );
                    assert_eq!(Some(got), truth, "case {case}: waves {waves:?}");
                    solved += 1;
                }
                Err(e) => {
                    assert!(e.proven, "case {case}: {}", e.reason);
                    assert_eq!(truth, None, "case {case}: {}", e.reason);
                    impossible += 1;
                }
            }
        }
        // Both outcomes are exercised.
        eprintln!("{solved} solved, {impossible} impossible");
        assert!(
            solved > 30 && impossible > 10,
            "{solved} solved, {impossible} impossible"
        );
    }

    #[test]
    fn crossing_moves_are_delayed_and_a_swap_is_lifted() {
        // Two drones whose moves cross at right angles in the middle: one waits.
        let from = [Point::new(0.0, 5.0, 10.0), Point::new(5.0, 0.0, 10.0)];
        let to = [Point::new(10.0, 5.0, 10.0), Point::new(5.0, 10.0, 10.0)];
        let moves = Moves {
            drones: &[0, 1],
            from: &from,
            to: &to,
        };
        assert_eq!(
            delay(&moves, 1.0, &FlightMargin::constant(0.25), false)
                .unwrap()
                .iter()
                .sum::<usize>(),
            1
        );
        // A head-on swap cannot be delayed (each waits on the other's slot)...
        let to = [from[1], from[0]];
        let swap = Moves {
            drones: &[0, 1],
            from: &from,
            to: &to,
        };
        let err = delay(&swap, 1.0, &FlightMargin::constant(0.25), false).unwrap_err();
        assert!(
            err.proven && err.reason.contains("every order"),
            "{}",
            err.reason
        );
        // ... but lifted: one drone climbs 2.5 m above the other and crosses.
        let layers = lift(&swap, 1.0, &FlightMargin::constant(0.25)).unwrap();
        assert_eq!(layers.iter().filter(|&&l| l > 0).count(), 1);
        let (stages, lifts) = layer_stages(&swap, &layers, 2.5);
        assert!((lifts[0].altitude - 12.5).abs() < 1e-12);
        let (c, _) = certify_stages(&stages, 1.0, FlightMargin::constant(0.25));
        assert!(c.certified);
        assert!((c.worst.unwrap().distance - 2.5).abs() < 1e-12);
    }
}
