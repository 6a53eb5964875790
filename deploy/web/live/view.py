"""The experimenter's live view: a read-only page of a running team (or a replay), served on its own
thread beside a Zenoh session that the caller already holds (the launcher's router, the replay's peer).

It only subscribes (to the keys it draws from, not the world's poses or the clock's acknowledgements): it
publishes nothing and declares no liveliness token, so the team cannot tell it is there. The page (deploy/web/live/static/) polls ``/state`` twice a second."""
from __future__ import annotations

from pathlib import Path

import zenoh
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from protocols.keys import TeamKeys

from deploy.reports import palette
from deploy.web.serve import PageServer
from .state import LiveState

STATIC = Path(__file__).parent / "static"


def live_app(state: LiveState) -> Starlette:
    async def index(_: Request):
        return FileResponse(STATIC / "index.html")

    async def snapshot(request: Request):
        def number(name: str) -> int:
            try:
                return max(0, int(request.query_params.get(name, "0")))
            except ValueError:
                return 0

        return JSONResponse(state.snapshot(number("since"), number("belief_since")))

    async def colors(_: Request):
        return JSONResponse(palette.as_json())

    return Starlette(routes=[Route("/", index), Route("/state", snapshot), Route("/palette.json", colors),
                             Mount("/static", StaticFiles(directory=STATIC))])


def parse_address(text: str, option: str = "--live") -> tuple[str, int]:
    """``HOST:PORT`` (port 0: a free one) for ``--live`` (or ``option``)."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit():
        raise ValueError(f"{option} takes HOST:PORT (e.g. 127.0.0.1:8080, or 127.0.0.1:0 for a free port), got {text!r}")
    return host.strip("[]"), int(port)


class LiveView:
    """``LiveView(session, team, members).start()`` -> the page's URL; ``stop()`` ends it."""

    def __init__(self, session: zenoh.Session, team: str, members: list[tuple[str, str]], *, mode: str = "",
                 address: str = "127.0.0.1:0"):
        self.keys = TeamKeys(team)
        self.state = LiveState(team, members, mode)
        self._session = session
        self._entities: list = []
        host, port = parse_address(address)
        self.server = PageServer(live_app(self.state), host, port)
        self.url = ""

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self.state.hear(str(sample.key_expr), sample.payload.to_bytes())

    def _on_token(self, sample: zenoh.Sample) -> None:
        member = self.keys.member_of(str(sample.key_expr))
        if member:
            self.state.hear_token(member, sample.kind == zenoh.SampleKind.PUT)

    def watched(self) -> list[str]:
        """What the page draws from: not the world's poses (world/state), the lockstep acknowledgements or the
        skill queries, the team's most frequent messages, so that each costs the launcher nothing here."""
        k = self.keys

        def every(member_key) -> str:  # member_key("x") -> ".../x" -> ".../*"
            return member_key("x").rsplit("/", 1)[0] + "/*"

        return [k.board, k.schedule, k.belief, k.clock, k.session, k.estop, k.world_event, k.all_actions,
                every(k.command), every(k.fault), every(k.audit)]

    def start(self) -> str:
        self._entities = [self._session.declare_subscriber(key, self._on_sample) for key in self.watched()]
        self._entities.append(self._session.liveliness().declare_subscriber(self.keys.all_alive, self._on_token,
                                                                             history=True))
        self.url = self.server.start()
        return self.url

    def stop(self) -> None:
        for e in self._entities:
            try:
                e.undeclare()
            except Exception:  # noqa: BLE001 - the session may be closing already
                pass
        self._entities = []
        self.server.stop()
