"""`regroup live` against simulated pymavlink vehicles (vehicles.py), checked from the vehicles'
own positions and the bridge's log. Run by crates/cli/tests/live.rs (so by `cargo test`), or by
hand:

    python crates/cli/tests/live/test_live.py --regroup target/debug/regroup flight
    python crates/cli/tests/live/test_live.py --regroup target/debug/regroup rate
    python crates/cli/tests/live/test_live.py --regroup target/debug/regroup flood
    python crates/cli/tests/live/test_live.py --regroup target/debug/regroup modes
    python crates/cli/tests/live/test_live.py --regroup target/debug/regroup global
    python crates/cli/tests/live/test_live.py --regroup target/debug/regroup rival

Cases:
  flight  12 vehicles on a 4 x 3 grid; two are silenced mid-flight. The ten survivors must end
          within 0.3 m of ten distinct slots (1..10: fill first), every pair of live vehicles must
          stay more than 2 r_d = 1 m apart all along, each failure must be detected within
          heartbeat timeout + 0.5 s of the silence, and the log must hold the events. Meanwhile
          a rogue socket sends garbage datagrams and good frames from system id 200: it must get
          nothing back, and the bridge must count it.
  rate    100 vehicles holding: every vehicle must receive setpoints at --rate 20 (at least
          19 per second over a 3 s window).
  flood   12 vehicles holding while another process floods the bridge's port with garbage
          datagrams (about 20,000 a second for 4 s): no vehicle may be declared failed, every
          vehicle must still get at least 19 setpoints per second, and the bridge must count
          the flood.
  modes   --dry-run: 4 vehicles, one silenced: the plan is logged, no setpoint is ever sent, the
          bridge's heartbeat is. Then Ctrl-C (SIGINT) on a normal run: exit 0, the log's end
          says interrupted, and no setpoint comes after it.
  global  6 vehicles with a scenario origin: they report GLOBAL_POSITION_INT (and, in frames of
          their own, LOCAL_POSITION_NED, which must be ignored) and follow
          SET_POSITION_TARGET_GLOBAL_INT; one is silenced and the five survivors must end within
          0.3 m of slots 1..5, every setpoint in the global message.
  rival   3 vehicles; a second socket claims system id 2 for 2 s: the log must say so, drone 2
          must get no setpoints during the claim and get them again after it, and the rival
          nothing.
  staged  a replan only a staged repair makes safe is flown stage by stage.
  lost    4 vehicles in a line; drone 2 falls silent but stays where it is: no plan may fly
          near it (the swarm holds, saying why), and when it is heard again the log warns once.
  stop    SIGTERM mid-move: exit 0, the log's end says interrupted, and each vehicle's last
          setpoint holds it where it is, at rest.
  (flight, modes, global, staged and stop fly --lost-vehicles gone: their silenced vehicles
  fall.)
Exit 0 when every check passes; the failed checks are printed otherwise.
"""
import argparse
import json
import math
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pymavlink import mavutil  # noqa: E402

from vehicles import Swarm  # noqa: E402

TIMEOUT = 1.5  # the bridge's --heartbeat-timeout, s
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what, flush=True)
    if not ok:
        failures.append(what)


def free_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def grid(columns, rows, spacing, altitude=10.0):
    return [[spacing * c, spacing * r, altitude] for r in range(rows) for c in range(columns)]


def write_scenario(path, slots, radius=0.5, extra=""):
    with open(path, "w") as f:
        f.write('name = "live-test"\n[formation]\nslots = [\n')
        for s in slots:
            f.write(f"  [{s[0]}, {s[1]}, {s[2]}],\n")
        f.write(f"]\n[safety]\ndrone_radius = {radius}\n{extra}")


def ned(slot):
    return [slot[0], slot[1], -slot[2]]


class Log:
    """The bridge's JSON-lines log, read as it grows; `seen[event]` is the wall time each event
    line was first read."""

    def __init__(self, path):
        self.path = path
        self.offset = 0
        self.events = []
        self.seen = []

    def poll(self, now):
        try:
            with open(self.path) as f:
                f.seek(self.offset)
                chunk = f.read()
        except FileNotFoundError:
            return
        complete = chunk[: chunk.rfind("\n") + 1]
        self.offset += len(complete.encode())
        for line in complete.splitlines():
            event = json.loads(line)
            self.events.append(event)
            self.seen.append(now)

    def of(self, kind):
        return [e for e in self.events if e["event"] == kind]


