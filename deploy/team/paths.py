"""Where the project's data lives: deploy/ holds the team files, labs, personas and problems, and is the
only place that looks them up; the members below it get paths and values through their params."""
from __future__ import annotations

from pathlib import Path

DEPLOY = Path(__file__).resolve().parent.parent
REPO = DEPLOY.parent
KITTING_PERSONAS = DEPLOY / "personas.toml"
FETCHBUILD_PERSONAS = DEPLOY / "fetchbuild-personas.toml"
KITTING_LAB = DEPLOY / "scenarios" / "kitting-lab.toml"
FETCHBUILD_LAB = DEPLOY / "scenarios" / "fetchbuild-lab.toml"
FETCHBUILD_PROBLEM = DEPLOY / "problems" / "fetchbuild.json"
PILOT_LAB = DEPLOY / "scenarios" / "pilot-lab.toml"
PILOT_PERSONAS = DEPLOY / "pilot-personas.toml"
PROBLEMS = DEPLOY / "problems"


def data_path(path: str | Path) -> Path:
    """A path a team or study file gives: as written if it exists from here, else from the repository root
    (the files say "deploy/scenarios/kitting-lab.toml"), so mixteam runs from any folder."""
    p = Path(path)
    if p.is_absolute() or p.exists() or not (REPO / p).exists():
        return p
    return REPO / p
