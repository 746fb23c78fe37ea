//! The live world: vehicles over MAVLink/UDP, as a [`World`] for the mission's supervisor.

use std::io::{self, Write};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use regroup_core::{Point, Scenario};
use regroup_mission::{Advance, Decision, Detection, LostVehicle, MissionError, Until, World};
use regroup_sim::{DroneSnapshot, Leg, Timing};
use serde_json::{Value, json};

use crate::fleet::{Endpoint, Fleet, FleetNote};
use crate::frame::{Damage, Frame, decode_datagram, encode};
use crate::messages::{self, BRIDGE_COMPONENT_ID, BRIDGE_SYSTEM_ID};

/// How near its leg's end a vehicle must be for a stage of a staged plan to count as done, m:
/// two vehicles this far from where the next stage's certificate assumes lose at most 4 cm of
/// the least flight margin (0.05 m, kept by pairs moving in step), which leaves the 0.007 m
/// such pairs were measured to lose in flight (docs/SAFETY.md).
pub const REST_DISTANCE_M: f64 = 0.02;

/// How slow it must be, m/s.
pub const REST_SPEED_M_S: f64 = 0.1;

/// The bridge's parameters (`regroup live`'s flags).
#[derive(Debug, Clone)]
pub struct LiveParams {
    /// The UDP addresses to listen on (`--connect udpin:HOST:PORT`, one or more).
    pub listen: Vec<SocketAddr>,
    /// A vehicle whose heartbeat or position has been missing this long has failed, s.
    /// Default 1.5.
    pub heartbeat_timeout_s: f64,
    /// Setpoints per second to each vehicle, Hz. Default 20.
    pub rate_hz: f64,
    /// End the run after this long, s (`None`: until stopped).
    pub duration_s: Option<f64>,
    /// How long to wait at the start for every vehicle's heartbeat and position, s. Default 30.
    pub wait_s: f64,
    /// Plan and log, but send no setpoints (the bridge's heartbeat is still sent).
    pub dry_run: bool,
    /// A vehicle has arrived when it is this close to its slot, m. Default 0.3.
    pub arrival_tolerance_m: f64,
    /// What becomes of vehicles that are no longer commanded. Default
    /// [`LostVehicles::Obstacles`].
    pub lost_vehicles: LostVehicles,
}

/// What the bridge assumes of a vehicle it no longer commands (declared failed, or failed in
/// the scenario) once it has heard its position.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LostVehicles {
    /// It may still be in the air where it last reported: no plan passes within 2 r_d and
    /// the flight margin of that position, and the swarm holds where it is instead.
    #[default]
    Obstacles,
    /// It has left the sky (landed, or fallen clear): plans ignore it (the paper's
    /// assumption, and the simulator's).
    Gone,
}

impl LiveParams {
    /// Listening on `listen`, every other parameter at its default.
    pub fn new(listen: Vec<SocketAddr>) -> Self {
        LiveParams {
            listen,
            heartbeat_timeout_s: 1.5,
            rate_hz: 20.0,
            duration_s: None,
            wait_s: 30.0,
            dry_run: false,
            arrival_tolerance_m: 0.3,
            lost_vehicles: LostVehicles::Obstacles,
        }
    }

    /// An error naming the first parameter out of its range.
    pub fn validate(&self) -> Result<(), LiveError> {
        let bad = |parameter: &'static str, reason: String| {
            Err(LiveError::InvalidParameter { parameter, reason })
        };
        if self.listen.is_empty() {
            return bad(
                "connect",
                "give at least one --connect udpin:HOST:PORT".into(),
            );
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if !positive(self.heartbeat_timeout_s) {
            return bad(
                "heartbeat-timeout",
                format!(
                    "must be a positive number of seconds, not {}",
                    self.heartbeat_timeout_s
                ),
            );
        }
        if !(self.rate_hz.is_finite() && (1.0..=1000.0).contains(&self.rate_hz)) {
            return bad(
                "rate",
                format!(
                    "must be 1 to 1000 setpoints per second, not {}",
                    self.rate_hz
                ),
            );
        }
        if let Some(d) = self.duration_s
            && !positive(d)
        {
            return bad(
                "duration",
                format!("must be a positive number of seconds, not {d}"),
            );
        }
        if !positive(self.wait_s) {
            return bad(
                "wait",
                format!("must be a positive number of seconds, not {}", self.wait_s),
            );
        }
        if !positive(self.arrival_tolerance_m) {
            return bad(
                "arrival-tolerance",
                format!(
                    "must be a positive number of metres, not {}",
                    self.arrival_tolerance_m
                ),
            );
        }
        Ok(())
    }
}

/// `udpin:HOST:PORT` as the address to listen on.
pub fn parse_connect(text: &str) -> Result<SocketAddr, String> {
    let Some(rest) = text.strip_prefix("udpin:") else {
        return Err(format!(
            "`{text}`: only udpin:HOST:PORT is supported (listen for vehicles, or for a \
             mavlink-router endpoint, on this address), e.g. udpin:0.0.0.0:14550"
        ));
    };
    use std::net::ToSocketAddrs;
    if rest.contains(',') {
        return Err(format!(
            "`{text}`: one address per --connect (repeat the flag for several), e.g. \
             --connect udpin:0.0.0.0:14550 --connect udpin:0.0.0.0:14551"
        ));
    }
    if !rest.contains(':') {
        return Err(format!(
            "`{text}`: give the host and the port, udpin:HOST:PORT, e.g. udpin:0.0.0.0:{rest} \
             (every interface) or udpin:127.0.0.1:{rest}"
        ));
    }
    rest.to_socket_addrs()
        .map_err(|e| format!("`{text}`: {e}"))?
        .next()
        .ok_or_else(|| format!("`{text}`: the host has no address"))
}

