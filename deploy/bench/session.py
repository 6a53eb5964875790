"""``mixteam bench session``: how fast whole team sessions run, the figures that were wall-clock
assertions in the tests (a busy machine failed them for reasons unrelated to the change under test).

Each case runs one team through the launcher, as ``mixteam run`` does, and reports the session's
realtime factor (simulated seconds per wall second of the session proper, start-up excluded) next to its
target, and whether it completed: >= 100x for the three teams in SAPIEN physics in lockstep (kitting,
fetch/build, pilot; issue #31), >= 30x for the others (issue #14; a fast-mode case runs at its clock's speed
at most). The quick run skips fetch/build and pilot. ``mixteam bench`` adds the machine and the commit.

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

TARGET = 30.0  # x real time (issue #14)
PHYSICS_TARGET = 100.0  # x real time, a team in SAPIEN physics in lockstep (issue #31)

# (name, team file, clock mode, speed in fast mode, target)
CASES = [
    ("demo_lockstep", "demo.toml", "lockstep", None, TARGET),
    ("demo_fast_x50", "demo.toml", "fast", 50.0, TARGET),
    ("kitting_lockstep", "kitting.toml", "lockstep", None, PHYSICS_TARGET),
    ("kitting_fast_x40", "kitting.toml", "fast", 40.0, TARGET),
    ("fetchbuild_lockstep", "fetchbuild.toml", "lockstep", None, PHYSICS_TARGET),
    ("fetchbuild_fast_x40", "fetchbuild.toml", "fast", 40.0, TARGET),
    ("pilot_lockstep", "pilot.toml", "lockstep", None, PHYSICS_TARGET),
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
        for name, team_file, mode, speed, target in CASES:
            if quick and name not in QUICK:
                continue
            r = _session(team_file, mode, speed, Path(root) / name)
            r["target_x"] = target
            worst = max(r["lag_p95_s"].items(), key=lambda kv: kv[1], default=("-", 0.0))
            x = r["realtime_factor"] or 0
            progress(f"{name}: {r['outcome']}, x{x:.1f} real time, target >= {target:g}x "
                     f"({'met' if x >= target else 'NOT met'}; {r['sim_s']} s simulated in {r['wall_s']} s; "
                     f"clock {r['clock_owner']}, largest p95 lag {worst[1]:g} s ({worst[0]}))")
            cases[name] = r
            figures[f"{name}_x"] = r["realtime_factor"]
            figures[f"{name}_completed"] = r["outcome"] == "completed"
            figures["targets"][f"{name}_x"] = f">= {target:g}x"
    figures["all_met"] = all(r["outcome"] == "completed" and (r["realtime_factor"] or 0) >= r["target_x"]
                             for r in cases.values())
    figures["cases"] = cases
    return figures