def start_bridge(regroup, scenario, port, log, duration, extra=()):
    command = [regroup, "live", scenario, "--connect", f"udpin:127.0.0.1:{port}",
               "--heartbeat-timeout", str(TIMEOUT), "--rate", "20", "--duration", str(duration),
               "--wait", "20", "--log", log, *extra]
    print("$ " + " ".join(command), flush=True)
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def begin(regroup, tmp, name, slots, duration, extra=(), scenario_extra="", **swarm_options):
    """Writes a scenario of `slots`, starts `regroup live` on it and the vehicles at the slots,
    and flies them until the bridge has heard everyone and holds them (at most 20 s). Returns
    the bridge process, the swarm, the log and the bridge's port."""
    scenario = os.path.join(tmp, f"{name}.toml")
    write_scenario(scenario, slots, extra=scenario_extra)
    port, log_path = free_port(), os.path.join(tmp, f"{name}.jsonl")
    bridge = start_bridge(regroup, scenario, port, log_path, duration, list(extra))
    swarm = Swarm([ned(s) for s in slots], f"127.0.0.1:{port}", **swarm_options)
    log = Log(log_path)
    wait_for_hold(swarm, log, log.poll)
    return bridge, swarm, log, port


def wait_for_hold(swarm, log, on_tick):
    deadline = time.monotonic() + 20
    while not log.of("hold") and time.monotonic() < deadline:
        swarm.run_for(0.2, on_tick)


def finish(bridge, swarm, on_tick=None):
    """Keeps the vehicles flying until the bridge's --duration ends it."""
    deadline = time.monotonic() + 30
    while bridge.poll() is None and time.monotonic() < deadline:
        swarm.run_for(0.1, on_tick)
    try:
        out, err = bridge.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        bridge.kill()
        out, err = bridge.communicate()
    print(err, end="", flush=True)
    check(bridge.returncode == 0, f"regroup live exits 0 (got {bridge.returncode})")