/// Why the live bridge stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LiveError {
    /// A parameter out of its range.
    #[error("--{parameter} {reason}")]
    InvalidParameter {
        /// The flag.
        parameter: &'static str,
        /// Why.
        reason: String,
    },
    /// The scenario cannot be flown live.
    #[error("{0}")]
    Scenario(String),
    /// A listening address could not be bound.
    #[error("cannot listen on udpin:{address}")]
    Bind {
        /// The address.
        address: SocketAddr,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// The log could not be written.
    #[error("cannot write the log {}", .path.display())]
    Log {
        /// The log's path.
        path: PathBuf,
        /// Why.
        #[source]
        source: io::Error,
    },
    /// Not every vehicle was heard from within `--wait`.
    #[error(
        "waited {waited_s} s (--wait) without hearing from every vehicle: {missing}; check \
         that they send HEARTBEAT and LOCAL_POSITION_NED to this address, with the system ids \
         of the scenario (drone k is system id k unless its [vehicles] table says otherwise)"
    )]
    Wait {
        /// How long, s.
        waited_s: f64,
        /// Who was missing, in words.
        missing: String,
    },
    /// Stopped (Ctrl-C) before the mission began.
    #[error("stopped before every vehicle was heard from")]
    Stopped,
    /// A socket failed.
    #[error("network")]
    Io(#[from] io::Error),
}

impl LiveError {
    /// Whether the error is about what the user asked for (flags, scenario, addresses, missing
    /// vehicles) rather than a failure inside regroup.
    pub fn is_input_error(&self) -> bool {
        !matches!(self, LiveError::Io(_))
    }
}

impl From<LiveError> for MissionError {
    fn from(e: LiveError) -> MissionError {
        MissionError::World(Box::new(e))
    }
}

/// The run's JSON-lines log: one object per event, each with `t` (s since the bridge started)
/// and `event`, written and flushed as it happens (a live log is read while it grows, and
/// kept if the bridge is killed).
struct EventLog {
    out: Option<(PathBuf, io::BufWriter<std::fs::File>)>,
}

impl EventLog {
    fn create(path: Option<&Path>) -> Result<EventLog, LiveError> {
        let out = match path {
            None => None,
            Some(path) => {
                let file = std::fs::File::create(path).map_err(|source| LiveError::Log {
                    path: path.to_owned(),
                    source,
                })?;
                Some((path.to_owned(), io::BufWriter::new(file)))
            }
        };
        Ok(EventLog { out })
    }

    fn write(&mut self, t_s: f64, event: &str, fields: &[(&str, Value)]) -> Result<(), LiveError> {
        let Some((path, out)) = &mut self.out else {
            return Ok(());
        };
        let mut line = format!(
            "{{\"t\":{},\"event\":{}",
            json!(round_us(t_s)),
            json!(event)
        );
        for (key, value) in fields {
            line.push_str(&format!(",{}:{}", json!(key), value));
        }
        line.push_str("}\n");
        out.write_all(line.as_bytes())
            .and_then(|()| out.flush())
            .map_err(|source| LiveError::Log {
                path: path.clone(),
                source,
            })
    }
}

/// The run's flight record (`regroup live --trace FILE.csv`): every vehicle whose position is
/// known, [`RECORD_HZ`] times a second, as it last reported it, one CSV row per vehicle and
/// sample, written and flushed as it goes (as the log).
struct FlightRecord {
    out: Option<(PathBuf, io::BufWriter<std::fs::File>)>,
    next_s: f64,
}

/// Rounds of setpoints in the hold sent when a run ends mid-move.
const FINAL_HOLD_ROUNDS: usize = 3;

/// Samples per second of the flight record.
pub const RECORD_HZ: f64 = 10.0;

/// The flight record's header: time since the bridge started (s), the drone (1-based), its
/// last reported position and velocity in the scenario's frame (m, m/s; z up), how old that
/// report is (s), and whether the bridge commands it.
const RECORD_HEADER: &str = "time_s,drone,x,y,z,vx,vy,vz,report_age_s,status\n";

impl FlightRecord {
    fn create(path: &Path) -> Result<FlightRecord, LiveError> {
        let error = |source| LiveError::Log {
            path: path.to_owned(),
            source,
        };
        let file = std::fs::File::create(path).map_err(error)?;
        let mut out = io::BufWriter::new(file);
        out.write_all(RECORD_HEADER.as_bytes())
            .and_then(|()| out.flush())
            .map_err(error)?;
        Ok(FlightRecord {
            out: Some((path.to_owned(), out)),
            next_s: 0.0,
        })
    }
}

/// Seconds to the microsecond (the log's resolution).
fn round_us(t_s: f64) -> f64 {
    (t_s * 1e6).round() / 1e6
}

/// Counts of the run's traffic, for the log and the status line.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Traffic {
    /// Datagrams received.
    pub datagrams: u64,
    /// Good frames decoded.
    pub frames: u64,
    /// What decoding dropped.
    pub damage: Damage,
    /// Rounds of setpoints sent (one setpoint to every commanded vehicle each).
    pub setpoint_rounds: u64,
    /// Setpoint messages sent.
    pub setpoints: u64,
    /// Rounds that started more than one period late (the loop fell behind).
    pub late_rounds: u64,
    /// Bridge heartbeats sent (one per known vehicle address per second).
    pub heartbeats: u64,
}

