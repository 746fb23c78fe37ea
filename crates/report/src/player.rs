//! The flight viewer: one self-contained HTML page (inline script and data, nothing fetched)
//! that plays a flight: top and side views, trails, slots, failures where they happened,
//! replans on the timeline, the closest pair with its distance, and D_C so far.
//!
//! The page exposes `window.regroupPlayer` (`duration`, `time`, `play()`, `pause()`, `seek(t)`,
//! `positions()`) so that tests and users can drive it.
//!
//! Encoding, so that 2,000 drones x 60 s stay a few MB: the flight is resampled at
//! [`PlayerOptions::frame_rate_hz`] (default 10 Hz; the page interpolates linearly between
//! frames); each flown drone's first position is given in whole centimetres, and every later
//! coordinate as a one-byte change in centimetres from the previous reconstructed one (-127 to
//! 127), base64-encoded. The encoder carries what a clamped change could not express into the
//! next frames (error feedback), so the error stays within 0.5 cm while drones move less than
//! 1.27 m per frame (12.7 m/s at 10 Hz), and the page is told the largest error actually made
//! (`max_error_m`, shown on the page). 2,000 drones x 60 s x 10 Hz x 3 bytes is 3.6 MB, 4.8 MB
//! in base64.

use std::fmt::Write as _;

use base64::Engine as _;
use regroup_core::spatial::CellGrid;
use regroup_core::{Point, Scenario};
use serde::Serialize;

/// The player's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct PlayerOptions {
    /// Frames per second of flight kept in the page, Hz. Default 10.
    pub frame_rate_hz: f64,
    /// The page's title. Default: the scenario's name.
    pub title: Option<String>,
}

impl Default for PlayerOptions {
    fn default() -> Self {
        PlayerOptions {
            frame_rate_hz: 10.0,
            title: None,
        }
    }
}

/// A flight as the player needs it: sample times, and each flown drone's positions (its list
/// ends when it failed during the flight), with the times of the replans.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlightFrames {
    /// Sample times, s, ascending from 0.
    pub times: Vec<f64>,
    /// The flown drones (0-based) and their positions at `times` (fewer when they left).
    pub drones: Vec<(usize, Vec<Point>)>,
    /// When the plan changed after failures during the flight, s.
    pub replans: Vec<f64>,
    /// The frame rate these frames were kept for ([`FlightFrames::of_trace_at`]), Hz; `None`
    /// when every sample is held. [`player_html`] refuses another rate (it would play between
    /// samples that are not there).
    pub kept_for_hz: Option<f64>,
}

impl FlightFrames {
    /// The frames of a simulated flight.
    pub fn of_trace(trace: &regroup_sim::Trace) -> FlightFrames {
        FlightFrames {
            times: trace.times.clone(),
            drones: trace
                .drones
                .iter()
                .map(|d| (d.drone, d.position.clone()))
                .collect(),
            replans: replans(trace),
            kept_for_hz: None,
        }
    }

    /// The frames of a simulated flight that a player at `frame_rate_hz` reads, and no more: the
    /// samples around each frame's time, the last, and each lost drone's last. Its page is the
    /// same as [`FlightFrames::of_trace`]'s, byte for byte, at that frame rate; why: a report
    /// keeps every planner's flight for its players, and at the simulator's 100 samples a second
    /// 2,700 drones flying a minute are 390 MB of positions each (a 10 Hz player reads a tenth).
    pub fn of_trace_at(trace: &regroup_sim::Trace, frame_rate_hz: f64) -> FlightFrames {
        let drones: Vec<(usize, &[Point])> = trace
            .drones
            .iter()
            .map(|d| (d.drone, d.position.as_slice()))
            .collect();
        FlightFrames {
            replans: replans(trace),
            ..kept_frames(&trace.times, &drones, frame_rate_hz)
        }
    }

    /// [`FlightFrames::of_trace_at`] for frames already held.
    pub fn at_frame_rate(&self, frame_rate_hz: f64) -> FlightFrames {
        let drones: Vec<(usize, &[Point])> = self
            .drones
            .iter()
            .map(|(d, p)| (*d, p.as_slice()))
            .collect();
        FlightFrames {
            replans: self.replans.clone(),
            ..kept_frames(&self.times, &drones, frame_rate_hz)
        }
    }
}

/// When the plan changed after failures during the flight: replans only (a staged plan's next
/// stage, with no failures, is not one).
fn replans(trace: &regroup_sim::Trace) -> Vec<f64> {
    trace
        .phases
        .iter()
        .skip(1)
        .filter(|p| !p.failed.is_empty())
        .map(|p| p.start_s)
        .collect()
}

