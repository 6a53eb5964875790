"""The tablet's web side: a Starlette app serving the page (plain files of deploy/web/tablet/) and one
WebSocket per open page, on uvicorn's thread (deploy.web.serve.PageServer).

Frames are JSON text. A page's frame goes to ``on_frame(conn, frame)`` (the gateway) after the checks that
need no team state: size, JSON, an object with a known ``type``, and a rate limit (a flood gets error
frames, at most one a second, and the frames over the limit are dropped). The connection stays open
whatever a page sends. ``broadcast`` and ``send`` may be called from any thread."""
from __future__ import annotations

import asyncio
import json
import threading
import time
from pathlib import Path
from typing import Callable

from starlette.applications import Starlette
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

PAGE_DIR = Path(__file__).resolve().parent  # the page beside its gateway
MAX_FRAME = 64 * 1024  # bytes of one frame from a page
RATE = 20.0  # frames a second a page may send (sustained)
BURST = 40.0  # ... and in one burst
FRAME_TYPES = ("action", "allocate", "start", "finish", "sagat", "ping")
TYPES = {".html": "text/html", ".css": "text/css", ".js": "text/javascript"}


class Connection:
    """One open page."""

    def __init__(self, ws: WebSocket, loop: asyncio.AbstractEventLoop, number: int):
        self.ws, self.loop, self.number = ws, loop, number
        self.queue: asyncio.Queue[str | None] = asyncio.Queue()
        self.tokens, self.stamp = BURST, time.monotonic()
        self.last_flood_error = 0.0
        self.flooded = 0

    def send(self, frame: dict) -> None:
        """Queue a frame for this page (any thread)."""
        text = json.dumps(frame)
        try:
            self.loop.call_soon_threadsafe(self.queue.put_nowait, text)
        except RuntimeError:  # the server's loop is closed: the page is gone
            pass

    def allow(self) -> bool:
        """Token bucket: RATE frames a second, BURST at once."""
        now = time.monotonic()
        self.tokens = min(BURST, self.tokens + (now - self.stamp) * RATE)
        self.stamp = now
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        return False


class PageBridge:
    """The Starlette app and the set of open pages. ``on_open(conn)``, ``on_frame(conn, frame)`` and
    ``on_close(conn)`` are the gateway's; they run on the server's thread."""

    def __init__(self, on_open: Callable, on_frame: Callable, on_close: Callable, title: str = "mixteam tablet",
                 check_login: Callable[[str], str | None] | None = None):
        self.on_open, self.on_frame, self.on_close = on_open, on_frame, on_close
        self.check_login = check_login  # token -> why it is refused, or None; None: no login
        self.title = title
        self.conns: set[Connection] = set()
        self._lock = threading.Lock()
        self._count = 0
        self.app = Starlette(routes=[
            Route("/", self.index), Route("/health", self.health), Route("/favicon.ico", self.no_icon),
            Route("/static/{name}", self.static), WebSocketRoute("/ws", self.socket)])

    def refused(self, params) -> str | None:
        if self.check_login is None:
            return None
        token = params.get("token")
        return "no login token: open the URL the launcher printed (it ends in ?token=...)" if not token \
            else self.check_login(token)

    async def index(self, request) -> Response:
        if (why := self.refused(request.query_params)) is not None:
            return Response(f"not logged in: {why}", status_code=403, media_type="text/plain")
        return FileResponse(PAGE_DIR / "index.html", media_type="text/html")

    async def no_icon(self, request) -> Response:
        return Response(status_code=204)

    async def health(self, request) -> Response:
        return JSONResponse({"pages": len(self.conns)})

    async def static(self, request) -> Response:
        name = request.path_params["name"]
        path = PAGE_DIR / name
        if "/" in name or name.startswith(".") or path.suffix not in TYPES or not path.is_file():
            return Response("not found", status_code=404)
        return FileResponse(path, media_type=TYPES[path.suffix])

    def broadcast(self, frame: dict) -> None:
        with self._lock:
            conns = list(self.conns)
        for c in conns:
            c.send(frame)

    @property
    def open_pages(self) -> int:
        with self._lock:
            return len(self.conns)

    async def socket(self, ws: WebSocket) -> None:
        if (why := self.refused(ws.query_params)) is not None:
            await ws.accept()  # then close with the reason, so that the page can say it
            await ws.send_text(json.dumps({"type": "error", "reason": f"not logged in: {why}", "fatal": True}))
            await ws.close(code=4401, reason="not logged in")
            return
        await ws.accept()
        with self._lock:
            self._count += 1
            conn = Connection(ws, asyncio.get_running_loop(), self._count)
            self.conns.add(conn)
        sender = asyncio.create_task(self._send_loop(conn))
        try:
            self.on_open(conn)
            while True:
                msg = await ws.receive()
                if msg["type"] == "websocket.disconnect":
                    break
                text = msg.get("text")
                if text is None and msg.get("bytes") is not None:
                    conn.send({"type": "error", "reason": "frames are JSON text, not binary"})
                    continue
                self._frame(conn, text or "")
        except WebSocketDisconnect:
            pass
        finally:
            with self._lock:
                self.conns.discard(conn)
            conn.queue.put_nowait(None)
            await asyncio.gather(sender, return_exceptions=True)
            self.on_close(conn)

    def _frame(self, conn: Connection, text: str) -> None:
        if not conn.allow():
            conn.flooded += 1
            now = time.monotonic()
            if now - conn.last_flood_error >= 1.0:
                conn.last_flood_error = now
                conn.send({"type": "error", "reason": f"too many frames: at most {RATE:g} a second; "
                                                      f"{conn.flooded} dropped so far"})
            return
        if len(text) > MAX_FRAME:
            return conn.send({"type": "error", "reason": f"frame too large ({len(text)} bytes; at most {MAX_FRAME})"})
        try:
            frame = json.loads(text)
        except ValueError as e:
            return conn.send({"type": "error", "reason": f"malformed JSON: {e}"})
        if not isinstance(frame, dict) or frame.get("type") not in FRAME_TYPES:
            kind = frame.get("type") if isinstance(frame, dict) else type(frame).__name__
            return conn.send({"type": "error", "reason": f"unknown frame type {kind!r}; expected one of "
                                                          f"{', '.join(FRAME_TYPES)}"})
        if frame["type"] == "ping":
            return conn.send({"type": "pong"})
        try:
            self.on_frame(conn, frame)
        except Exception as e:  # noqa: BLE001 - a page must never take the gateway down
            conn.send({"type": "error", "reason": f"{frame['type']}: {e}"})

    async def _send_loop(self, conn: Connection) -> None:
        while True:
            text = await conn.queue.get()
            if text is None:
                return
            try:
                await conn.ws.send_text(text)
            except Exception:  # noqa: BLE001 - the page went away mid-send
                return
