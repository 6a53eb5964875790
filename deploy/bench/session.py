"""``mixteam bench session``: how fast whole team sessions run, the figures that were wall-clock
assertions in the tests (a busy machine failed them for reasons unrelated to the change under test).

Each case runs one team through the launcher, as ``mixteam run`` does, and reports the session's
realtime factor (simulated seconds per wall second of the session proper, start-up excluded) and
whether it completed; the target is >= 30x for each (issue #14). The quick run skips fetch/build.

    python -c "from deploy.bench.session import run; print(run(quick=True))"
"""
from __future__ import annotations

import io
import tempfile
from pathlib import Path
from typing import Callable

import msgspec
from rich.console import Console

from deploy.run.launcher import Launcher
from deploy.team.paths import DEPLOY
from deploy.team.teamfile import load_team

TARGET = 30.0  # x real time, for every case (issue #14)

# (name, team file, clock mode, speed in fast mode)
CASES = [
    ("demo_lockstep", "demo.toml", "lockstep", None),
    ("demo_fast_x50", "demo.toml", "fast", 50.0),
    ("kitting_lockstep", "kitting.toml", "lockstep", None),
    ("kitting_fast_x40", "kitting.toml", "fast", 40.0),
    ("fetchbuild_lockstep", "fetchbuild.toml", "lockstep", None),
    ("fetchbuild_fast_x40", "fetchbuild.toml", "fast", 40.0),
]
QUICK = {"demo_lockstep", "demo_fast_x50", "kitting_lockstep"}


def _session(team_file: str, mode: str, speed: float | None, out: Path) -> dict:
    team = load_team(DEPLOY / team_file)
    clock = msgspec.structs.replace(team.clock, mode=mode, **({"speed": speed} if speed else {}))
    result = Launcher(team, out, clock=clock, console=Console(file=io.StringIO()), progress=False).run()
    lag = {m: v["lag_p95_s"] for m, v in (result.summary.get("lag") or {}).items() if isinstance(v, dict)}
    return {"outcome": result.outcome, "realtime_factor": result.summary.get("realtime_factor"),
            "sim_s": result.summary.get("sim_duration"), "wall_s": result.summary.get("run_wall_duration"),
            "clock_owner": result.summary.get("clock_owner"), "lag_p95_s": lag}


def run(progress: Callable[[str], None] = print, quick: bool = False) -> dict:
    figures: dict = {"targets": {}}
    cases: dict = {}
    with tempfile.TemporaryDirectory(prefix="mixteam-bench-session-") as root:
        for name, team_file, mode, speed in CASES:
            if quick and name not in QUICK:
                continue
            r = _session(team_file, mode, speed, Path(root) / name)
            worst = max(r["lag_p95_s"].items(), key=lambda kv: kv[1], default=("-", 0.0))
            progress(f"{name}: {r['outcome']}, x{r['realtime_factor'] or 0:.1f} real time "
                     f"({r['sim_s']} s simulated in {r['wall_s']} s; clock {r['clock_owner']}, "
                     f"largest p95 lag {worst[1]:g} s ({worst[0]}))")
            cases[name] = r
            figures[f"{name}_x"] = r["realtime_factor"]
            figures[f"{name}_completed"] = r["outcome"] == "completed"
            figures["targets"][f"{name}_x"] = f">= {TARGET:g}"
    figures["all_met"] = all(r["outcome"] == "completed" and (r["realtime_factor"] or 0) >= TARGET
                             for r in cases.values())
    figures["cases"] = cases
    return figures