/// What the status line shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status {
    /// s since the bridge started.
    pub t_s: f64,
    /// Vehicles flying.
    pub flying: usize,
    /// Vehicles declared failed or failed in the scenario.
    pub failed: usize,
    /// Plans made.
    pub plans: usize,
    /// Whether every vehicle has arrived at its slot under the current plan.
    pub arrived: bool,
    /// The traffic so far.
    pub traffic: Traffic,
}

/// The bad-traffic counts: decoding's and the fleet's.
type Problems = (Damage, crate::fleet::Ignored);

/// What the bridge is streaming.
struct Command {
    legs: Vec<Leg>,
    timing: Timing,
    /// When it began, s.
    start_s: f64,
    /// Whether it is a plan (an `arrived` event is due) rather than a hold.
    awaiting_arrival: bool,
}

/// Most datagrams read from one socket before the loop sees to its timers (a flood must not
/// starve the setpoints).
const DATAGRAMS_PER_TURN: usize = 2048;
/// The loop's longest sleep, s: how late a datagram may be read.
const POLL_S: f64 = 0.001;
/// How often the traffic counts go to the log when they change, s.
const TRAFFIC_LOG_S: f64 = 5.0;

/// The live world: vehicles of a scenario over MAVLink/UDP.
pub struct LiveWorld {
    params: LiveParams,
    sockets: Vec<UdpSocket>,
    fleet: Fleet,
    system_ids: Vec<u8>,
    /// The scenario's frame on the Earth, when it has an origin (global messages).
    geodetic: Option<messages::Geodetic>,
    started: Instant,
    log: EventLog,
    record: FlightRecord,
    /// The end of the leg each drone was last sent (where a vehicle whose reports stopped may
    /// have flown on to).
    last_leg_end: Vec<Option<Point>>,
    stop: Arc<AtomicBool>,
    command: Option<Command>,
    next_heartbeat_s: f64,
    next_setpoint_s: f64,
    next_traffic_log_s: f64,
    /// The bad-traffic counts last written to the log.
    logged_problems: Problems,
    /// A log write that failed inside a hook (which cannot return it): returned next turn.
    pending: Option<LiveError>,
    sequence: u8,
    traffic: Traffic,
    plans: usize,
    next_status_s: f64,
    status: Box<dyn FnMut(&Status)>,
    events: Box<dyn FnMut(&str)>,
    buffer: Vec<u8>,
    frames: Vec<Frame>,
    notes: Vec<FleetNote>,
}

impl LiveWorld {
    /// Listens on `params.listen`, writes the log to `log` (if given), and waits (up to
    /// `params.wait_s`) for a heartbeat and a position from every drone of `scenario` that has
    /// not failed in it. `stop` set (Ctrl-C) ends the run. Returns the world, with every
    /// vehicle's position known; nothing has been commanded yet.
    pub fn connect(
        scenario: &Scenario,
        params: &LiveParams,
        log: Option<&Path>,
        stop: Arc<AtomicBool>,
    ) -> Result<LiveWorld, LiveError> {
        Self::connect_reporting(scenario, params, log, stop, &mut |_| {}, &mut |_| {})
    }

    /// [`LiveWorld::connect`], calling `listening` once with the addresses its sockets are bound
    /// to (a port 0 is the port the system chose), and `waiting` with the drones not yet heard
    /// from (with both a heartbeat and a position) at each turn of the wait: for a progress line.
    pub fn connect_reporting(
        scenario: &Scenario,
        params: &LiveParams,
        log: Option<&Path>,
        stop: Arc<AtomicBool>,
        listening: &mut dyn FnMut(&[SocketAddr]),
        waiting: &mut dyn FnMut(&[usize]),
    ) -> Result<LiveWorld, LiveError> {
        params.validate()?;
        let system_ids = system_ids_of(scenario)?;
        if !scenario.events().is_empty() {
            return Err(LiveError::Scenario(format!(
                "{} has scripted [[failure.events]]: those are for `regroup simulate`; a live \
                 run detects its failures",
                scenario.name()
            )));
        }
        let mut sockets = Vec::new();
        for &address in &params.listen {
            let socket =
                UdpSocket::bind(address).map_err(|source| LiveError::Bind { address, source })?;
            socket.set_nonblocking(true)?;
            sockets.push(socket);
        }
        let bound: Vec<SocketAddr> = sockets
            .iter()
            .zip(&params.listen)
            .map(|(s, &asked)| s.local_addr().unwrap_or(asked))
            .collect();
        listening(&bound);
        let flying: Vec<bool> = (0..scenario.drone_count())
            .map(|d| !scenario.is_failed(d))
            .collect();
        let mut world = LiveWorld {
            params: params.clone(),
            sockets,
            fleet: Fleet::new(&system_ids, &flying, params.heartbeat_timeout_s),
            system_ids,
            geodetic: scenario.geodetic_origin().map(messages::Geodetic::at),
            started: Instant::now(),
            log: EventLog::create(log)?,
            last_leg_end: vec![None; scenario.drone_count()],
            record: FlightRecord {
                out: None,
                next_s: 0.0,
            },
            stop,
            command: None,
            next_heartbeat_s: 0.0,
            next_setpoint_s: 0.0,
            next_traffic_log_s: TRAFFIC_LOG_S,
            logged_problems: Problems::default(),
            pending: None,
            sequence: 0,
            traffic: Traffic::default(),
            plans: 0,
            next_status_s: 0.0,
            status: Box::new(|_| {}),
            events: Box::new(|_| {}),
            buffer: vec![0; 65536],
            frames: Vec::new(),
            notes: Vec::new(),
        };
        let listen: Vec<String> = params.listen.iter().map(|a| format!("udpin:{a}")).collect();
        world.log.write(
            0.0,
            "start",
            &[
                ("scenario", json!(scenario.name())),
                ("listen", json!(listen)),
                ("vehicles", json!(flying.iter().filter(|&&f| f).count())),
                ("dry_run", json!(params.dry_run)),
                (
                    "frame",
                    json!(if scenario.geodetic_origin().is_some() {
                        "global (GLOBAL_POSITION_INT in, SET_POSITION_TARGET_GLOBAL_INT out)"
                    } else {
                        "local NED (LOCAL_POSITION_NED in, SET_POSITION_TARGET_LOCAL_NED out)"
                    }),
                ),
            ],
        )?;
        // A run shorter than the wait ends with it.
        let wait_s = params
            .duration_s
            .map_or(params.wait_s, |d| d.min(params.wait_s));
        let failed = loop {
            if let Err(e) = world.turn() {
                break e;
            }
            let missing = world.fleet.not_ready();
            if missing.is_empty() {
                return Ok(world);
            }
            waiting(&missing);
            if world.stop.load(Ordering::Relaxed) {
                break LiveError::Stopped;
            }
            let now = world.now();
            if now >= wait_s {
                break LiveError::Wait {
                    waited_s: wait_s,
                    missing: world.missing_in_words(&missing),
                };
            }
            world.show_status();
            world.sleep_until(now + POLL_S);
        };
        // The log says how the run ended, even when it never began.
        let reason = match failed {
            LiveError::Stopped => "interrupted",
            LiveError::Wait { .. } => "vehicles_missing",
            _ => "error",
        };
        let _ = world.finish(reason);
        Err(failed)
    }

