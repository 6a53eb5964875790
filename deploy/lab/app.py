"""The lab study's web pages, one Starlette app on one port: the participant's procedure page (``/``: type the
code, then ``/p?token=...`` and its WebSocket ``/p/ws?token=...``) and the experimenter's console
(``/console``, its JSON API under ``/api/console/``). The page and the socket refuse a request without a valid,
unexpired token for an enrolled participant; the console refuses one without the experimenter's cookie. All
state is in the study's database: the page shows what it holds, so a reload resumes at the same step."""
from __future__ import annotations

import asyncio
import json
import threading
import time
from pathlib import Path
from urllib.parse import parse_qs, quote

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, RedirectResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from deploy.studies.lab import LabStudy
from deploy.studies.labdb import LabError

from .auth import EXPERIMENTER, SecurityError, StudyKeys
from .sessions import Sessions, dry_run

STATIC = Path(__file__).resolve().parent / "static"
TYPES = {".html": "text/html", ".css": "text/css", ".js": "text/javascript"}
COOKIE = "mixteam_console"
MAX_FRAME = 16 * 1024
RATE, BURST = 20.0, 40.0  # frames a second a page may send, and in one burst
POLL = 0.4  # seconds between looks at the database for a page's view (the console and sessions change it too)


async def form_field(request: Request, name: str) -> str:
    """One field of a posted form (urlencoded; parsed here: Starlette's form parser needs python-multipart)."""
    body = (await request.body())[:4096].decode("utf-8", "replace")
    return parse_qs(body).get(name, [""])[0]


def qr_svg(text: str) -> str | None:
    """An inline SVG QR code, or None without segno (pip install 'mixteam[lab]')."""
    try:
        import segno
    except ImportError:
        return None
    return segno.make(text, error="m").svg_inline(scale=4, border=2)


