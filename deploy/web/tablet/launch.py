"""What the launcher does for tablet members: refuse the lockstep clock (a person does not acknowledge
ticks), tell each gateway where to write its URL, and wait for the URLs to print them (and put them in
``summary.json``) before it waits for a person to open the page."""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable

TABLET = "tablet"


def tablets(team) -> list:
    return [p for p in team.peers if p.kind == TABLET and not p.external]


def check_clock(team, mode: str) -> str | None:
    """Why this team cannot run on ``mode``, or None."""
    names = [p.name for p in tablets(team)]
    if names and mode == "lockstep":
        return (f"{', '.join(names)} {'is a tablet' if len(names) == 1 else 'are tablets'}: a person does not "
                "acknowledge ticks, so the team needs --clock realtime or --clock fast (with a modest --speed)")
    return None


def url_file(out: Path, name: str) -> Path:
    return Path(out) / "tablets" / f"{name}.json"


def with_url_file(kind: str, name: str, params: dict, out: Path) -> dict:
    if kind == TABLET:
        params.setdefault("url_file", str(url_file(out, name).resolve()))
    return params


def wait_urls(team, out: Path, running: Callable[[str], bool], timeout: float) -> dict[str, str]:
    """member -> the URL a person opens for every tablet (with its login token when pages log in), as each
    gateway writes it once its page is served. A gateway that stops running or takes longer than
    ``timeout`` is left out (the launcher reports why it failed)."""
    urls: dict[str, str] = {}
    names = [p.name for p in tablets(team)]
    end = time.monotonic() + timeout
    while names and time.monotonic() < end:
        for n in list(names):
            f = url_file(out, n)
            if f.exists():
                try:
                    urls[n] = json.loads(f.read_text())["login_url"]
                    names.remove(n)
                except (ValueError, KeyError):
                    pass
            elif not running(n):
                names.remove(n)
        time.sleep(0.05)
    return urls


def without_tokens(urls: dict[str, str]) -> dict[str, str]:
    """The URLs for the record (summary.json): a login token is a secret for its lifetime."""
    return {n: u.split("?", 1)[0] for n, u in urls.items()}