    /// Records every vehicle's reported position and velocity to `path` (CSV, [`RECORD_HZ`]
    /// samples a second from now on; `regroup live --trace`).
    pub fn record_to(&mut self, path: &Path) -> Result<(), LiveError> {
        self.record = FlightRecord::create(path)?;
        Ok(())
    }

    /// Calls `status` with the bridge's state about four times a second (a live status line).
    pub fn with_status(mut self, status: impl FnMut(&Status) + 'static) -> Self {
        self.status = Box::new(status);
        self
    }

    /// Calls `events` with one line of text for each event an operator must see at once: a
    /// vehicle seen, a failure detected, a plan, a hold, an id conflict, arrival.
    pub fn with_events(mut self, events: impl FnMut(&str) + 'static) -> Self {
        self.events = Box::new(events);
        self
    }

    /// The traffic so far.
    pub fn traffic(&self) -> Traffic {
        self.traffic
    }

    /// The flying vehicles (drones, 0-based) whose last heartbeat says they are not armed.
    pub fn unarmed(&self) -> Vec<usize> {
        self.fleet
            .vehicles()
            .iter()
            .enumerate()
            .filter(|(_, v)| v.flying && !v.declared && v.armed == Some(false))
            .map(|(drone, _)| drone)
            .collect()
    }

    /// How many vehicles the detector has declared failed so far.
    pub fn failures_detected(&self) -> usize {
        self.fleet.vehicles().iter().filter(|v| v.declared).count()
    }

    /// Writes the last log line (`end`, with the traffic counts) for `reason`. A run that ends
    /// while the vehicles move (Ctrl-C, `--duration`, an error) first sends one last round of
    /// setpoints holding each where it last reported, at rest: its last setpoint would carry
    /// the reference's velocity, and the vehicle fly on past it.
    pub fn finish(&mut self, reason: &str) -> Result<(), LiveError> {
        // The `end` line is written even if the hold could not be sent.
        let held = self.hold_if_moving();
        let t = self.now();
        let fields = self.traffic_fields();
        self.log.write(
            t,
            "end",
            &[
                ("reason", json!(reason)),
                ("traffic", Value::Object(fields)),
            ],
        )?;
        held
    }

