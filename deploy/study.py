"""Studies: a study file says which study it is (``study = "kitting"`` or ``"fetchbuild"``); that study's
module designs its sessions (run by ``deploy.sessions``) and analyses them."""
from __future__ import annotations

import time
import tomllib
from pathlib import Path
from typing import Any

from rich.console import Console


def load_study_file(path: Path) -> dict[str, Any]:
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"cannot read the study file {path}: {e}") from None
    if "study" not in raw:
        raise ValueError(f"{path}: say which study this is, e.g. study = \"kitting\"")
    return raw


def run_study(path: Path, *, participants: int | None, seed: int | None, out: Path | None,
              jobs: int | None, console: Console | None = None, cluster: str | None = None) -> tuple[Path, dict]:
    """Run the study a study file describes; returns its folder and summary. ``cluster``: a Dask
    scheduler's address (or ``local``) to run the sessions on (deploy/cluster.py)."""
    raw = load_study_file(path)
    kind = raw["study"]
    out = out or Path("runs") / f"{path.stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    if kind == "kitting":
        from .kitting_study import run_kitting_study

        summary = run_kitting_study(path, raw, participants=participants, seed=seed, out=out, jobs=jobs,
                                    console=console, cluster=cluster)
    elif kind == "fetchbuild":
        from .fetchbuild_study import run_fetchbuild_study

        summary = run_fetchbuild_study(path, participants=participants, seed=seed, out=out, jobs=jobs, console=console,
                                       cluster=cluster)
    elif kind == "faults":  # the fault study (deploy/faults_study.py): kill -9 of a member per session, audited
        from .faults_study import run_faults_study

        return out, run_faults_study(path, participants=participants, seed=seed, out=out, jobs=jobs, console=console,
                                     cluster=cluster)
    elif kind == "pilot":  # 004's pilot study (deploy/pilot_study.py); its own summary and table only
        from .pilot_study import run_pilot_study

        return out, run_pilot_study(path, participants=participants, seed=seed, out=out, jobs=jobs, console=console,
                                    cluster=cluster)
    else:
        raise ValueError(f"{path}: unknown study {kind!r}; known studies: kitting, fetchbuild, pilot, faults")
    summary = with_parameters(path, out, summary)  # every parameter's value, meaning and source (deploy/explain.py)
    from .report_study import make_study_report

    make_study_report(out)  # DIR/report.html: findings, figures, design, links to each session's report
    return out, summary


def with_parameters(path: Path, out: Path, summary: dict) -> dict:
    """The study's summary with ``parameters`` (deploy/explain.py: every parameter's value, meaning and
    source), written back to DIR/summary.json."""
    import json

    from .explain import explain

    summary["parameters"] = explain(path)
    (Path(out) / "summary.json").write_text(json.dumps(summary, indent=1, default=str))
    return summary
