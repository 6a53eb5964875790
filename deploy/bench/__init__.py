"""Benchmarks: ``mixteam bench NAME``. Each module has ``run(progress, quick) -> dict``;
this wrapper adds the machine, the commit and the date, prints a table and writes JSON."""
from __future__ import annotations

import datetime as _dt
import importlib
import json
import os
import platform
import subprocess
from pathlib import Path

from rich.console import Console
from rich.table import Table

BENCHES = {
    "protocol": "deploy.bench.protocol",
    "planner": "deploy.bench.planner",
    "scheduler": "deploy.bench.scheduler",
    "study": "deploy.bench.study",  # a study's sessions: the local pool against a Dask LocalCluster
    "session": "deploy.bench.session",  # whole team sessions: realtime factors in lockstep and fast mode
}


def machine() -> dict:
    return {
        "host": platform.node(), "cpu": _cpu_name(), "cores": os.cpu_count(),
        "python": platform.python_version(), "system": platform.platform(),
    }


def _cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def commit() -> str:
    here = Path(__file__).resolve().parent
    try:
        sha = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True).stdout.strip()
        return sha + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def run_bench(name: str, out: Path | None = None, quick: bool = False, console: Console | None = None) -> dict:
    console = console or Console()
    module = importlib.import_module(BENCHES[name])
    with console.status(f"bench {name} running"):
        figures = module.run(progress=lambda msg: console.log(msg), quick=quick)
    result = {"bench": name, "machine": machine(), "commit": commit(),
              "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"), **figures}
    table = Table(title=f"mixteam bench {name} @ {result['commit']} on {result['machine']['cpu']}")
    table.add_column("figure")
    table.add_column("value", justify="right")
    table.add_column("target", justify="right")
    targets = figures.get("targets", {})
    for key, value in figures.items():
        if key == "targets" or isinstance(value, (dict, list)):
            continue
        table.add_row(key, f"{value:.4g}" if isinstance(value, float) else str(value), str(targets.get(key, "")))
    console.print(table)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(result, indent=2))
        console.print(f"wrote {out}")
    return result
