"""``mixteam study STUDYFILE``: the study file names its kind (``study = "kitting"``, ``"fetchbuild"``,
``"faults"``, ``"pilot"``: deploy/studies/kinds.py); the kind designs, runs and analyses its sessions (run by
``deploy.studies.sessions``); then its parameter tables join the summary and the study report is drawn."""
from __future__ import annotations

import json
import time
from pathlib import Path

from rich.console import Console

from .explain import explain
from .kinds import load_study_file, study_kind
from .report import make_study_report


def run_study(path: Path, *, participants: int | None, seed: int | None, out: Path | None,
              jobs: int | None, console: Console | None = None, cluster: str | None = None) -> tuple[Path, dict]:
    """Run the study a study file describes; returns its folder and summary. ``cluster``: a Dask
    scheduler's address (or ``local``) to run the sessions on (deploy/studies/cluster.py)."""
    raw = load_study_file(path)
    kind = study_kind(raw["study"], path)
    out = out or Path("runs") / f"{path.stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    summary = kind.run(path, raw, participants=participants, seed=seed, out=out, jobs=jobs, console=console,
                       cluster=cluster)
    if kind.reported:
        summary = with_parameters(path, out, summary)
        make_study_report(out)  # DIR/report.html: findings, figures, design, links to each session's report
    return out, summary


def with_parameters(path: Path, out: Path, summary: dict) -> dict:
    """The study's summary with ``parameters`` (deploy/studies/explain.py: every parameter's value, meaning and
    source), written back to DIR/summary.json."""
    summary["parameters"] = explain(path)
    (Path(out) / "summary.json").write_text(json.dumps(summary, indent=1, default=str))
    return summary