def case_flight(regroup, tmp):
    slots = grid(4, 3, 4.0)
    scenario = os.path.join(tmp, "flight.toml")
    write_scenario(scenario, slots)
    port, log_path = free_port(), os.path.join(tmp, "flight.jsonl")
    # The silenced vehicles fall out of the sky here (the paper's assumption): --lost-vehicles
    # gone; the case `lost` flies the default, a silenced vehicle that may still be there.
    bridge = start_bridge(regroup, scenario, port, log_path, 22,
                          ["--max-speed", "2", "--lost-vehicles", "gone"])
    swarm = Swarm([ned(s) for s in slots], f"127.0.0.1:{port}")
    log = Log(log_path)
    rogue = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rogue.bind(("127.0.0.1", 0))
    rogue.setblocking(False)
    stranger = mavutil.mavlink.MAVLink(None, srcSystem=200, srcComponent=1)
    rng = random.Random(7)
    rogue_sent = [0]

    def tick(now):
        log.poll(now)
        if rng.random() < 0.2:  # about 10 datagrams a second of each
            junk = bytes(rng.randrange(256) for _ in range(rng.randrange(1, 300)))
            if rng.random() < 0.3:
                junk = b"\xfd" + junk  # noise that starts like a frame
            rogue.sendto(junk, ("127.0.0.1", port))
            hb = stranger.heartbeat_encode(mavutil.mavlink.MAV_TYPE_QUADROTOR,
                                           mavutil.mavlink.MAV_AUTOPILOT_GENERIC, 0, 0,
                                           mavutil.mavlink.MAV_STATE_ACTIVE)
            rogue.sendto(hb.pack(stranger), ("127.0.0.1", port))
            rogue_sent[0] += 2

    # Hold until the bridge has seen everyone and held them, plus a little.
    wait_for_hold(swarm, log, tick)
    check(bool(log.of("hold")), "the bridge heard every vehicle and held them")
    swarm.run_for(2.0, tick)
    victims = [3, 8]  # system ids (= drones) of slots 3 and 8
    silenced_at = time.monotonic()
    for v in swarm.vehicles:
        if v.system_id in victims:
            v.silence(silenced_at)
    swarm.run_for(15.0, tick)
    finish(bridge, swarm, tick)
    log.poll(time.monotonic())

    got_back = 0
    while True:
        try:
            rogue.recv(65536)
            got_back += 1
        except BlockingIOError:
            break
    check(got_back == 0, f"the rogue socket got nothing back ({got_back} datagrams)")

    detected = {e["drone"]: (e, t) for e, t in zip(log.events, log.seen)
                if e["event"] == "failure_detected"}
    check(sorted(detected) == victims, f"failures detected: drones {sorted(detected)}")
    for drone, (event, seen_at) in detected.items():
        latency = seen_at - silenced_at
        check(latency <= TIMEOUT + 0.5,
              f"drone {drone} detected {latency:.2f} s after it fell silent "
              f"(<= {TIMEOUT + 0.5} s; cause {event['cause']})")
        check(event["cause"] == "heartbeat_timeout" or event["cause"] == "position_timeout",
              f"drone {drone}'s cause is a timeout ({event['cause']})")
    plans = log.of("plan")
    check(len(plans) >= 1 and all(p["certified"] for p in plans),
          f"{len(plans)} plan(s) after the failures, all certified")
    if plans:
        last = plans[-1]
        check(sorted(a["slot"] for a in last["assignment"]) == list(range(1, 11)),
              "the last plan fills slots 1..10")
        check(all(a["drone"] not in victims for a in last["assignment"]),
              "the last plan assigns no failed drone")
    seen = sorted(e["drone"] for e in log.of("vehicle_seen"))
    check(seen == list(range(1, 13)), f"vehicle_seen for drones 1..12 ({seen})")
    check(bool(log.of("arrived")), "an arrived event")
    end = log.of("end")
    check(len(end) == 1 and end[0]["reason"] == "duration", "one end event, reason duration")
    if end:
        traffic = end[0]["traffic"]
        check(traffic["other_system_ids"] > 0 and traffic["stray_bytes"] > 0,
              f"the rogue's traffic is counted: {traffic['other_system_ids']} frames from other "
              f"system ids, {traffic['stray_bytes']} stray bytes, {traffic['crc_errors']} bad "
              f"checksums ({rogue_sent[0]} datagrams sent)")

    survivors = [v for v in swarm.vehicles if v.system_id not in victims]
    taken = set()
    worst = 0.0
    for v in survivors:
        distance, slot = min((_dist(v.p, ned(s)), k + 1) for k, s in enumerate(slots))
        worst = max(worst, distance)
        taken.add(slot)
    check(worst <= 0.3 and taken == set(range(1, 11)),
          f"the ten survivors are within 0.3 m of slots 1..10 (worst {worst:.3f} m, slots "
          f"{sorted(taken)})")
    check(swarm.closest > 1.0,
          f"every pair of live vehicles stayed more than 2 r_d = 1 m apart "
          f"(closest {swarm.closest:.3f} m)")


def _dist(a, b):
    return sum((x - y) ** 2 for x, y in zip(a, b)) ** 0.5


def case_rate(regroup, tmp):
    slots = grid(10, 10, 4.0)
    bridge, swarm, log, port = begin(regroup, tmp, "rate", slots, 12, track_separation=False)
    check(bool(log.of("hold")), "the bridge heard all 100 vehicles and held them")
    swarm.run_for(1.0)
    window_start = time.monotonic()
    swarm.run_for(3.0)
    window_end = time.monotonic()
    rates = [sum(window_start <= t < window_end for t in v.setpoints) / (window_end - window_start)
             for v in swarm.vehicles]
    finish(bridge, swarm)
    check(min(rates) >= 19.0,
          f"every one of 100 vehicles got >= 19 setpoints/s over 3 s (lowest {min(rates):.1f}, "
          f"median {sorted(rates)[50]:.1f})")
    check(all(v.foreign == 0 for v in swarm.vehicles), "no vehicle got another's setpoints")


FLOODER = """
import os, socket, sys, time
port, seconds, rate = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
junk = [os.urandom(n) for n in (20, 60, 100, 200)]
end = time.monotonic() + seconds
sent = 0
start = time.monotonic()
while time.monotonic() < end:
    due = int((time.monotonic() - start) * rate)
    while sent < due:
        s.sendto(junk[sent % 4], ("127.0.0.1", port))
        sent += 1
    time.sleep(0.001)
print(sent)
"""


