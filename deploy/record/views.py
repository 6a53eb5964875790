"""What a session in physics is seen with afterwards: ``session.mcap`` (Foxglove, ``deploy.record.mcap_export``)
and ``view3d.html`` (the 3D view as one file, ``deploy.web.view3d.static_page``), written into its run folder
when the recording has the world's view frames (``protocols.view``); a session without physics has none."""
from __future__ import annotations

import sqlite3
from pathlib import Path

from deploy.web.view3d.static_page import write_static_page
from deploy.web.view3d.timeline import Timeline

from .mcap_export import export_mcap

FILES = ("view3d.html", "session.mcap")


def viewed(rundir: str | Path) -> bool:
    """Whether the run's recording has view frames."""
    db = Path(rundir) / "session.sqlite"
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return con.execute("SELECT 1 FROM messages WHERE kind = 'view_frames' LIMIT 1").fetchone() is not None
    finally:
        con.close()


def write_views(rundir: str | Path, *, missing_only: bool = False) -> list[Path]:
    """RUN/view3d.html and RUN/session.mcap for a viewed session (``missing_only``: keep those already there);
    [] for a session without view frames (nothing written)."""
    run = Path(rundir)
    if not viewed(run):
        return []
    out = []
    page, mcap = run / FILES[0], run / FILES[1]
    if not (missing_only and page.exists()):
        out.append(write_static_page(Timeline.from_recording(run), page))
    if not (missing_only and mcap.exists()):
        out.append(Path(export_mcap(run).path))
    return out