/// The samples of `times` (and of each drone's positions, a prefix of them) that [`resample`]
/// and [`player_html`] read at `frame_rate_hz`: for each frame the sample at or before it and,
/// where it interpolates, the next; the last sample (the flight's end); each lost drone's last
/// (when it failed). The walk is `resample`'s own, so the kept samples are the ones it picks.
/// A frame rate outside what the player takes keeps everything (the player refuses it anyway).
fn kept_frames(times: &[f64], drones: &[(usize, &[Point])], frame_rate_hz: f64) -> FlightFrames {
    let mut keep = vec![false; times.len()];
    if !(frame_rate_hz.is_finite() && (1.0..=100.0).contains(&frame_rate_hz)) {
        keep.fill(true);
    } else if let Some(&end) = times.last() {
        let frame_dt = 1.0 / frame_rate_hz;
        let frames = (end / frame_dt).floor() as usize + 1;
        let mut sample = 0;
        for f in 0..frames {
            let t = f as f64 * frame_dt;
            while sample + 1 < times.len() && times[sample + 1] <= t + 1e-9 {
                sample += 1;
            }
            keep[sample] = true;
            let next = sample + 1;
            if let Some(&b) = times.get(next) {
                let a = times[sample];
                if b > a && ((t - a) / (b - a)).clamp(0.0, 1.0) > 0.0 {
                    keep[next] = true;
                }
            }
        }
        keep[times.len() - 1] = true;
        for (_, positions) in drones {
            if (1..times.len()).contains(&positions.len()) {
                keep[positions.len() - 1] = true;
            }
        }
    }
    let kept: Vec<usize> = (0..times.len()).filter(|&k| keep[k]).collect();
    FlightFrames {
        times: kept.iter().map(|&k| times[k]).collect(),
        drones: drones
            .iter()
            .map(|(d, positions)| {
                let held = kept.partition_point(|&k| k < positions.len());
                (*d, kept[..held].iter().map(|&k| positions[k]).collect())
            })
            .collect(),
        replans: Vec::new(),
        kept_for_hz: (frame_rate_hz.is_finite() && (1.0..=100.0).contains(&frame_rate_hz))
            .then_some(frame_rate_hz),
    }
}

/// Why the player could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlayerError {
    /// Nothing to play.
    #[error("the flight has no samples")]
    Empty,
    /// A parameter out of range.
    #[error("{0}")]
    Invalid(String),
}

#[derive(Serialize)]
struct Data<'a> {
    title: &'a str,
    drone_count: usize,
    drone_radius: f64,
    frame_dt: f64,
    frames: usize,
    duration: f64,
    flown: Vec<usize>,
    first_cm: Vec<[i64; 3]>,
    deltas: String,
    frames_flown: Vec<usize>,
    max_error_m: f64,
    slots: Vec<[f64; 3]>,
    failed_at_start: Vec<usize>,
    /// Where the drones that failed before the flight were, by `failed_at_start`.
    failed_at_start_positions: Vec<[f64; 3]>,
    failures: Vec<Failure>,
    replans: Vec<f64>,
    /// Per frame: the closest flying pair `[a, b, distance]` (drone indices), or null.
    closest: Vec<Option<(usize, usize, f64)>>,
}

#[derive(Serialize)]
struct Failure {
    drone: usize,
    t: f64,
    position: [f64; 3],
}

/// The resampled positions: per frame, per flown drone (None once it has left).
fn resample(flight: &FlightFrames, frame_dt: f64) -> (usize, Vec<Vec<Option<Point>>>) {
    let end = *flight.times.last().unwrap_or(&0.0);
    let frames = (end / frame_dt).floor() as usize + 1;
    let mut out = vec![vec![None; flight.drones.len()]; frames];
    let mut sample = 0;
    for (f, row) in out.iter_mut().enumerate() {
        let t = f as f64 * frame_dt;
        while sample + 1 < flight.times.len() && flight.times[sample + 1] <= t + 1e-9 {
            sample += 1;
        }
        // Linear between the samples around t (a frame rate that is no divisor of the sample
        // rate falls between samples).
        let next = sample + 1;
        let w = match (flight.times.get(sample), flight.times.get(next)) {
            (Some(&a), Some(&b)) if b > a => ((t - a) / (b - a)).clamp(0.0, 1.0),
            _ => 0.0,
        };
        for (j, (_, positions)) in flight.drones.iter().enumerate() {
            row[j] = positions.get(sample).map(|&p| match positions.get(next) {
                Some(&q) if w > 0.0 => p + (q - p) * w,
                _ => p,
            });
        }
    }
    (frames, out)
}