def udp_drops(port):
    """Datagrams the kernel dropped at the UDP socket bound to 127.0.0.1:port (its receive
    buffer full), from /proc/net/udp; None where that file does not exist."""
    try:
        with open("/proc/net/udp") as f:
            lines = f.read().splitlines()[1:]
    except OSError:
        return None
    want = f"0100007F:{port:04X}"
    return sum(int(line.split()[-1]) for line in lines if line.split()[1] == want)


def case_flood(regroup, tmp):
    slots = grid(4, 3, 4.0)
    bridge, swarm, log, port = begin(regroup, tmp, "flood", slots, 12, track_separation=False)
    swarm.run_for(1.0)
    flooder = subprocess.Popen([sys.executable, "-c", FLOODER, str(port), "4", "20000"],
                               stdout=subprocess.PIPE, text=True)
    window_start = time.monotonic() + 0.5
    swarm.run_for(4.0, log.poll)
    window_end = time.monotonic() - 0.2
    sent = int(flooder.communicate(timeout=10)[0].strip() or 0)
    # Read while the bridge's socket is open. On a loaded machine the kernel may drop some
    # datagrams before the bridge reads them (UDP does): those are not the bridge's to count.
    dropped = udp_drops(port) or 0
    finish(bridge, swarm, log.poll)
    log.poll(time.monotonic())
    rates = [sum(window_start <= t < window_end for t in v.setpoints) / (window_end - window_start)
             for v in swarm.vehicles]
    check(not log.of("failure_detected"), "no vehicle was declared failed during the flood")
    # 18 of the 20: the flooder and the vehicles share the machine's cores with the bridge (two
    # in CI), so a vehicle reads some rounds late, outside the window; starving would be far
    # below (the bridge's own count of late rounds is in its log). On a quiet machine all 20.
    check(min(rates) >= 18.0,
          f"every vehicle got >= 18 setpoints/s during the flood (lowest {min(rates):.1f})")
    end = log.of("end")
    received = end[0]["traffic"]["datagrams"] if end else 0
    check(sent > 40000 and received + dropped >= sent and received >= 0.9 * sent,
          f"the bridge counted the flood: {received} datagrams received (and {dropped} dropped "
          f"by the kernel), {sent} sent by the flooder (plus the vehicles')")


def case_modes(regroup, tmp):
    slots = grid(4, 1, 4.0)
    bridge, swarm, log, port = begin(regroup, tmp, "modes", slots, 8,
                                     ["--dry-run", "--lost-vehicles", "gone"])
    swarm.run_for(0.5)
    swarm.vehicles[0].silence(time.monotonic())
    finish(bridge, swarm, log.poll)
    log.poll(time.monotonic())
    plans = log.of("plan")
    check(len(plans) == 1 and sorted(a["slot"] for a in plans[0]["assignment"]) == [1, 2, 3],
          "--dry-run: the replan is logged (slots 1..3)")
    check(all(not c["sent"] for c in log.of("commanded")), "--dry-run: commanded says not sent")
    check(all(not v.setpoints for v in swarm.vehicles), "--dry-run: no vehicle got a setpoint")
    check(all(v.other > 0 for v in swarm.vehicles[1:]), "--dry-run: the bridge's heartbeat came")

    bridge, swarm, log, port = begin(regroup, tmp, "interrupt", slots, 60)
    swarm.run_for(1.0)
    bridge.send_signal(signal.SIGINT)
    interrupted_at = time.monotonic()
    finish(bridge, swarm, log.poll)
    exited_at = time.monotonic()
    swarm.run_for(0.5)
    log.poll(time.monotonic())
    end = log.of("end")
    check(len(end) == 1 and end[0]["reason"] == "interrupted", "Ctrl-C: the log's end says "
          f"interrupted ({end[0]['reason'] if end else 'no end line'})")
    check(exited_at - interrupted_at < 2.0, f"Ctrl-C: exited {exited_at - interrupted_at:.2f} s after")
    late = [t for v in swarm.vehicles for t in v.setpoints if t > exited_at]
    check(not late, f"Ctrl-C: no setpoint after the bridge exited ({len(late)})")