    fn now(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// If a plan's profile is still running: every commanded vehicle told to stay where it
    /// last reported, at rest (one round of setpoints), and a `hold` line in the log.
    fn hold_if_moving(&mut self) -> Result<(), LiveError> {
        let now = self.now();
        let Some(command) = &self.command else {
            return Ok(());
        };
        if now - command.start_s >= command.timing.duration {
            // Holding, or the profile has ended: the last setpoint is at rest already.
            return Ok(());
        }
        let vehicles = self.fleet.vehicles();
        let legs: Vec<Leg> = command
            .legs
            .iter()
            .filter_map(|l| {
                let (p, _) = vehicles.get(l.drone)?.state?;
                Some(Leg {
                    drone: l.drone,
                    slot: l.slot,
                    from: p,
                    to: p,
                })
            })
            .collect();
        if legs.is_empty() {
            return Ok(());
        }
        self.command = Some(Command {
            legs,
            timing: Timing::new(regroup_sim::ReferenceKind::Step, 0.0),
            start_s: now,
            awaiting_arrival: false,
        });
        // A few rounds, 50 ms apart: UDP may lose one.
        for round in 0..FINAL_HOLD_ROUNDS {
            if round > 0 {
                std::thread::sleep(Duration::from_millis(50));
            }
            let t = self.now();
            self.send_setpoints(t)?;
        }
        self.log.write(
            now,
            "hold",
            &[
                (
                    "reason",
                    json!(
                        "the run ended while the vehicles moved: each told to stay where it \
                         last reported, at rest"
                    ),
                ),
                ("sent", json!(!self.params.dry_run)),
            ],
        )
    }

    fn missing_in_words(&self, missing: &[usize]) -> String {
        let v = self.fleet.vehicles();
        let list = |f: &dyn Fn(usize) -> bool| {
            missing
                .iter()
                .filter(|&&d| f(d))
                .map(|&d| format!("drone {} (system id {})", d + 1, v[d].system_id))
                .collect::<Vec<_>>()
        };
        let silent = list(&|d| v[d].last_heartbeat_s.is_none());
        let no_position = list(&|d| {
            v[d].last_heartbeat_s.is_some()
                && v[d].state.is_none()
                && v[d].not_finite_positions == 0
        });
        let only_nan = list(&|d| v[d].state.is_none() && v[d].not_finite_positions > 0);
        let mut parts = Vec::new();
        if !silent.is_empty() {
            parts.push(format!("no heartbeat from {}", silent.join(", ")));
        }
        if !no_position.is_empty() {
            parts.push(format!(
                "no {} from {}",
                if self.geodetic.is_some() {
                    "GLOBAL_POSITION_INT (the scenario has an origin)"
                } else {
                    "LOCAL_POSITION_NED"
                },
                no_position.join(", ")
            ));
        }
        if !only_nan.is_empty() {
            parts.push(format!(
                "only positions that are not finite numbers (NaN: no position estimate yet?) from \
                 {}",
                only_nan.join(", ")
            ));
        }
        let others = self.fleet.other_system_ids();
        if !others.is_empty() {
            let shown: Vec<String> = others.iter().take(20).map(|id| id.to_string()).collect();
            parts.push(format!(
                "heard system id{} {}{} instead, which no drone of the scenario has",
                if others.len() == 1 { "" } else { "s" },
                shown.join(", "),
                if others.len() > 20 { ", ..." } else { "" }
            ));
        }
        parts.join("; ")
    }

    /// One turn of the loop: read what has arrived, log what the fleet noticed, send what is
    /// due.
    fn turn(&mut self) -> Result<(), LiveError> {
        if let Some(error) = self.pending.take() {
            return Err(error);
        }
        for link in 0..self.sockets.len() {
            for _ in 0..DATAGRAMS_PER_TURN {
                let (length, address) = match self.sockets[link].recv_from(&mut self.buffer) {
                    Ok(received) => received,
                    Err(e) if e.kind() == io::ErrorKind::WouldBlock => break,
                    // ICMP port unreachable reported on the next receive (Linux): a vehicle's
                    // address went away; its silence is what the detector acts on.
                    Err(e) if e.kind() == io::ErrorKind::ConnectionRefused => continue,
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(e.into()),
                };
                self.traffic.datagrams += 1;
                self.frames.clear();
                decode_datagram(
                    &self.buffer[..length],
                    &mut self.frames,
                    &mut self.traffic.damage,
                );
                let t = self.now();
                let endpoint = Endpoint { link, address };
                for frame in &self.frames {
                    self.traffic.frames += 1;
                    // Only the autopilot's own frames (component 1, where setpoints go) say
                    // how the vehicle is: a companion computer's or camera's position or
                    // heartbeat neither keeps it alive nor claims or rivals its address.
                    let report = if frame.component_id == messages::AUTOPILOT_COMPONENT_ID {
                        messages::report_of(&frame.message, self.geodetic.as_ref())
                    } else {
                        messages::Report::Other
                    };
                    self.fleet
                        .observe(t, endpoint, frame.system_id, report, &mut self.notes);
                }
            }
        }
        self.log_notes()?;
        let now = self.now();
        if now >= self.next_heartbeat_s {
            self.send_heartbeats()?;
            self.next_heartbeat_s = (self.next_heartbeat_s + 1.0).max(now);
        }
        if self.command.is_some() && now >= self.next_setpoint_s {
            let period = 1.0 / self.params.rate_hz;
            if now - self.next_setpoint_s > period {
                self.traffic.late_rounds += 1;
                self.next_setpoint_s = now;
            }
            self.send_setpoints(now)?;
            self.next_setpoint_s += period;
        }
        if now >= self.record.next_s {
            self.record_sample(now)?;
        }
        if now >= self.next_traffic_log_s {
            self.next_traffic_log_s += TRAFFIC_LOG_S;
            if self.traffic_problems() != self.logged_problems {
                self.logged_problems = self.traffic_problems();
                let fields = self.traffic_fields();
                self.log
                    .write(now, "traffic", &[("traffic", Value::Object(fields))])?;
            }
        }
        Ok(())
    }

    /// One sample of the flight record: a row per vehicle whose position is known.
    fn record_sample(&mut self, now: f64) -> Result<(), LiveError> {
        let Some((path, out)) = &mut self.record.out else {
            return Ok(());
        };
        self.record.next_s = (self.record.next_s + 1.0 / RECORD_HZ).max(now);
        let mut rows = String::new();
        for (drone, v) in self.fleet.vehicles().iter().enumerate() {
            let (Some((p, u)), Some(reported)) = (v.state, v.last_position_s) else {
                continue;
            };
            let status = match v.lost_because() {
                Some("declared failed") => "declared_failed",
                Some(_) => "failed_in_scenario",
                None if self.fleet.command_endpoint(drone).is_some() => "commanded",
                None => "not_commanded",
            };
            rows.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{status}\n",
                round_us(now),
                drone + 1,
                // (+ 0.0: no "-0" in the file.)
                p.x + 0.0,
                p.y + 0.0,
                p.z + 0.0,
                u.x + 0.0,
                u.y + 0.0,
                u.z + 0.0,
                round_us(now - reported)
            ));
        }
        out.write_all(rows.as_bytes())
            .and_then(|()| out.flush())
            .map_err(|source| LiveError::Log {
                path: path.clone(),
                source,
            })
    }

    /// The counts of bad traffic (a `traffic` line is written when they change).
    fn traffic_problems(&self) -> Problems {
        (self.traffic.damage, self.fleet.ignored)
    }

    fn traffic_fields(&self) -> serde_json::Map<String, Value> {
        let t = &self.traffic;
        let i = self.fleet.ignored;
        let mut m = serde_json::Map::new();
        for (k, v) in [
            ("datagrams", t.datagrams),
            ("frames", t.frames),
            ("crc_errors", t.damage.crc_errors),
            ("unknown_messages", t.damage.unknown_messages),
            ("undecodable", t.damage.undecodable),
            ("stray_bytes", t.damage.stray_bytes),
            ("other_system_ids", i.other_system_ids),
            ("rival_frames", i.rival_frames),
            ("not_finite_positions", i.not_finite_positions),
            ("setpoint_rounds", t.setpoint_rounds),
            ("setpoints", t.setpoints),
            ("late_rounds", t.late_rounds),
            ("heartbeats", t.heartbeats),
        ] {
            m.insert(k.to_owned(), json!(v));
        }
        m
    }

    fn log_notes(&mut self) -> Result<(), LiveError> {
        let t = self.now();
        for note in std::mem::take(&mut self.notes) {
            (self.events)(&match &note {
                FleetNote::Seen { drone, endpoint } => format!(
                    "t {t:.2} s: drone {} (system id {}) seen at {}",
                    drone + 1,
                    self.system_ids[*drone],
                    endpoint.address
                ),
                FleetNote::IdConflict { drone, kept, rival } => format!(
                    "t {t:.2} s: WARNING: system id {} (drone {}) is claimed by {} as well as \
                     {}: drone {} is not commanded until one of them is silent for the \
                     heartbeat timeout",
                    self.system_ids[*drone],
                    drone + 1,
                    rival.address,
                    kept.address,
                    drone + 1
                ),
                FleetNote::IdConflictResolved { drone } => format!(
                    "t {t:.2} s: the rival claim on drone {} has ended; commanding it again",
                    drone + 1
                ),
                FleetNote::HeardWhileLost {
                    drone,
                    why,
                    position: p,
                } => format!(
                    "t {t:.2} s: WARNING: drone {} (system id {}), {why}, reports a position \
                     ({:.2}, {:.2}, {:.2}) m: it may be in the air and is not commanded; {}",
                    drone + 1,
                    self.system_ids[*drone],
                    p.x,
                    p.y,
                    p.z,
                    match self.params.lost_vehicles {
                        LostVehicles::Obstacles => {
                            "every later plan keeps clear of it (a plan being flown was checked \
                             against what was known when it was made)"
                        }
                        LostVehicles::Gone => "with --lost-vehicles gone plans do not avoid it",
                    }
                ),
            });
            match note {
                FleetNote::Seen { drone, endpoint } => self.log.write(
                    t,
                    "vehicle_seen",
                    &[
                        ("drone", json!(drone + 1)),
                        ("system_id", json!(self.system_ids[drone])),
                        ("address", json!(endpoint.address.to_string())),
                    ],
                )?,
                FleetNote::IdConflict { drone, kept, rival } => self.log.write(
                    t,
                    "id_conflict",
                    &[
                        ("drone", json!(drone + 1)),
                        ("system_id", json!(self.system_ids[drone])),
                        ("kept", json!(kept.address.to_string())),
                        ("rival", json!(rival.address.to_string())),
                        (
                            "action",
                            json!(
                                "not commanded until the rival is silent for the heartbeat timeout"
                            ),
                        ),
                    ],
                )?,
                FleetNote::IdConflictResolved { drone } => {
                    self.log
                        .write(t, "id_conflict_resolved", &[("drone", json!(drone + 1))])?
                }
                FleetNote::HeardWhileLost {
                    drone,
                    why,
                    position,
                } => self.log.write(
                    t,
                    "lost_vehicle_heard",
                    &[
                        ("drone", json!(drone + 1)),
                        ("why", json!(why)),
                        (
                            "position",
                            json!([position.x, position.y, position.z].map(round_us)),
                        ),
                        (
                            "avoided",
                            json!(self.params.lost_vehicles == LostVehicles::Obstacles),
                        ),
                    ],
                )?,
            }
        }
        Ok(())
    }

    fn send(
        &mut self,
        endpoint: Endpoint,
        message: &mavlink::dialects::common::MavMessage,
    ) -> io::Result<()> {
        let bytes = encode(
            BRIDGE_SYSTEM_ID,
            BRIDGE_COMPONENT_ID,
            self.sequence,
            message,
        );
        self.sequence = self.sequence.wrapping_add(1);
        match self.sockets[endpoint.link].send_to(&bytes, endpoint.address) {
            Ok(_) => Ok(()),
            // A full send buffer or a vanished peer: this datagram is lost, as any UDP
            // datagram may be; the next round sends again.
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock | io::ErrorKind::ConnectionRefused
                ) =>
            {
                Ok(())
            }
            Err(e) => Err(e),
        }
    }

    fn send_heartbeats(&mut self) -> Result<(), LiveError> {
        let heartbeat = messages::bridge_heartbeat();
        for endpoint in self.fleet.known_endpoints() {
            self.send(endpoint, &heartbeat)?;
            self.traffic.heartbeats += 1;
        }
        Ok(())
    }

    fn send_setpoints(&mut self, now: f64) -> Result<(), LiveError> {
        let Some(command) = &self.command else {
            return Ok(());
        };
        let t = now - command.start_s;
        let time_boot_ms = (now * 1000.0) as u32;
        let mut out = Vec::with_capacity(command.legs.len());
        for leg in &command.legs {
            if let Some(endpoint) = self.fleet.command_endpoint(leg.drone) {
                let position = command.timing.position(&leg.from, &leg.to, t);
                let velocity = command.timing.velocity(&leg.from, &leg.to, t);
                let id = self.system_ids[leg.drone];
                out.push((
                    endpoint,
                    match &self.geodetic {
                        Some(g) => {
                            messages::global_setpoint(g, id, time_boot_ms, &position, &velocity)
                        }
                        None => messages::setpoint(id, time_boot_ms, &position, &velocity),
                    },
                ));
            }
        }
        if !self.params.dry_run {
            for (endpoint, message) in &out {
                self.send(*endpoint, message)?;
                self.traffic.setpoints += 1;
            }
        }
        self.traffic.setpoint_rounds += 1;
        Ok(())
    }

    fn show_status(&mut self) {
        let now = self.now();
        if now < self.next_status_s {
            return;
        }
        self.next_status_s = now + 0.25;
        let flying = self
            .fleet
            .vehicles()
            .iter()
            .filter(|v| v.flying && !v.declared)
            .count();
        let status = Status {
            t_s: self.now(),
            flying,
            failed: self.fleet.vehicles().len() - flying,
            plans: self.plans,
            arrived: self.command.as_ref().is_some_and(|c| !c.awaiting_arrival),
            traffic: self.traffic,
        };
        (self.status)(&status);
    }

    fn sleep_until(&self, t_s: f64) {
        let wait = t_s - self.now();
        if wait > 0.0 {
            std::thread::sleep(Duration::from_secs_f64(wait.min(POLL_S)));
        }
    }

    /// Whether every commanded vehicle is within the tolerance of its leg's end, after the
    /// reference has arrived.
    /// Whether every flying vehicle is at rest at its leg's end, after the profile's end: within
    /// [`REST_DISTANCE_M`] (or the arrival tolerance, if smaller) and slower than
    /// [`REST_SPEED_M_S`]. A staged plan's next stage begins only then.
    fn all_at_rest(&self, now: f64) -> bool {
        let Some(command) = &self.command else {
            return false;
        };
        if now - command.start_s < command.timing.duration {
            return false;
        }
        let near = REST_DISTANCE_M.min(self.params.arrival_tolerance_m);
        let vehicles = self.fleet.vehicles();
        command.legs.iter().all(|leg| {
            let v = &vehicles[leg.drone];
            !v.flying
                || v.declared
                || v.state.is_some_and(|(p, velocity)| {
                    (p - leg.to).norm() <= near && velocity.norm() <= REST_SPEED_M_S
                })
        })
    }

    fn all_arrived(&self, now: f64) -> bool {
        let Some(command) = &self.command else {
            return false;
        };
        if now - command.start_s < command.timing.duration {
            return false;
        }
        let vehicles = self.fleet.vehicles();
        command.legs.iter().all(|leg| {
            let v = &vehicles[leg.drone];
            !v.flying
                || v.declared
                || v.state
                    .is_some_and(|(p, _)| (p - leg.to).norm() <= self.params.arrival_tolerance_m)
        })
    }
}

