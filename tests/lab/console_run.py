"""`mixteam console` as its own process on a free port of 127.0.0.1, for the tests: started, waited for, and
stopped (SIGTERM, then SIGKILL) with every process it started."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from deploy.web.serve import free_port

REPO = Path(__file__).resolve().parents[2]


class ConsoleProcess:
    def __init__(self, folder: Path, study: Path | None = None):
        self.folder = Path(folder)
        self.study = study
        self.proc: subprocess.Popen | None = None
        self.url = ""

    def start(self, timeout: float = 60.0) -> "ConsoleProcess":
        info = self.folder / "console.json"
        info.unlink(missing_ok=True)
        args = [sys.executable, "-m", "deploy.cli", "console", str(self.folder), "--port", str(free_port())]
        if self.study is not None:
            args += ["--study", str(self.study)]
        self.log = open(self.folder.parent / f"{self.folder.name}-console.log", "ab")
        self.proc = subprocess.Popen(args, cwd=REPO, stdout=self.log, stderr=subprocess.STDOUT,
                                     env={**os.environ, "PYTHONPATH": str(REPO)}, start_new_session=True)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if info.exists():
                d = json.loads(info.read_text())
                if d["pid"] == self.proc.pid:
                    self.url = d["url"]
                    return self
            if self.proc.poll() is not None:
                raise AssertionError(f"the console exited: {(self.folder.parent / f'{self.folder.name}-console.log').read_text()}")
            time.sleep(0.05)
        raise AssertionError("the console did not start")

    @property
    def password(self) -> str:
        return json.loads((self.folder / "keys" / "credentials" / "experimenter.json").read_text())["password"]

    def kill(self) -> None:
        """As a crash: SIGKILL to the console and everything it started (its own process group)."""
        if self.proc and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(10)

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(90)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(10)
        if self.proc:
            try:  # the sessions' peers, if any outlived it
                os.killpg(self.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.log.close()


class ConsoleApi:
    """The console's JSON API as the experimenter (logged in with the password; the cookie kept)."""

    def __init__(self, c: ConsoleProcess):
        import http.cookiejar
        import urllib.request

        self.c = c
        self.opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor(http.cookiejar.CookieJar()))
        self.opener.open(f"{c.url}console/login?key={c.password}", timeout=10).read()

    def __call__(self, action: str, **body) -> dict:
        import urllib.request

        req = urllib.request.Request(f"{self.c.url}api/console/{action}", data=json.dumps(body).encode(),
                                     headers={"Content-Type": "application/json"}, method="POST")
        with self.opener.open(req, timeout=30) as r:
            return json.loads(r.read())

    def state(self) -> dict:
        with self.opener.open(f"{self.c.url}api/console/state", timeout=10) as r:
            return json.loads(r.read())