class LabApp:
    def __init__(self, study: LabStudy, host: str = "127.0.0.1"):
        self.study = study
        self.keys = StudyKeys(study.folder)
        self.sessions = Sessions(study, host)
        self.public_url = ""  # set by the server once it listens: what codes and QR codes point at
        self.app = Starlette(routes=[
            Route("/", self.login_page), Route("/login", self.login, methods=["POST", "GET"]),
            Route("/p", self.participant_page), WebSocketRoute("/p/ws", self.participant_socket),
            Route("/p/media/{name}", self.media),
            Route("/static/{name}", self.static), Route("/favicon.ico", lambda r: Response(status_code=204)),
            Route("/console", self.console_page), Route("/console/login", self.console_login, methods=["GET", "POST"]),
            Route("/api/console/state", self.api_state),
            Route("/api/console/{action}", self.api_action, methods=["POST"]),
        ])

    # --- files --------------------------------------------------------------------------------------------
    async def static(self, request: Request) -> Response:
        name = request.path_params["name"]
        path = STATIC / name
        if "/" in name or name.startswith(".") or path.suffix not in TYPES or not path.is_file():
            return Response("not found", status_code=404)
        return FileResponse(path, media_type=TYPES[path.suffix])

    # --- the participant ----------------------------------------------------------------------------------
    async def login_page(self, request: Request) -> Response:
        if request.query_params.get("code"):  # the QR code's URL carries the code
            return await self.login(request)
        return FileResponse(STATIC / "login.html", media_type="text/html")

    async def login(self, request: Request) -> Response:
        code = request.query_params.get("code", "")
        if request.method == "POST":
            code = await form_field(request, "code")
        try:
            pid = self.study.db.code_owner(code)
            token = self.keys.token(pid, self.study.proc.study.token_hours)
        except (LabError, SecurityError) as e:
            return RedirectResponse(f"/?why={quote(str(e))}", status_code=303)
        return RedirectResponse(f"/p?token={quote(token)}", status_code=303)

    def _participant(self, token: str | None) -> str:
        pid = self.keys.who(token)
        if pid == EXPERIMENTER:
            raise SecurityError("this is the experimenter's token, not a participant's")
        self.study.db.participant(pid)
        return pid

    async def participant_page(self, request: Request) -> Response:
        try:
            self._participant(request.query_params.get("token"))
        except (SecurityError, LabError) as e:
            return Response(f"not logged in: {e}", status_code=403, media_type="text/plain")
        return FileResponse(STATIC / "participant.html", media_type="text/html")

    async def media(self, request: Request) -> Response:
        """A file of STUDYDIR/media/ (an instructions step's video), for a logged-in participant only."""
        try:
            self._participant(request.query_params.get("token"))
        except (SecurityError, LabError) as e:
            return Response(f"not logged in: {e}", status_code=403, media_type="text/plain")
        name = request.path_params["name"]
        path = self.study.folder / "media" / name
        if "/" in name or name.startswith(".") or not path.is_file():
            return Response("not found", status_code=404)
        return FileResponse(path)

    def view(self, pid: str) -> dict:
        v = self.study.view(pid)
        if v.get("kind") == "session":
            run = self.sessions.of(pid)
            v["session"]["url"] = run.tablet_url() if run else None  # for this participant's socket only
        return v

    async def participant_socket(self, ws: WebSocket) -> None:
        await ws.accept()
        try:
            pid = self._participant(ws.query_params.get("token"))
        except (SecurityError, LabError) as e:
            await ws.send_text(json.dumps({"type": "error", "reason": f"not logged in: {e}", "fatal": True}))
            await ws.close(code=4401, reason="not logged in")
            return
        last = None
        bucket = {"tokens": BURST, "at": time.monotonic()}

        def allowed() -> bool:  # a token bucket: RATE frames a second, BURST at once (as the tablet's bridge)
            now = time.monotonic()
            bucket["tokens"] = min(BURST, bucket["tokens"] + (now - bucket["at"]) * RATE)
            bucket["at"] = now
            if bucket["tokens"] < 1.0:
                return False
            bucket["tokens"] -= 1.0
            return True

        async def push(force: bool = False) -> None:
            nonlocal last
            try:
                v = await asyncio.to_thread(self.view, pid)
            except LabError as e:  # withdrawn while the page is open
                await ws.send_text(json.dumps({"type": "error", "reason": str(e), "fatal": True}))
                raise WebSocketDisconnect(4403) from None
            text = json.dumps({"type": "view", "view": v})
            if force or text != last:
                last = text
                await ws.send_text(text)

        async def watch() -> None:
            while True:
                await asyncio.sleep(POLL)
                await push()

        watcher = None
        try:
            await push(force=True)
            watcher = asyncio.create_task(watch())
            while True:
                text = await ws.receive_text()
                if not allowed():
                    await ws.send_text(json.dumps({"type": "error", "reason": f"too many frames: at most {RATE:g} a "
                                                                             "second; this one was dropped"}))
                    continue
                reply = await asyncio.to_thread(self._frame, pid, text)
                if reply is not None:
                    await ws.send_text(json.dumps(reply))
                await push()
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            if watcher is not None:
                watcher.cancel()

    def _frame(self, pid: str, text: str) -> dict | None:
        if len(text) > MAX_FRAME:
            return {"type": "error", "reason": f"frame too large (at most {MAX_FRAME} bytes)"}
        try:
            f = json.loads(text)
        except ValueError as e:
            return {"type": "error", "reason": f"malformed JSON: {e}"}
        if not isinstance(f, dict) or f.get("type") not in ("answer", "next", "ping"):
            return {"type": "error", "reason": "frames are {type: answer|next|ping, ...}"}
        try:
            if f["type"] == "answer":
                stored = self.study.answer(pid, str(f.get("key")), str(f.get("item")), f.get("value"))
                return {"type": "saved", "key": f.get("key"), "item": f.get("item"), "value": stored}
            if f["type"] == "next":
                self.study.advance(pid, str(f.get("key")))
            return None
        except LabError as e:
            return {"type": "error", "reason": str(e), "key": f.get("key"), "item": f.get("item")}

    # --- the experimenter ---------------------------------------------------------------------------------
    def _experimenter(self, request: Request) -> None:
        if self.keys.who(request.cookies.get(COOKIE)) != EXPERIMENTER:
            raise SecurityError("the console is the experimenter's: log in with the experimenter's password")

    async def console_login(self, request: Request) -> Response:
        given = request.query_params.get("key", "")
        if request.method == "POST":
            given = await form_field(request, "key")
        if not given:
            return FileResponse(STATIC / "console-login.html", media_type="text/html")
        if not self.keys.password_ok(given):
            return Response("wrong password", status_code=403, media_type="text/plain")
        resp = RedirectResponse("/console", status_code=303)
        resp.set_cookie(COOKIE, self.keys.token(EXPERIMENTER, 12.0), httponly=True, samesite="strict",
                        max_age=12 * 3600)
        return resp

    async def console_page(self, request: Request) -> Response:
        try:
            self._experimenter(request)
        except SecurityError:
            return RedirectResponse("/console/login", status_code=303)
        return FileResponse(STATIC / "console.html", media_type="text/html")

    def state(self) -> dict:
        s, db = self.study, self.study.db
        rows = []
        for p in db.participants():
            now = s.current(p["id"])
            run = self.sessions.of(p["id"])
            sessions = db.sessions(p["id"])
            rows.append({"id": p["id"], "simulated": bool(p["simulated"]), "conditions": p["conditions"],
                         "status": p["status"], "index": p["step"], "steps": len(s.plan(p["id"])),
                         "step": now.key if now else "", "kind": type(now.step).__struct_config__.tag if now else "",
                         "condition": now.condition if now else "",
                         "running": {"session": run.sid, "live": run.live_url(), "tablet": bool(run.tablet_url())}
                         if run else None,
                         "sessions": [{"id": r["id"], "status": r["status"], "outcome": r["outcome"]} for r in sessions],
                         "notes": [{"text": n["text"], "at": n["at"]} for n in db.notes(p["id"])]})
        proc = s.proc
        return {"study": {"name": proc.study.name, "title": proc.study.title, "paper": proc.study.paper,
                          "design": proc.design.kind, "factor": proc.design.factor,
                          "conditions": list(proc.design.conditions)},
                "next_order": list(s.next_order()), "participants": rows, "qr": qr_svg("x") is not None}

    async def api_state(self, request: Request) -> Response:
        try:
            self._experimenter(request)
        except SecurityError as e:
            return JSONResponse({"error": str(e)}, status_code=403)
        return JSONResponse(await asyncio.to_thread(self.state))

    async def api_action(self, request: Request) -> Response:
        try:
            self._experimenter(request)
        except SecurityError as e:
            return JSONResponse({"error": str(e)}, status_code=403)
        try:
            body = await request.json()
        except ValueError:
            body = {}
        if not isinstance(body, dict):
            return JSONResponse({"error": "send a JSON object"}, status_code=400)
        try:
            out = await asyncio.to_thread(self._act, request.path_params["action"], body)
        except (LabError, SecurityError, ValueError) as e:
            return JSONResponse({"error": str(e)}, status_code=400)
        return JSONResponse(out)

    def _act(self, action: str, body: dict) -> dict:
        s = self.study
        pid = str(body.get("participant", ""))
        if action == "enrol":
            pid = s.enrol(simulated=bool(body.get("simulated", False)))
            self.keys.enrolled(pid)
            return {"participant": pid}
        if action == "note":
            s.db.note(pid or None, str(body.get("text", "")))
            return {"ok": True}
        s.db.participant(pid)  # a clear error for an unknown or withdrawn id
        if action == "code":
            code = s.db.new_code(pid, s.proc.study.login_minutes)
            url = f"{self.public_url}?code={code}"
            return {"participant": pid, "code": code, "url": url, "minutes": s.proc.study.login_minutes,
                    "qr": qr_svg(url), "qr_missing": None if qr_svg(url) else
                    "no QR code: segno is not installed (pip install 'mixteam[lab]')"}
        if action == "start":
            return {"session": self.sessions.start(pid)}
        if action == "dry-run":
            if not s.db.participant(pid)["simulated"]:
                raise LabError(f"{pid} is a person: a dry run is for simulated participants")
            threading.Thread(target=dry_run, args=(s, self.sessions, pid), name=f"dry-run-{pid}", daemon=True).start()
            return {"ok": True}
        if action == "end":
            self.sessions.end(pid)
            return {"ok": True}
        if action == "estop":
            self.sessions.estop(pid, release=bool(body.get("release", False)))
            return {"ok": True}
        if action == "withdraw":
            if body.get("confirm") != pid:
                raise LabError(f"to withdraw {pid}, confirm with its id")
            if self.sessions.of(pid):
                raise LabError(f"{pid}'s session is running: end it first")
            removed = s.db.withdraw(pid)
            self.keys.withdrawn(pid)
            return {"withdrawn": pid, "recordings_removed": len(removed)}
        raise LabError(f"unknown action {action!r}")


__all__ = ["LabApp", "COOKIE", "qr_svg"]
