"""The 3D view's page server over a ``Timeline``: live beside a Zenoh session the caller holds (``View3D``,
the launcher's router) or over a recording (``serve_recording``, ``mixteam replay --view3d``).

Routes: ``/`` the page (deploy/web/view3d/static/), ``/model`` the lab's model as JSON objects (``null`` until
the world published one), ``/frames?since=N`` ``{"frames": [...], "count", "ended", "live"}`` with the frames
from index N as msgspec arrays (``[t, poses, joints, zones, light, paths, key]``, compact: a 900 s session is
1.5 MB), ``/static/...`` the page's files. Like the live view it only subscribes: it publishes nothing and
declares no liveliness token, so the team cannot tell it is there."""
from __future__ import annotations

from pathlib import Path

import msgspec
import zenoh
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from protocols.keys import TeamKeys
from protocols.view import ViewModel

from deploy.web.live.view import parse_address
from deploy.web.serve import PageServer
from .timeline import Timeline, watched

STATIC = Path(__file__).parent / "static"


def model_json(model: ViewModel | None) -> dict | None:
    """The model with named fields (the page reads it once; the frames stay arrays)."""
    if model is None:
        return None
    return {"lab": model.lab, "t": model.t,
            "bodies": [{"name": b.name, "member": b.member, "static": b.static, "pose": b.pose} for b in model.bodies],
            "shapes": [{"body": s.body, "kind": s.kind, "size": s.size, "pose": s.pose, "color": s.color}
                       for s in model.shapes],
            "robots": [{"name": r.name, "member": r.member, "joints": r.joints} for r in model.robots],
            "zones": [{"name": z.name, "lo": z.lo, "hi": z.hi, "kind": z.kind} for z in model.zones]}


def _json(obj) -> Response:
    return Response(msgspec.json.encode(obj), media_type="application/json")


def view3d_app(timeline: Timeline, *, live: bool) -> Starlette:
    async def index(_: Request):
        return FileResponse(STATIC / "index.html")

    async def model(_: Request):
        return _json(model_json(timeline.model))

    async def frames(request: Request):
        try:
            since = max(0, int(request.query_params.get("since", "0")))
        except ValueError:
            since = 0
        new = timeline.since(since)  # count < since: the world restarted and went back, the page starts over
        return _json({"frames": new, "count": since + len(new) if new else len(timeline.frames),
                      "ended": timeline.ended, "live": live})

    return Starlette(routes=[Route("/", index), Route("/model", model), Route("/frames", frames),
                             Mount("/static", StaticFiles(directory=STATIC))])


class View3D:
    """``View3D(session, team, address).start()`` -> the page's URL; ``stop()`` ends it. It listens only to
    ``view/model``, ``view/frames`` and the session key (``timeline.watched``)."""

    def __init__(self, session: zenoh.Session, team: str, address: str = "127.0.0.1:0"):
        self.keys = TeamKeys(team)
        self.timeline = Timeline(team)
        self._session = session
        self._subs: list = []
        host, port = parse_address(address, "--view3d")
        self.server = PageServer(view3d_app(self.timeline, live=True), host, port)
        self.url = ""

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self.timeline.hear(str(sample.key_expr), sample.payload.to_bytes())

    def start(self) -> str:
        self._subs = [self._session.declare_subscriber(k, self._on_sample) for k in watched(self.keys)]
        self.url = self.server.start()
        return self.url

    def stop(self) -> None:
        for s in self._subs:
            try:
                s.undeclare()
            except Exception:  # noqa: BLE001 - the session may be closing already
                pass
        self._subs = []
        self.server.stop()


def serve_recording(rundir: str | Path, address: str = "127.0.0.1:0") -> PageServer:
    """A started page server over a run folder's recorded view (for scrubbing); ``.url``, ``.stop()``."""
    timeline = Timeline.from_recording(rundir)
    if timeline.model is None:
        raise ValueError(f"{rundir} has no 3D view recorded (a world peer publishes it: view_every > 0)")
    host, port = parse_address(address, "--view3d")
    server = PageServer(view3d_app(timeline, live=False), host, port)
    server.start()
    return server