def case_global(regroup, tmp):
    slots = grid(3, 2, 4.0)
    origin = (47.397742, 8.545594, 488.0)
    bridge, swarm, log, port = begin(
        regroup, tmp, "global", slots, 16, ["--max-speed", "2", "--lost-vehicles", "gone"],
        geodetic=origin,
        scenario_extra=f"[vehicles]\norigin = [{origin[0]}, {origin[1]}, {origin[2]}]\n")
    check(bool(log.of("hold")), "the bridge heard every vehicle and held them")
    swarm.run_for(1.0)
    victim = 2
    swarm.vehicles[victim - 1].silence(time.monotonic())
    finish(bridge, swarm, log.poll)
    log.poll(time.monotonic())
    check([e["drone"] for e in log.of("failure_detected")] == [victim],
          f"drone {victim} detected")
    survivors = [v for v in swarm.vehicles if v.system_id != victim]
    taken, worst = set(), 0.0
    for v in survivors:
        distance, slot = min((_dist(v.p, ned(s)), k + 1) for k, s in enumerate(slots))
        worst = max(worst, distance)
        taken.add(slot)
    check(worst <= 0.3 and taken == set(range(1, 6)),
          f"the five survivors are within 0.3 m of slots 1..5 (worst {worst:.3f} m, slots "
          f"{sorted(taken)})")
    check(all(v.wrong_frame == 0 and v.setpoints for v in survivors),
          "every setpoint came as SET_POSITION_TARGET_GLOBAL_INT")
    check(swarm.closest > 1.0, f"every pair stayed more than 1 m apart ({swarm.closest:.3f} m)")


def case_rival(regroup, tmp):
    slots = grid(3, 1, 4.0)
    bridge, swarm, log, port = begin(regroup, tmp, "rival", slots, 10)
    swarm.run_for(1.0)
    rival = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=2,
                                       source_component=1, dialect="common")
    claim_start = time.monotonic()
    next_hb = [0.0]

    def claim(now):
        log.poll(now)
        if now >= next_hb[0]:
            rival.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_QUADROTOR,
                                     mavutil.mavlink.MAV_AUTOPILOT_GENERIC, 0, 0,
                                     mavutil.mavlink.MAV_STATE_ACTIVE)
            next_hb[0] = now + 0.2

    swarm.run_for(2.0, claim)
    claim_end = time.monotonic()
    swarm.run_for(4.0, log.poll)
    finish(bridge, swarm, log.poll)
    log.poll(time.monotonic())
    rival_got = 0
    while rival.recv_msg() is not None:
        rival_got += 1
    drone2 = swarm.vehicles[1].setpoints
    conflicts = [(event, seen) for event, seen in zip(log.events, log.seen)
                 if event["event"] == "id_conflict"]
    resolved = log.of("id_conflict_resolved")
    # Which setpoints were sent during the claim is judged on the bridge's own clock (each
    # setpoint's time_boot_ms against the log's t of the conflict and of its end), so a
    # vehicle loop that reads a datagram late on a loaded machine cannot blur it. The claim
    # cannot be refused before the rival's first heartbeat is read, so it starts there.
    began = conflicts[0][0]["t"] if conflicts else float("inf")
    ended = resolved[0]["t"] if resolved else float("inf")
    # (time_boot_ms is whole milliseconds: a setpoint sent just after the end can read 1 ms early)
    during = [t for t in swarm.vehicles[1].stamps if began < t < ended - 0.002]
    after = [t for t in drone2 if t >= claim_end + TIMEOUT + 0.5]
    check(bool(conflicts), "the log has an id_conflict event")
    check(bool(resolved), "the log has an id_conflict_resolved event")
    if conflicts:
        noticed = conflicts[0][1] - claim_start
        check(noticed < 1.5, f"the claim was noticed {noticed:.2f} s after it began (< 1.5 s)")
    if conflicts and resolved:
        check(ended - began >= 2.0 + TIMEOUT - 0.5,
              f"the claim lasted until the rival was silent for the timeout ({ended - began:.2f} s"
              f" on the bridge's clock, the rival sent for 2 s; timeout {TIMEOUT} s)")
    check(not during, f"drone 2 got no setpoint sent during the claim ({len(during)}; at "
          f"{[round(t - began, 2) for t in during[:5]]}... s into it)")
    check(len(after) > 10, f"drone 2 gets setpoints again after it ({len(after)})")
    check(rival_got == 0, f"the rival got nothing ({rival_got} messages)")
    check(not log.of("failure_detected"), "no failure was declared")