/// Each drone's system id: the scenario's `[vehicles]` table, or drone k = system id k.
fn system_ids_of(scenario: &Scenario) -> Result<Vec<u8>, LiveError> {
    let ids: Vec<u8> = match scenario.system_ids() {
        Some(ids) => ids.to_vec(),
        None => {
            let drones = scenario.drone_count();
            if drones > 254 {
                return Err(LiveError::Scenario(format!(
                    "{} has {drones} drones, but MAVLink system ids run from 1 to 255 and 255 is \
                     the bridge's own: a live swarm has at most 254 vehicles",
                    scenario.name()
                )));
            }
            (1..=drones as u8).collect()
        }
    };
    if let Some(drone) = ids.iter().position(|&id| id == BRIDGE_SYSTEM_ID) {
        return Err(LiveError::Scenario(format!(
            "drone {} has system id {BRIDGE_SYSTEM_ID}, which is the bridge's own (a ground \
             station's); give it another in the [vehicles] table",
            drone + 1
        )));
    }
    Ok(ids)
}

impl World for LiveWorld {
    type Error = LiveError;

    fn now_s(&self) -> f64 {
        self.now()
    }

    fn reaches(&self, t_s: f64) -> bool {
        self.params.duration_s.is_none_or(|d| t_s <= d)
    }

