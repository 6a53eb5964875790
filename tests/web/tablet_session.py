"""A team with a tablet member, run by the real launcher on a thread while a test drives the page."""
from __future__ import annotations

import io
import json
import threading
import time
from pathlib import Path

from rich.console import Console

from deploy.run.launcher import Launcher, RunResult
from deploy.team.teamfile import load_team

REPO = Path(__file__).resolve().parents[2]


class TeamRun:
    """``with TeamRun(team_toml, out) as run: run.url("participant")``; the session ends by itself or by
    ``end()`` (a SessionEnd from the experimenter), and the launcher stops every process it started."""

    def __init__(self, text: str, out: Path, name: str = "team.toml"):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.path = self.out.parent / f"{self.out.name}-{name}"
        self.path.write_text(text)
        self.console = io.StringIO()
        self.launcher = Launcher(load_team(self.path), self.out, console=Console(file=self.console, width=160),
                                 progress=False)
        self.result: RunResult | None = None
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        self.result = self.launcher.run()

    def __enter__(self) -> "TeamRun":
        self.thread.start()
        return self

    def __exit__(self, *exc) -> None:
        if self.thread.is_alive():
            self.end("the test is over")
        self.thread.join(60)

    def url(self, member: str, timeout: float = 60.0) -> str:
        f = self.out / "tablets" / f"{member}.json"
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if f.exists():
                info = json.loads(f.read_text())
                return info.get("login_url") or info["url"]
            if not self.thread.is_alive():
                raise AssertionError(f"the launcher ended before the tablet was up: {self.result and self.result.reason}")
            time.sleep(0.05)
        raise AssertionError(f"no tablet URL for {member} in {timeout:.0f} s; launcher said:\n{self.console.getvalue()}")

    def end(self, reason: str) -> None:
        """End the session as the experimenter would (the launcher takes a session end from them)."""
        import zenoh

        from protocols import codec
        from protocols.keys import TeamKeys
        from protocols.messages import SessionEnd
        from protocols.session import ZenohSettings, open_session

        if not self.launcher.endpoint:
            return
        keys = TeamKeys(self.launcher.team.team)
        tk = self.launcher.team_keys  # a secured team: the experimenter's own credential
        s = open_session(ZenohSettings(mode="client", connect=(self.launcher.endpoint,),
                                       credential=str(tk.credential("experimenter")) if tk else "",
                                       root_ca=str(tk.ca) if tk and self.launcher.tls else ""))
        try:
            env = codec.make(keys.team, "experimenter", int(time.time()), 0.0, SessionEnd(reason=reason))
            s.put(keys.session, codec.encode(env), congestion_control=zenoh.CongestionControl.BLOCK)
            time.sleep(0.3)
        finally:
            s.close()

    def wait(self, timeout: float) -> RunResult:
        self.thread.join(timeout)
        assert not self.thread.is_alive(), f"the session did not end within {timeout:.0f} s"
        return self.result


def team_with_tablet(base: str, *, speed: float = 8.0, human: str = "human", params: str = 'body = "world"',
                     max_time: float | None = None) -> str:
    """A repository team file with its simulated participant replaced by a tablet, on the fast clock."""
    text = (REPO / "deploy" / base).read_text()
    text = text.replace('mode = "lockstep"', f'mode = "fast"\nspeed = {speed}')
    if max_time is not None:
        text = text.replace("max_time = 1800.0", f"max_time = {max_time}").replace("max_time = 3600.0", f"max_time = {max_time}")
    start = text.index(f'kind = "{human}"')
    block_end = text.find("[[peers]]", start)
    block_end = len(text) if block_end < 0 else block_end
    return text[:start] + f'kind = "tablet"\n[peers.params]\n{params}\n\n' + text[block_end:]
