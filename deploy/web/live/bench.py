"""Does the live view slow the team? The same team file and seed on the fast clock three ways: without a
live view, with the live view served but no page open, with its /state polled twice a second over HTTP (what the page asks,
without a browser on this machine), and with the page open in headless Chromium (polling twice a second,
drawing on this machine's cores) for the whole session; the session's realtime factor of each, from summary.json,
and the CPU seconds the team (launcher and peers) used.

    .venv/bin/python -m deploy.web.live.bench [--team deploy/demo.toml] [--speed 20] [--repeat 3]

Needs Chromium (``make browser``) and Playwright (the test extra) for the open page."""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path


def _poll(url: str, proc: subprocess.Popen) -> None:
    since = belief = 0
    while proc.poll() is None:
        try:
            with urllib.request.urlopen(f"{url}state?since={since}&belief_since={belief}", timeout=2) as r:
                s = json.loads(r.read())
            since, belief = s["incident_count"], s["belief_count"]
        except OSError:
            pass
        time.sleep(0.5)


def _session(team: str, speed: float, seed: int, out: Path, live: bool, page) -> tuple[float, float]:
    """The session's realtime factor and the CPU seconds of the launcher and its peers (the team's cost, less
    sensitive than the realtime factor to what else the machine runs)."""
    cmd = [sys.executable, "-m", "deploy.cli", "run", team, "--clock", "fast", "--speed", str(speed), "--seed", str(seed),
           "--out", str(out), "--quiet"] + (["--live"] if live else [])
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    poller = None
    if page is not None:
        url_file = out / "live.url"
        while not url_file.exists() and proc.poll() is None:
            time.sleep(0.02)
        if url_file.exists():
            url = url_file.read_text().strip()
            if page == "http":  # what the page asks, without a browser on this machine's cores
                poller = threading.Thread(target=_poll, args=(url, proc), daemon=True)
                poller.start()
            else:
                page.goto(url)
    _, _, usage = os.wait4(proc.pid, 0)  # the launcher's rusage includes the peers it waited for
    proc.returncode = 0
    summary = json.loads((out / "summary.json").read_text())
    if summary["outcome"] != "completed":
        raise RuntimeError(f"{out}: the session ended {summary['outcome']}: {summary['reason']}")
    return float(summary["realtime_factor"]), usage.ru_utime + usage.ru_stime


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--team", default="deploy/demo.toml")
    ap.add_argument("--speed", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", type=Path, default=None, help="also write the figures here as JSON")
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    chromium = os.environ.get("MIXTEAM_CHROMIUM", "/usr/bin/chromium")
    results: dict[str, list[float]] = {"no live view": [], "live view, page closed": [],
                                       "live view, polled over HTTP": [], "live view, page open": []}
    cpu: dict[str, list[float]] = {k: [] for k in results}
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=chromium, headless=True,
                                     args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"])
        for i in range(args.repeat):  # interleaved, so that the machine's other load falls on each alike
            for how, live, open_page in (("no live view", False, False), ("live view, page closed", True, False),
                                         ("live view, polled over HTTP", True, "http"),
                                         ("live view, page open", True, True)):
                page = browser.new_page() if open_page is True else open_page or None
                out = Path(tmp) / f"{i}-{len(results[how])}-{live}-{open_page}"
                rf, cpu_s = _session(args.team, args.speed, args.seed, out, live, page)
                results[how].append(rf)
                cpu[how].append(round(cpu_s, 2))
                if open_page is True:
                    page.close()
        browser.close()
    report = {"team": args.team, "speed": args.speed, "seed": args.seed, "repeat": args.repeat,
              "realtime_factor": {k: {"median": statistics.median(v), "runs": v} for k, v in results.items()},
              "team_cpu_seconds": {k: {"median": statistics.median(v), "runs": v} for k, v in cpu.items()},
              "date": time.strftime("%Y-%m-%d %H:%M:%S"), "cpus": os.cpu_count()}
    for how, r in report["realtime_factor"].items():
        c = report["team_cpu_seconds"][how]
        print(f"{how:28s} realtime factor median x{r['median']:.2f} (runs {', '.join(f'{x:.2f}' for x in r['runs'])}); "
              f"team CPU median {c['median']:.1f} s (runs {', '.join(f'{x:.1f}' for x in c['runs'])})")
    if args.out:
        args.out.write_text(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    main()
