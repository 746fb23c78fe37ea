"""`regroup live`'s latencies against simulated pymavlink vehicles (crates/cli/tests/live/vehicles.py),
for BENCHMARKS.md. Not part of the tests.

For each n: n vehicles on a square grid 4 m apart (system ids 1..n), `regroup live --rate 20
--heartbeat-timeout 1.5`; after the bridge holds them, the vehicle of slot 2 falls silent. Measured:
- detection latency: from the victim's last heartbeat to the bridge's `failure_detected` (bridge
  clock: the log's t; the vehicles' clock is converted by the bridge's start line, seen on disk),
  and beyond the timeout;
- failure to first setpoint: the log's `commanded` t minus `failure_detected` t (planning, the
  separation certificate and the first round of setpoints), and the plan's planning_time_s;
- setpoint rate held: setpoints each vehicle received per second over 3 s of hold (the Python
  peer's own count), and the bridge's late rounds.

    bench/.venv/bin/python bench/live_latency.py --regroup target/release/regroup --n 12,100,250

MAVLink system ids are one byte (1-255, 255 being the bridge's), so one MAVLink network holds at
most 254 vehicles: 1,000 cannot be flown this way.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "crates", "cli", "tests", "live"))
from test_live import Log, free_port, ned, write_scenario  # noqa: E402
from vehicles import Swarm  # noqa: E402


def run(regroup, n, tmp):
    side = math.ceil(math.sqrt(n))
    slots = [[4.0 * (k % side), 4.0 * (k // side), 10.0] for k in range(n)]
    scenario = os.path.join(tmp, f"live{n}.toml")
    write_scenario(scenario, slots)
    port, log_path = free_port(), os.path.join(tmp, f"live{n}.jsonl")
    bridge = subprocess.Popen(
        [regroup, "live", scenario, "--connect", f"udpin:127.0.0.1:{port}", "--rate", "20",
         "--heartbeat-timeout", "1.5", "--duration", "16", "--wait", "30", "--log", log_path,
         "--max-speed", "2", "-q"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    started = time.monotonic()  # the bridge's clock starts within milliseconds of this
    swarm = Swarm([ned(s) for s in slots], f"127.0.0.1:{port}", track_separation=False)
    log = Log(log_path)
    while not log.of("hold") and time.monotonic() - started < 30:
        swarm.run_for(0.2, log.poll)
    swarm.run_for(1.0)
    t0 = time.monotonic()
    swarm.run_for(3.0)
    t1 = time.monotonic()
    rates = [sum(t0 <= t < t1 for t in v.setpoints) / (t1 - t0) for v in swarm.vehicles]
    victim = swarm.vehicles[1]
    last_heartbeat = victim.next_heartbeat - 1.0  # when it last sent one
    victim.silence(time.monotonic())
    while bridge.poll() is None:
        swarm.run_for(0.2, log.poll)
    err = bridge.stderr.read()
    log.poll(time.monotonic())
    detected = log.of("failure_detected")
    commanded = [e for e in log.of("commanded") if detected and e["t"] >= detected[0]["t"]]
    plan = log.of("plan")
    end = log.of("end")
    if not (detected and commanded and plan and end):
        print(f"n = {n}: incomplete log; stderr:\n{err}", file=sys.stderr)
        return None
    detection = detected[0]["t"] - (last_heartbeat - started)
    return {
        "n": n,
        "detection_s": detection,
        "beyond_timeout_s": detection - 1.5,
        "failure_to_setpoint_ms": (commanded[0]["t"] - detected[0]["t"]) * 1e3,
        "planning_ms": plan[-1]["planning_time_s"] * 1e3,
        "rate_min": min(rates),
        "rate_median": statistics.median(rates),
        "late_rounds": end[0]["traffic"]["late_rounds"],
        "setpoint_rounds": end[0]["traffic"]["setpoint_rounds"],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--regroup", default=os.path.join("target", "release", "regroup"))
    parser.add_argument("--n", default="12,100,250")
    args = parser.parse_args()
    print(f"{os.cpu_count()} cores; times from the bridge's log")
    print("| vehicles | detection (s after the last heartbeat) | beyond the 1.5 s timeout | "
          "failure to first setpoint | of which planning | setpoints/s per vehicle (min / median) "
          "| late rounds |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    with tempfile.TemporaryDirectory() as tmp:
        for n in [int(v) for v in args.n.split(",")]:
            r = run(os.path.abspath(args.regroup), n, tmp)
            if r is None:
                continue
            print(f"| {n} | {r['detection_s']:.3f} | {r['beyond_timeout_s'] * 1e3:.0f} ms | "
                  f"{r['failure_to_setpoint_ms']:.1f} ms | {r['planning_ms']:.1f} ms | "
                  f"{r['rate_min']:.1f} / {r['rate_median']:.1f} | "
                  f"{r['late_rounds']} of {r['setpoint_rounds']} |", flush=True)
            print(json.dumps(r), file=sys.stderr)


if __name__ == "__main__":
    main()