    fn drones(&self) -> Vec<DroneSnapshot> {
        self.fleet
            .vehicles()
            .iter()
            .enumerate()
            .filter(|(_, v)| v.flying)
            .filter_map(|(drone, v)| {
                v.state.map(|(position, velocity)| DroneSnapshot {
                    drone,
                    position,
                    velocity,
                })
            })
            .collect()
    }

    fn lost(&self) -> Vec<LostVehicle> {
        if self.params.lost_vehicles == LostVehicles::Gone {
            return Vec::new();
        }
        self.fleet
            .vehicles()
            .iter()
            .enumerate()
            .filter_map(|(drone, v)| {
                let why = v.lost_because()?;
                let (position, _) = v.state?;
                Some(LostVehicle {
                    drone,
                    from: position,
                    to: self.last_leg_end[drone].unwrap_or(position),
                    why,
                })
            })
            .collect()
    }

    fn remove(&mut self, drones: &[usize]) -> Result<(), LiveError> {
        self.fleet.remove(drones);
        if let Some(command) = &mut self.command {
            command.legs.retain(|l| !drones.contains(&l.drone));
        }
        Ok(())
    }

    fn command(&mut self, legs: Vec<Leg>, timing: Timing) -> Result<(), LiveError> {
        let now = self.now();
        for leg in &legs {
            self.last_leg_end[leg.drone] = Some(leg.to);
        }
        self.command = Some(Command {
            legs,
            timing,
            start_s: now,
            awaiting_arrival: true,
        });
        // The first setpoints go out now, not at the next tick.
        self.send_setpoints(now)?;
        self.next_setpoint_s = now + 1.0 / self.params.rate_hz;
        let sent = self.now();
        self.log.write(
            sent,
            "commanded",
            &[
                (
                    "vehicles",
                    json!(self.command.as_ref().map_or(0, |c| c.legs.len())),
                ),
                ("duration_s", json!(round_us(timing.duration))),
                ("sent", json!(!self.params.dry_run)),
            ],
        )
    }

