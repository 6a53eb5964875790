"""``mixteam console STUDYDIR [--study FILE]``: serve a lab study's console and participant pages. The first run
copies the study file into the folder; a console that stopped (or crashed) is started again on the same folder
and every participant is where the database says (a session left running is marked interrupted: start it again)."""
from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path

from deploy.studies.lab import LabStudy
from deploy.studies.labdb import LabError
from deploy.web.serve import PageServer

from .app import LabApp


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def open_console(folder: Path, study_file: Path | None, host: str, port: int) -> tuple[LabApp, PageServer]:
    info = folder / "console.json"
    if info.exists():  # one console per study folder: two would each think the sessions they do not run are theirs
        try:
            other = json.loads(info.read_text())
        except ValueError:
            other = {}
        if other.get("pid") and other["pid"] != os.getpid() and _alive(int(other["pid"])):
            raise LabError(f"another console serves {folder} (pid {other['pid']}, {other.get('url', '')}): "
                           "stop it first, or open that one")
    study = LabStudy(folder, study_file)
    study.db.interrupted()
    app = LabApp(study, host)
    for p in study.db.participants():  # credentials follow the database (a console that crashed mid-enrolment)
        app.keys.enrolled(p["id"])
    server = PageServer(app.app, host, port)
    url = server.start()
    shown = host if host not in ("0.0.0.0", "::", "") else socket.gethostname()
    app.public_url = url.replace(f"//{host}:", f"//{shown}:") if shown != host else url
    # for scripts and tests: where it listens (no secret in it)
    info.write_text(json.dumps({"url": app.public_url, "pid": os.getpid(), "started": time.time()}))
    return app, server


def serve_forever(app: LabApp, server: PageServer) -> None:
    """Until Ctrl-C or SIGTERM; then the running sessions are ended (each launcher stops its processes)."""
    import signal

    def stop(signum, frame):
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        app.sessions.stop_all()
        server.stop()