/// The closest pair of `points` (index into them), by a cell grid: O(n) for spread drones.
fn closest_pair(points: &[(usize, Point)], radius_hint: f64) -> Option<(usize, usize, f64)> {
    if points.len() < 2 {
        return None;
    }
    let only: Vec<Point> = points.iter().map(|p| p.1).collect();
    let mut cell = radius_hint.max(1e-3);
    loop {
        let grid = CellGrid::new(&only, cell);
        let mut best: Option<(usize, usize, f64)> = None;
        for (i, p) in only.iter().enumerate() {
            grid.for_each_near(p, cell, |j| {
                if j > i {
                    let d = (only[j] - p).norm();
                    if best.is_none_or(|b| d < b.2) {
                        best = Some((points[i].0, points[j].0, d));
                    }
                }
            });
        }
        if let Some(b) = best
            && b.2 <= cell
        {
            return Some(b);
        }
        cell *= 4.0;
    }
}

/// The player page for `flight` of `scenario`.
pub fn player_html(
    scenario: &Scenario,
    flight: &FlightFrames,
    options: &PlayerOptions,
) -> Result<String, PlayerError> {
    if !(options.frame_rate_hz.is_finite() && (1.0..=100.0).contains(&options.frame_rate_hz)) {
        return Err(PlayerError::Invalid(format!(
            "the frame rate must be 1 to 100 frames per second, not {}",
            options.frame_rate_hz
        )));
    }
    #[allow(clippy::float_cmp)] // the rate asked for is the very number the frames were kept at
    if let Some(kept) = flight.kept_for_hz
        && kept != options.frame_rate_hz
    {
        return Err(PlayerError::Invalid(format!(
            "the flight's frames were kept for a {kept} Hz player, not {} Hz",
            options.frame_rate_hz
        )));
    }
    if flight.times.is_empty() {
        return Err(PlayerError::Empty);
    }
    let frame_dt = 1.0 / options.frame_rate_hz;
    let (frames, positions) = resample(flight, frame_dt);
    let flown: Vec<usize> = flight.drones.iter().map(|d| d.0).collect();
    let cm = |v: f64| (v * 100.0).round() as i64;
    let first_cm: Vec<[i64; 3]> = positions[0]
        .iter()
        .map(|p| {
            let p = p.unwrap_or_else(Point::zeros);
            [cm(p.x), cm(p.y), cm(p.z)]
        })
        .collect();
    let mut reconstructed = first_cm.clone();
    let mut max_error: f64 = 0.0;
    for (j, p) in positions[0].iter().enumerate() {
        if let Some(p) = p {
            for (c, v) in [p.x, p.y, p.z].into_iter().enumerate() {
                max_error = max_error.max((reconstructed[j][c] as f64 / 100.0 - v).abs());
            }
        }
    }
    let mut bytes = Vec::with_capacity(frames.saturating_sub(1) * flown.len() * 3);
    for row in positions.iter().skip(1) {
        for (j, p) in row.iter().enumerate() {
            let Some(p) = p else {
                bytes.extend([0u8; 3]);
                continue;
            };
            for (c, v) in [p.x, p.y, p.z].into_iter().enumerate() {
                let change = (cm(v) - reconstructed[j][c]).clamp(-127, 127);
                reconstructed[j][c] += change;
                bytes.push(change as i8 as u8);
                max_error = max_error.max((reconstructed[j][c] as f64 / 100.0 - v).abs());
            }
        }
    }
    let frames_flown: Vec<usize> = (0..flown.len())
        .map(|j| positions.iter().take_while(|row| row[j].is_some()).count())
        .collect();
    let closest = positions
        .iter()
        .map(|row| {
            let flying: Vec<(usize, Point)> = row
                .iter()
                .enumerate()
                .filter_map(|(j, p)| p.map(|p| (flown[j], p)))
                .collect();
            closest_pair(&flying, 4.0 * scenario.drone_radius())
        })
        .collect();
    let failures = flight
        .drones
        .iter()
        .filter(|(_, p)| p.len() < flight.times.len())
        .filter_map(|(drone, p)| {
            let last = p.last()?;
            Some(Failure {
                drone: *drone,
                t: flight.times[p.len().saturating_sub(1)],
                position: [last.x, last.y, last.z],
            })
        })
        .collect();
    let title = options
        .title
        .clone()
        .unwrap_or_else(|| scenario.name().to_owned());
    let data = Data {
        title: &title,
        drone_count: scenario.drone_count(),
        drone_radius: scenario.drone_radius(),
        frame_dt,
        frames,
        duration: (frames - 1) as f64 * frame_dt,
        flown,
        first_cm,
        deltas: base64::engine::general_purpose::STANDARD.encode(&bytes),
        frames_flown,
        max_error_m: max_error,
        slots: scenario
            .formation()
            .slots()
            .iter()
            .map(|s| [s.x, s.y, s.z])
            .collect(),
        failed_at_start: scenario.failed().to_vec(),
        failed_at_start_positions: scenario
            .failed()
            .iter()
            .map(|&d| {
                let p = scenario.positions()[d];
                [p.x, p.y, p.z]
            })
            .collect(),
        failures,
        replans: flight.replans.clone(),
        closest,
    };
    let json = serde_json::to_string(&data).map_err(|e| PlayerError::Invalid(e.to_string()))?;
    // `</` cannot appear inside the script element; JSON allows escaping the slash.
    let json = json.replace("</", "<\\/");
    let mut page = String::with_capacity(json.len() + PLAYER_JS.len() + 4096);
    let _ = write!(
        page,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <title>{} - regroup flight</title>\n<style>{}</style></head>\n<body>\n{}\n\
         <script type=\"application/json\" id=\"regroup-data\">{}</script>\n\
         <script>{}</script>\n</body></html>\n",
        escape(&title),
        PLAYER_CSS,
        PLAYER_BODY,
        json,
        PLAYER_JS
    );
    Ok(page)
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const PLAYER_CSS: &str = include_str!("../assets/player.css");
const PLAYER_BODY: &str = include_str!("../assets/player.html");
const PLAYER_JS: &str = include_str!("../assets/player.js");

#[cfg(test)]
mod tests {
    use super::*;

    /// An independent decoder of the page's data (as the page's script decodes it).
    fn decode(page: &str) -> (serde_json::Value, Vec<Vec<Option<[f64; 3]>>>) {
        let start = page.find("id=\"regroup-data\">").unwrap() + "id=\"regroup-data\">".len();
        let end = start + page[start..].find("</script>").unwrap();
        let data: serde_json::Value = serde_json::from_str(&page[start..end]).unwrap();
        let frames = data["frames"].as_u64().unwrap() as usize;
        let flown = data["flown"].as_array().unwrap().len();
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(data["deltas"].as_str().unwrap())
            .unwrap();
        let mut current: Vec<[i64; 3]> = data["first_cm"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| {
                let a = v.as_array().unwrap();
                [
                    a[0].as_i64().unwrap(),
                    a[1].as_i64().unwrap(),
                    a[2].as_i64().unwrap(),
                ]
            })
            .collect();
        let flown_frames: Vec<usize> = data["frames_flown"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap() as usize)
            .collect();
        let mut out = Vec::new();
        for f in 0..frames {
            if f > 0 {
                for (j, c) in current.iter_mut().enumerate() {
                    for (k, v) in c.iter_mut().enumerate() {
                        *v += i64::from(bytes[((f - 1) * flown + j) * 3 + k] as i8);
                    }
                }
            }
            out.push(
                (0..flown)
                    .map(|j| (f < flown_frames[j]).then(|| current[j].map(|v| v as f64 / 100.0)))
                    .collect(),
            );
        }
        (data, out)
    }

    #[test]
    fn the_encoded_flight_decodes_to_the_trace_within_half_a_centimetre() {
        use regroup_plan::Planner;
        let scenario = regroup_core::load("paper-s3-c2").unwrap();
        let plan = regroup_plan::PlannerKind::Capt
            .with_defaults()
            .plan(&scenario, regroup_plan::FillPolicy::First)
            .unwrap();
        let params = regroup_sim::SimParams::default();
        let trace = regroup_mission::simulate(&scenario, &plan, &params).unwrap();
        let flight = FlightFrames::of_trace(&trace);
        let page = player_html(&scenario, &flight, &PlayerOptions::default()).unwrap();
        let (data, decoded) = decode(&page);
        let every = (params.sample_rate_hz / 10.0).round() as usize; // 100 Hz -> 10 Hz
        let mut worst: f64 = 0.0;
        for (f, row) in decoded.iter().enumerate() {
            for (j, p) in row.iter().enumerate() {
                let truth = trace.drones[j].position[f * every];
                let p = p.unwrap();
                worst = worst.max((Point::new(p[0], p[1], p[2]) - truth).amax());
            }
        }
        assert!(worst <= 0.005 + 1e-9, "worst error {worst} m");
        assert!((data["max_error_m"].as_f64().unwrap() - worst).abs() < 1e-9);
        // The closest pair of the first frame, against every pair.
        let first: Vec<Point> = trace.drones.iter().map(|d| d.position[0]).collect();
        let mut best = f64::INFINITY;
        for i in 0..first.len() {
            for j in i + 1..first.len() {
                best = best.min((first[i] - first[j]).norm());
            }
        }
        let c = data["closest"][0].as_array().unwrap();
        assert!((c[2].as_f64().unwrap() - best).abs() < 1e-12);
    }

    #[test]
    fn the_frames_a_player_reads_give_the_same_page_as_the_whole_flight() {
        use regroup_plan::Planner;
        // A real flight, 100 samples a second, read at 10 Hz (the report's player).
        let scenario = regroup_core::load("paper-s3-c2").unwrap();
        let plan = regroup_plan::PlannerKind::Capt
            .with_defaults()
            .plan(&scenario, regroup_plan::FillPolicy::First)
            .unwrap();
        let trace = regroup_mission::simulate(&scenario, &plan, &regroup_sim::SimParams::default())
            .unwrap();
        let whole = FlightFrames::of_trace(&trace);
        let kept = FlightFrames::of_trace_at(&trace, 10.0);
        let options = PlayerOptions::default();
        assert_eq!(
            player_html(&scenario, &whole, &options).unwrap(),
            player_html(&scenario, &kept, &options).unwrap()
        );
        let frames = (trace.times.last().unwrap() * 10.0).floor() as usize + 1;
        // (Where a frame's time and a sample's differ in the last bit the next one is kept too.)
        assert!(
            kept.times.len() <= 2 * frames + 1,
            "{} samples kept",
            kept.times.len()
        );
        assert!(4 * kept.times.len() < whole.times.len());
        // Frames kept for 10 Hz cannot make a page at another rate.
        let at_five = PlayerOptions {
            frame_rate_hz: 5.0,
            ..PlayerOptions::default()
        };
        assert!(matches!(
            player_html(&scenario, &kept, &at_five),
            Err(PlayerError::Invalid(_))
        ));
        // Irregular samples, a drone lost in flight, and frame rates that fall between samples.
        let times: Vec<f64> = (0..400)
            .map(|k| f64::from(k) * 0.013 + 0.004 * f64::from(k % 3))
            .collect();
        let path = |k: usize, j: f64| Point::new(j + (k as f64 * 0.07).sin(), 0.3 * k as f64, 10.0);
        let flight = FlightFrames {
            drones: vec![
                (0, (0..times.len()).map(|k| path(k, 0.0)).collect()),
                (3, (0..137).map(|k| path(k, 4.0)).collect()),
                (5, (0..1).map(|k| path(k, 8.0)).collect()),
            ],
            times,
            replans: vec![1.78],
            kept_for_hz: None,
        };
        for rate in [1.0, 3.3, 7.0, 10.0, 25.0, 100.0] {
            let options = PlayerOptions {
                frame_rate_hz: rate,
                ..PlayerOptions::default()
            };
            let kept = flight.at_frame_rate(rate);
            assert!(kept.times.len() < flight.times.len() || rate >= 50.0);
            assert_eq!(
                player_html(&scenario, &flight, &options).unwrap(),
                player_html(&scenario, &kept, &options).unwrap(),
                "{rate} Hz"
            );
        }
    }

    #[test]
    fn a_drone_lost_in_flight_ends_where_it_failed() {
        let flight = FlightFrames {
            times: (0..=30).map(|k| f64::from(k) * 0.1).collect(),
            drones: vec![
                (
                    0,
                    (0..=30)
                        .map(|k| Point::new(f64::from(k) * 0.1, 0.0, 10.0))
                        .collect(),
                ),
                (1, (0..=12).map(|_| Point::new(0.0, 5.0, 10.0)).collect()),
            ],
            replans: vec![1.2],
            kept_for_hz: None,
        };
        let scenario = regroup_core::load("paper-s1-c1").unwrap();
        let page = player_html(&scenario, &flight, &PlayerOptions::default()).unwrap();
        let (data, decoded) = decode(&page);
        assert_eq!(data["frames"], 31);
        assert_eq!(data["frames_flown"][1], 13);
        assert!(decoded[13][1].is_none() && decoded[12][1].is_some());
        assert!((data["failures"][0]["t"].as_f64().unwrap() - 1.2).abs() < 1e-12);
        assert_eq!(data["replans"][0], 1.2);
        assert!(
            !page.contains("http://") && !page.contains("https://"),
            "nothing fetched"
        );
    }
}
