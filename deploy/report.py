"""``mixteam report DIR``: a run folder (session.sqlite) gets its run report (deploy/report_run.py), a
study folder (study.json and summary.json) its study report (deploy/report_study.py)."""
from __future__ import annotations

from pathlib import Path


def folder_kind(folder: str | Path) -> str:
    """``run`` or ``study``; a clear error for a folder that is neither."""
    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"{folder} is not a folder: give a run folder (`mixteam run`) or a study folder "
                                "(`mixteam study`)")
    if (folder / "session.sqlite").exists():
        return "run"
    if (folder / "study.json").exists() or (folder / "sessions").is_dir() and (folder / "summary.json").exists():
        return "study"
    raise FileNotFoundError(f"{folder} is neither a run folder (no session.sqlite) nor a study folder (no study.json): "
                            "give a folder made by `mixteam run` or `mixteam study`")


def make_report(folder: str | Path) -> list[Path]:
    """Draw the report of a run or a study folder; returns the files written."""
    if folder_kind(folder) == "run":
        from .report_run import make_run_report

        return make_run_report(folder)
    from .report_study import make_study_report

    return make_study_report(folder)
