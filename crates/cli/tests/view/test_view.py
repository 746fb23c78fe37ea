"""`regroup view`'s page in headless Chromium (Debian's /usr/bin/chromium) driven by Playwright
for Python. Run by crates/cli/tests/view.rs (so by `cargo test`), or by hand:

    python crates/cli/tests/view/test_view.py --regroup target/debug/regroup check
    python crates/cli/tests/view/test_view.py --regroup target/release/regroup bench PAGE.html [SECONDS]

check: writes a flight with a failure during it (`regroup view`) and the trace of the same flight
(`regroup simulate --trace`), loads the page, seeks to several times and compares
`regroupPlayer.positions()` with the trace (within 1 cm; failed drones null), presses Play and
sees time advance, checks that the page made no network request, and that a screenshot of it is
not blank. Exit 0 when every check passes.
bench: opens PAGE.html, plays it at 1x for SECONDS (default 5) and prints the frames per second the
player drew (for BENCHMARKS.md; not a test).
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import time

from playwright.sync_api import sync_playwright

CHROMIUM = os.environ.get("REGROUP_CHROMIUM", "/usr/bin/chromium")
failures = []


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what, flush=True)
    if not ok:
        failures.append(what)


SCENARIO = """name = "view-check"
[formation]
slots = [[0, 0, 10], [4, 0, 10], [8, 0, 12], [0, 4, 10], [4, 4, 11], [8, 4, 10], [2, 8, 10]]
[failure]
failed = [2]
[[failure.events]]
time = 2.0
drones = [5]
"""


def launch(p):
    return p.chromium.launch(executable_path=CHROMIUM, headless=True, args=["--no-sandbox"])


def case_check(regroup, tmp):
    scenario = os.path.join(tmp, "view.toml")
    with open(scenario, "w") as f:
        f.write(SCENARIO)
    page_path = os.path.join(tmp, "flight.html")
    trace_path = os.path.join(tmp, "flight.csv")
    for args in (["view", scenario, "--planner", "capt", "-o", page_path],
                 ["simulate", scenario, "--planner", "capt", "--trace", trace_path]):
        subprocess.run([regroup, "-q", *args], check=True, capture_output=True)
    trace = {}
    with open(trace_path) as f:
        for row in csv.DictReader(f):
            trace.setdefault(round(float(row["t"]), 6), {})[int(row["drone"])] = [
                float(row["x"]), float(row["y"]), float(row["z"])]
    with sync_playwright() as p:
        browser = launch(p)
        page = browser.new_page(viewport={"width": 1340, "height": 900})
        requests = []
        page.on("request", lambda r: requests.append(r.url))
        page.goto(f"file://{page_path}")
        page.wait_for_function("window.regroupPlayer !== undefined")
        duration = page.evaluate("regroupPlayer.duration")
        check(duration > 3.0, f"the flight lasts {duration:.1f} s")
        worst = 0.0
        # The page's flight is sampled at its 10 frames/s, the trace's at 100 Hz, so each run
        # notices the swarm settled at its own sample: compare up to the shorter of the two.
        end = min(duration, max(trace))
        for t in (0.0, 1.0, 2.5, 4.0, int(end * 10) / 10):
            t = round(t, 1)
            page.evaluate(f"regroupPlayer.seek({t})")
            positions = page.evaluate("regroupPlayer.positions()")
            truth = trace[round(t, 6)]
            check(len(positions) == 7, f"t = {t}: positions() has every drone of the scenario")
            for drone in range(1, 8):
                got = positions[drone - 1]
                if drone not in truth:
                    check(got is None, f"t = {t}: drone {drone} is not flying, so null")
                    continue
                err = max(abs(a - b) for a, b in zip(got, truth[drone]))
                worst = max(worst, err)
        check(worst <= 0.01, f"positions() within 1 cm of the trace at every time asked "
                             f"(worst {worst * 100:.2f} cm)")
        page.evaluate("regroupPlayer.seek(0)")
        page.click("#play")
        time.sleep(1.0)
        advanced = page.evaluate("regroupPlayer.time")
        check(0.3 < advanced < 2.5, f"Play: time advanced to {advanced:.2f} s in 1 s of wall time")
        page.click("#play")  # pause
        paused = page.evaluate("regroupPlayer.time")
        time.sleep(0.3)
        check(page.evaluate("regroupPlayer.time") == paused, "Pause: time stops")
        inked = page.evaluate("""() => {
            const c = document.getElementById('top');
            const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
            let n = 0; for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0) n++;
            return n; }""")
        check(inked > 500, f"the top view has {inked} drawn pixels")
        shot = page.screenshot()
        check(len(shot) > 20000, f"the screenshot is not blank ({len(shot)} bytes of PNG)")
        network = [u for u in requests if not u.startswith("file://") and not u.startswith("data:")]
        check(not network, f"no network request ({network})")
        browser.close()


def bench(page_path, seconds):
    with sync_playwright() as p:
        browser = launch(p)
        page = browser.new_page(viewport={"width": 1340, "height": 900})
        opened = time.monotonic()
        page.goto(f"file://{os.path.abspath(page_path)}")
        page.wait_for_function("window.regroupPlayer !== undefined")
        load = time.monotonic() - opened
        before = page.evaluate("regroupPlayer.frames")
        page.evaluate("regroupPlayer.play()")
        start = time.monotonic()
        time.sleep(seconds)
        frames = page.evaluate("regroupPlayer.frames") - before
        elapsed = time.monotonic() - start
        drones = page.evaluate("regroupPlayer.positions().filter(p => p).length")
        print(json.dumps({"page": page_path, "drones": drones, "open_s": round(load, 3),
                          "fps": round(frames / elapsed, 1)}))
        browser.close()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--regroup", default="target/release/regroup")
    parser.add_argument("mode", choices=["check", "bench"])
    parser.add_argument("page", nargs="?")
    parser.add_argument("seconds", nargs="?", type=float, default=5.0)
    args = parser.parse_args()
    if args.mode == "bench":
        bench(args.page, args.seconds)
        return
    with tempfile.TemporaryDirectory() as tmp:
        case_check(os.path.abspath(args.regroup), tmp)
    if failures:
        print(f"{len(failures)} check(s) failed", flush=True)
        sys.exit(1)


if __name__ == "__main__":
    main()