    fn advance(&mut self, until: Until) -> Result<Advance, LiveError> {
        loop {
            self.turn()?;
            let now = self.now();
            let detected = self.fleet.detect(now, &mut self.notes);
            self.log_notes()?;
            if !detected.is_empty() {
                for d in &detected {
                    (self.events)(&format!(
                        "t {now:.2} s: drone {} (system id {}) failed: {}",
                        d.drone + 1,
                        self.system_ids[d.drone],
                        d.cause.name().replace('_', " ")
                    ));
                    self.log.write(
                        now,
                        "failure_detected",
                        &[
                            ("drone", json!(d.drone + 1)),
                            ("system_id", json!(self.system_ids[d.drone])),
                            ("cause", json!(d.cause.name())),
                        ],
                    )?;
                }
                return Ok(Advance::Detected(detected));
            }
            if let Until::AtRest { deadline } = until {
                // A stage of a staged plan flown: the supervisor commands the next, from rest
                // (what the certificate's margin assumes), so nearer and slower than arrival.
                if self.all_at_rest(now) {
                    (self.events)(&format!(
                        "t {now:.2} s: every drone has reached its stage's end"
                    ));
                    self.log.write(now, "stage_done", &[])?;
                    return Ok(Advance::Arrived(now));
                }
                if deadline.is_some_and(|t| now >= t) {
                    return Ok(Advance::Reached);
                }
            }
            // (Between the stages of a staged plan nobody holds: the next stage follows.)
            if !matches!(until, Until::AtRest { .. })
                && self.command.as_ref().is_some_and(|c| c.awaiting_arrival)
                && self.all_arrived(now)
            {
                if let Some(c) = &mut self.command {
                    c.awaiting_arrival = false;
                }
                (self.events)(&format!("t {now:.2} s: every drone has arrived; holding"));
                self.log.write(now, "arrived", &[])?;
            }
            if self.stop.load(Ordering::Relaxed) {
                return Ok(Advance::Ended);
            }
            if let Some(d) = self.params.duration_s
                && now >= d
            {
                return Ok(Advance::Ended);
            }
            if let Until::Time(t) = until
                && now >= t
            {
                return Ok(Advance::Reached);
            }
            self.show_status();
            let next = self.next_setpoint_s.min(self.next_heartbeat_s);
            self.sleep_until(next);
        }
    }

    fn decided(&mut self, decision: &Decision) {
        self.plans += 1;
        let assignment: Vec<Value> = decision
            .plan
            .assignment
            .iter()
            .map(|t| json!({"drone": t.drone + 1, "slot": t.slot + 1}))
            .collect();
        let failed: Vec<usize> = decision
            .failed
            .iter()
            .map(|d: &Detection| d.drone + 1)
            .collect();
        let t = self.now();
        (self.events)(&format!(
            "t {t:.2} s: {} plan for {} drones in {:.1} ms, {}{}; longest move {:.2} m",
            decision.plan.planner,
            decision.plan.assignment.len(),
            decision.planning_time_s * 1e3,
            if decision.plan.separation.certified {
                "certified"
            } else {
                "NOT certified"
            },
            // The repair says why the planner's own plan was not certified and what replaced
            // it ("certified (the capt plan is not certified: ...)" read as a contradiction).
            decision
                .repair
                .as_deref()
                .map(|r| format!(" after a repair: {r}"))
                .unwrap_or_default(),
            decision.plan.max_distance
        ));
        let written = self.log.write(
            t,
            "plan",
            &[
                ("planner", json!(decision.plan.planner.name())),
                ("after_failure_of", json!(failed)),
                ("assignment", json!(assignment)),
                ("certified", json!(decision.plan.separation.certified)),
                ("repair", json!(decision.repair)),
                (
                    "repair_kind",
                    json!(
                        regroup_plan::RepairKind::of(&decision.plan, decision.repair.as_deref())
                            .map(|k| k.name())
                    ),
                ),
                (
                    "stages",
                    json!(decision.plan.staging.as_ref().map_or(1, |s| s.stages.len())),
                ),
                ("max_distance_m", json!(decision.plan.max_distance)),
                ("planning_time_s", json!(decision.planning_time_s)),
            ],
        );
        self.pending = self.pending.take().or(written.err());
    }

    fn held(&mut self, reason: &str) {
        if let Some(c) = &mut self.command {
            c.awaiting_arrival = false;
        }
        let t = self.now();
        (self.events)(&if reason == "start" {
            format!("t {t:.2} s: every vehicle heard from; holding each where it is")
        } else {
            format!("t {t:.2} s: WARNING: holding every drone where it is: {reason}")
        });
        let written = self.log.write(t, "hold", &[("reason", json!(reason))]);
        self.pending = self.pending.take().or(written.err());
    }
}

/// Positions of every drone of `scenario` for the mission's start: the vehicles' reported
/// positions for those flying, the scenario's for the rest.
pub fn observed_positions(scenario: &Scenario, world: &LiveWorld) -> Vec<Point> {
    let mut positions = scenario.positions().to_vec();
    for d in world.drones() {
        positions[d.drone] = d.position;
    }
    positions
}