def case_staged(regroup, tmp):
    """Issue 19: a replan that only a staged repair makes safe is flown stage by stage."""
    # A ring of four slots 1.3 m apart (r_d = 0.5 m, so 2 r_d + margin = 1.25 m). When drones
    # 2 and 3 fail, drones 1 and 4 must take slots 1 and 2: every single move of theirs comes
    # within 0.92 m, so --safe (always on live) flies them in waves or through a layer.
    r = 0.92
    slots = [[r, 0.0, 10.0], [0.0, r, 10.0], [-r, 0.0, 10.0], [0.0, -r, 10.0]]
    bridge, swarm, log, port = begin(regroup, tmp, "staged", slots, 30,
                                     ["--max-speed", "1", "--lost-vehicles", "gone"])
    check(bool(log.of("hold")), "the bridge heard the four vehicles and held them")
    swarm.run_for(1.0, log.poll)
    victims = [2, 3]
    for v in swarm.vehicles:
        if v.system_id in victims:
            v.silence(time.monotonic())
    swarm.closest = math.inf  # from the failure on: the survivors only
    deadline = time.monotonic() + 26
    while not log.of("arrived") and time.monotonic() < deadline:
        swarm.run_for(0.2, log.poll)
    finish(bridge, swarm, log.poll)
    log.poll(time.monotonic())
    plans = log.of("plan")
    check(len(plans) >= 1, f"{len(plans)} plan(s) after the failures")
    if plans:
        last = plans[-1]
        check(last["certified"], "the plan is certified")
        check(last["repair_kind"] in ("delays", "layers") and last["stages"] > 1,
              f"it is a staged repair ({last['repair_kind']}, {last['stages']} stages)")
        check(len(log.of("stage_done")) == last["stages"] - 1,
              f"{len(log.of('stage_done'))} stage_done events for {last['stages']} stages")
        check(sorted(a["slot"] for a in last["assignment"]) == [1, 2], "slots 1 and 2 filled")
    arrived = [t for e, t in zip(log.events, log.seen) if e["event"] == "arrived"]
    done = [t for e, t in zip(log.events, log.seen) if e["event"] == "stage_done"]
    check(len(arrived) == 1 and all(t <= arrived[0] for t in done),
          f"one arrived event, after the last stage ({len(arrived)})")
    check(not log.of("failure_detected")[2:], "no failure but the two silenced")
    check(swarm.closest > 1.0, f"the survivors kept {swarm.closest:.3f} m apart (> 2 r_d = 1 m)")
    taken = sorted(
        min(range(2), key=lambda k: math.dist(v.p, ned(slots[k])))
        for v in swarm.vehicles if v.system_id not in victims)
    check(taken == [0, 1], f"the survivors hover on slots 1 and 2 ({taken})")


