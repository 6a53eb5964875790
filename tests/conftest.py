from __future__ import annotations

import io
import os
import sqlite3
from pathlib import Path

import pytest
from rich.console import Console

from deploy.run.launcher import Launcher, RunResult
from deploy.team.teamfile import load_team

REPO = Path(__file__).resolve().parent.parent

pytest_plugins = ["tests.browser"]  # the `browser` and `page` fixtures (Debian Chromium via Playwright)


def run_team(path: Path, out: Path, **kwargs) -> RunResult:
    console = Console(file=io.StringIO(), width=120)
    return Launcher(load_team(path), out, console=console, progress=False, **kwargs).run()


def messages(out: Path, where: str = "1") -> list[tuple]:
    con = sqlite3.connect(out / "session.sqlite")
    try:
        return con.execute(f"SELECT time, sender, seq, kind, body, key FROM messages WHERE {where} "
                           "ORDER BY time, sender, seq").fetchall()
    finally:
        con.close()


def pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.fixture
def write_team(tmp_path):
    def write(text: str, name: str = "team.toml") -> Path:
        p = tmp_path / name
        p.write_text(text)
        return p
    return write


DEMO = (REPO / "deploy" / "demo.toml").read_text()
# An open team (security is on by default, loopback included): for tests that speak to the team's router without
# a credential, as a forger or an outside tool would
OPEN = '\n[security]\nenabled = "off"\n'