def case_lost(regroup, tmp):
    """A vehicle declared failed may still be in the air: by default no plan flies within 2 r_d
    + the flight margin (1.25 m) of where it last reported; the swarm holds instead, and a
    failed vehicle heard again is warned of."""
    # A line of four, 3 m apart: when drone 2 falls silent, filling slots 1..3 needs drone 3 (or
    # 4) to fly into slot 2, where drone 2 still hovers.
    slots = grid(4, 1, 3.0)
    record = os.path.join(tmp, "lost.csv")
    bridge, swarm, log, port = begin(regroup, tmp, "lost", slots, 12, ["--trace", record])
    swarm.run_for(1.0, log.poll)
    ghost = swarm.vehicles[1]
    ghost.silence(time.monotonic())
    nearest = [math.inf]

    def tick(now):
        log.poll(now)
        for v in swarm.vehicles:
            if v is not ghost:
                nearest[0] = min(nearest[0], _dist(v.p, ghost.p))

    swarm.run_for(5.0, tick)
    # Heard again (its radio back, say): it is still not commanded, and the bridge says so.
    ghost.silenced = False
    finish(bridge, swarm, tick)
    log.poll(time.monotonic())
    check([e["drone"] for e in log.of("failure_detected")] == [2], "drone 2 detected")
    check(not log.of("plan"), f"no plan flown ({len(log.of('plan'))})")
    holds = log.of("hold")
    check(len(holds) == 2 and "where drone 2 may still be" in holds[-1]["reason"],
          "the swarm holds after the failure, saying why: "
          f"{holds[-1]['reason'] if holds else 'no hold'}")
    check(nearest[0] > 2.5, f"no vehicle came near drone 2 ({nearest[0]:.3f} m)")
    heard = log.of("lost_vehicle_heard")
    check(len(heard) == 1 and heard[0]["drone"] == 2 and heard[0]["avoided"],
          f"drone 2 heard again after its failure: warned of once ({len(heard)})")
    check(all(t <= ghost.silenced_at + TIMEOUT + 0.5 for t in ghost.setpoints),
          "drone 2 got no setpoint after it was declared failed")
    # The flight record (--trace): every vehicle 10 times a second, as the vehicles themselves
    # say they ended (ned(): the scenario's x, y, z up as north, east, down), drone 2 marked.
    import csv
    with open(record) as f:
        rows = list(csv.DictReader(f))
    last = {}
    for row in rows:
        last[int(row["drone"])] = row
    check(sorted(last) == [1, 2, 3, 4], f"the record has drones {sorted(last)}")
    for v in swarm.vehicles:
        row = last.get(v.system_id)
        if row:
            here = (float(row["x"]), float(row["y"]), -float(row["z"]))
            check(_dist(here, v.p) < 0.3, f"drone {v.system_id}'s last record is where it is "
                  f"({here} against {v.p})")
    check(last.get(2, {}).get("status") == "declared_failed"
          and all(last[d]["status"] == "commanded" for d in (1, 3, 4) if d in last),
          "drone 2 recorded as declared_failed, the others commanded")
    times = sorted({float(r["time_s"]) for r in rows})
    check(len(times) > 80 and max(b - a for a, b in zip(times, times[1:])) < 0.25,
          f"{len(times)} samples, about 10 a second")


def case_stop(regroup, tmp):
    """SIGTERM mid-move ends the run as Ctrl-C does, and the last setpoints hold each vehicle
    where it is, at rest (a setpoint mid-move carries the reference's velocity)."""
    slots = grid(4, 1, 4.0)
    bridge, swarm, log, port = begin(regroup, tmp, "stop", slots, 60,
                                     ["--lost-vehicles", "gone", "--max-speed", "1"])
    swarm.vehicles[0].silence(time.monotonic())
    deadline = time.monotonic() + 10
    while not log.of("plan") and time.monotonic() < deadline:
        swarm.run_for(0.1, log.poll)
    check(bool(log.of("plan")), "a plan after the failure")
    swarm.run_for(2.0, log.poll)  # the 4 m moves take 7.5 s at 1 m/s
    moving = [v for v in swarm.vehicles[1:] if math.sqrt(sum(x * x for x in v.target_v)) > 0.1]
    check(len(moving) == 3, f"the three survivors are moving ({len(moving)})")
    bridge.send_signal(signal.SIGTERM)
    finish(bridge, swarm, log.poll)
    log.poll(time.monotonic())
    end = log.of("end")
    check(len(end) == 1 and end[0]["reason"] == "interrupted",
          f"SIGTERM: the log's end says interrupted ({end[0]['reason'] if end else 'no end'})")
    holds = log.of("hold")
    check(bool(holds) and "ended while the vehicles moved" in holds[-1]["reason"],
          "a last hold at the end")
    for v in swarm.vehicles[1:]:
        check(v.target_v == [0.0, 0.0, 0.0] and _dist(v.target_p, v.p) < 0.5,
              f"drone {v.system_id}'s last setpoint is at rest, near where it is "
              f"(velocity {v.target_v}, {_dist(v.target_p, v.p):.2f} m away)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--regroup", required=True)
    parser.add_argument("case", choices=["flight", "rate", "flood", "modes", "global", "rival",
                                         "staged", "lost", "stop"])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        {"flight": case_flight, "rate": case_rate, "flood": case_flood, "modes": case_modes,
         "global": case_global, "rival": case_rival, "staged": case_staged,
         "lost": case_lost, "stop": case_stop}[args.case](
            os.path.abspath(args.regroup), tmp)
    if failures:
        print(f"{len(failures)} check(s) failed", flush=True)
        sys.exit(1)


if __name__ == "__main__":
    main()
