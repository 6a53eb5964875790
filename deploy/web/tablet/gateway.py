"""The tablet gateway (kind ``tablet``): a person on a web page is a member of the team.

The launcher starts it as its own process, like any member. It serves the page of ``deploy/web/tablet/``
over HTTP and a WebSocket (``bridge.PageBridge`` on uvicorn, ``deploy.web.serve.PageServer``) and is that
member's Zenoh peer: what a page sends becomes the member's messages on ``action/<member>``, and what the
team publishes for the member comes to the page. Its liveliness token is up only while a page is
connected (closing the last page is the member leaving; opening one again is the member back).

Kitting (000 Fig. 7, IV.B): the page shows the workspaces, the robot's action, the warning light and the
schedule's next steps, and offers H1-H6 where the transition table allows them. The person's physical
work is done by the participant's body, as for a simulated persona: the world's avatar (``skill/<member>``,
through the members' own ``agents.body.SkillClient``: each request with its id, its end the world's event that
names it, a skill past ``skill_limit_s`` cancelled and confirmed) or, without a world, the scenario's nominal
time. Fetch/build (001, 003): the allocation screen, the dispatched subtasks (the person starts each; the body
does it) and the SAGAT probe.

It is not a lockstep member (a person does not acknowledge ticks): teams with a tablet run on the
``realtime`` or ``fast`` clock. Every page frame is handled under one lock with the peer's own loop."""
from __future__ import annotations

import json
import os
import threading
import time
from pathlib import Path
from typing import Any, Literal

from agents.body import BodySettings, SkillClient
from protocols import actions as A
from protocols import subtask as st
from protocols.events import LightChanged
from protocols.messages import (AckFinish, AckStart, AllocationRequest, Dispatch, Envelope, Rejection,
                                SagatFreeze, Schedule, SessionEnd, Tick, WorldState)
from protocols.patterns import pattern as study_pattern
from protocols.peer import Peer

from deploy.team.security import SecurityError, TeamKeysFolder, issue_token, on_loopback, verify_token
from deploy.web.serve import PageServer
from . import kitting as K
from .bridge import Connection, PageBridge
from .fetchbuild import FetchBuildState

PUSH_EVERY = 0.25  # wall seconds between views pushed for time alone


class TabletSettings(BodySettings, frozen=True, forbid_unknown_fields=True):
    """The body's settings are a member's (``agents.body.BodySettings``: skill_limit_s, world, timing for the
    kitting nominal body), with the person's avatar in the world by default."""
    host: str = "127.0.0.1"  # where the page is served (0.0.0.0: every address of this host)
    port: int = 0  # 0: a free port
    scenario: Literal["", "kitting", "fetchbuild"] = ""  # empty: the team's scenario_params say (authority -> fetchbuild)
    body: Literal["world", "nominal"] = "world"  # who moves for the person: the world's avatar, or nominal time
    robot: str = "fetch"  # the kitting robot's member name (its action is shown)
    pattern: str | None = None  # the sheet the participant holds; default: the scenario's pattern
    bounds: dict[str, tuple[float, float, str]] = {}  # fetch/build: subtask -> (lb, ub, kind), from the problem
    url_file: str = ""  # where to write {"url": ...} once the page is served (the launcher reads it)
    # A page logs in with a short-lived token (deploy.team.security.issue_token, in the printed URL): "auto" when the
    # team is secured (the launcher gave this member a credential) or the page is served off loopback.
    login: Literal["auto", "on", "off"] = "auto"
    login_ttl: float = 8 * 3600.0  # seconds a printed login URL stays valid
    skill_timeout: float = 10.0  # wall seconds to wait for the body to answer a request (not its end)


class TabletGateway(Peer):
    kind = "tablet"
    settings_type = TabletSettings
    alive_on_start = False  # the token is up while a page is connected

    def setup(self) -> None:
        p = self.params
        self.lock = threading.RLock()
        self.scenario = p.scenario or ("fetchbuild" if "authority" in self.settings.scenario else "kitting")
        self.token = None
        self.status = "waiting"  # waiting (for the session to start) | running | ended
        self.end_reason = ""
        self.last_push = 0.0
        self.rejections: list[dict] = []  # the planner's, newest last
        self.history: list[dict] = []  # what the page sent and what came of it
        if self.scenario == "kitting":
            self.sheet = study_pattern(p.pattern or self.settings.scenario.get("pattern", "A"))
            self.board: st.TaskBoard | None = None
            self.schedule: Schedule | None = None
            self.light = False
            self.light_seen = False
            # sent, not yet on the board or rejected: (action, board version, the Fig. 6 target state)
            self.pending: tuple[A.TeamAction, int, st.SubtaskState | None] | None = None
            self.working: st.Activity | None = None
            self.finished: st.Activity | None = None
            self.done_at: float | None = None
            self.subscribe(self.keys.board, self.on_board)
            self.subscribe(self.keys.schedule, self.on_schedule)
        else:
            self.fb = FetchBuildState(self.name, world_body=self.params.body == "world")
            self.fb_current: str | None = None
            self.subscribe(self.keys.schedule, self.on_schedule)
        self.skills = SkillClient(self, self._body_done)  # the avatar in the world (body = "world")
        if p.body == "world":
            self.watch_members()  # a world that goes takes the skill in progress with it
        self.subscribe(self.keys.command(self.name), self.on_command)
        self.subscribe(self.keys.world_event, self.on_world)
        self.subscribe(self.keys.world_state, self.on_world_state)
        self.subscribe(self.keys.session, self.on_session)
        self.keys_folder = self._login_keys()
        self.bridge = PageBridge(self.page_open, self.page_frame, self.page_close, f"{self.name} ({self.scenario})",
                                 check_login=self.check_login if self.keys_folder else None)
        self.server = PageServer(self.bridge.app, p.host, p.port)
        self.url = self.server.start()
        login_url = self.url
        if self.keys_folder is not None:
            login_url = f"{self.url}?token={issue_token(self.keys_folder, self.name, p.login_ttl)}"
        self.log.info("tablet for %s (%s) at %s%s", self.name, self.scenario, self.url,
                      " (pages log in with a token)" if self.keys_folder else "")
        if p.url_file:  # the login URL is a secret for its lifetime: the file is the owner's only
            path = Path(p.url_file)
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(".tmp")
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as f:
                f.write(json.dumps({"member": self.name, "scenario": self.scenario, "url": self.url,
                                    "login_url": login_url, "login": self.keys_folder is not None}))
            tmp.replace(path)

    def _login_keys(self) -> TeamKeysFolder | None:
        """The team's keys folder when pages must log in (from this member's credential), else None."""
        p, cred = self.params, self.settings.zenoh.credential
        on = p.login == "on" or (p.login == "auto" and (bool(cred) or not on_loopback(f"tcp/{p.host}:0")))
        if not on:
            return None
        if not cred:
            raise ValueError(f"tablet {self.name!r}: pages must log in (login = {p.login!r}, host {p.host}) but the "
                             "team has no keys: turn [security] on (mixteam keys) or serve the page on loopback")
        return TeamKeysFolder(Path(cred).parent.parent)  # <keys>/credentials/<me>.json

    def check_login(self, token: str) -> str | None:
        """Why a page's token does not let it in, or None."""
        try:
            member = verify_token(self.keys_folder, token)
        except SecurityError as e:
            return str(e)
        return None if member == self.name else f"the token is {member!r}'s, this page is {self.name!r}'s"

    def teardown(self) -> None:
        with self.lock:
            self.status = "ended"
            self.push(force=True)
        time.sleep(0.05)  # let the last view go out
        self.server.stop()
        with self.lock:
            if self.token is not None:
                self.token.undeclare()
                self.token = None

    # --- pages -------------------------------------------------------------------------------------
    def page_open(self, conn: Connection) -> None:
        with self.lock:
            if self.token is None and self.session is not None:
                self.token = self.session.liveliness().declare_token(self.keys.alive(self.name))
                self.log.info("a page connected: %s is up", self.name)
            conn.send({"type": "hello", "member": self.name, "team": self.keys.team, "scenario": self.scenario,
                       "role": "human"})
            conn.send(self._view_frame())

    def page_close(self, conn: Connection) -> None:
        with self.lock:
            if self.bridge.open_pages == 0 and self.token is not None:
                self.token.undeclare()
                self.token = None
                self.log.info("the last page closed: %s has left", self.name)

    def page_frame(self, conn: Connection, frame: dict) -> None:
        member = frame.get("member")
        if member is not None and member != self.name:
            conn.send({"type": "error", "reason": f"this page acts as {self.name}; it cannot act for {member!r}"})
            return
        with self.lock:
            try:
                if self.status == "ended":
                    raise K.FrameError(f"the session is over ({self.end_reason})")
                if self.scenario == "kitting":
                    self._kitting_frame(frame)
                else:
                    self._fetchbuild_frame(frame)
            except K.FrameError as e:
                conn.send({"type": "error", "reason": str(e), "of": frame.get("type")})
            self.push(force=True)

    def _kitting_frame(self, frame: dict) -> None:
        if frame["type"] != "action":
            raise K.FrameError(f"a kitting page sends actions (H1-H6), not {frame['type']!r}")
        action = K.action_from_frame(self.board, self.sheet, frame)
        if self.pending is not None:
            a = self.pending[0]
            raise K.FrameError(f"waiting for the planner's answer to {a.code.value} on {self.board.label(a.subtask)}")
        # The page offers only what the transition table allows on the board it last saw; an action it sends
        # anyway goes to the planner all the same (the single writer of the board judges, on the newest board)
        # and its rejection, with the planner's reason, comes back to the page.
        verdict = st.check(self.board, action)
        env = self.publish(self.keys.action(self.name), action)
        self.pending = (action, self.board.version, verdict.target)
        self.history.append({"seq": env.seq, "code": action.code.value, "spot": self.board.label(action.subtask),
                             "color": getattr(action, "color", None), "time": self.now, "outcome": "sent"})

    def _fetchbuild_frame(self, frame: dict) -> None:
        kind = frame["type"]
        if kind == "allocate":
            choice = self.fb.allocation(frame, self.now)
            env = self.publish(self.keys.action(self.name), choice)
            self.history.append({"seq": env.seq, "kind": "allocation_choice", "time": self.now, "outcome": "sent"})
        elif kind == "sagat":
            answer = self.fb.sagat(frame)
            env = self.publish(self.keys.action(self.name), answer)
            self.history.append({"seq": env.seq, "kind": "sagat_answer", "time": self.now, "outcome": "sent"})
        elif kind in ("start", "finish"):
            what, sid = self.fb.work(frame)
            if what == "start":
                if self.fb_current is not None:
                    raise K.FrameError(f"you are doing {self.fb_current}; one subtask at a time")
                self._fb_start(sid)
            else:
                if self.params.body == "world":
                    raise K.FrameError(f"{sid} ends when your body has done it (the world reports it)")
                self._fb_finish(True, "")
        else:
            raise K.FrameError(f"a fetch/build page sends allocate, start, finish or sagat, not {kind!r}")

    # --- the team ----------------------------------------------------------------------------------
    def on_board(self, env: Envelope) -> None:
        board = env.body
        with self.lock:
            if not isinstance(board, st.TaskBoard) or (self.board and board.version < self.board.version):
                return
            self.board = board
            self.status = "running" if self.status == "waiting" else self.status
            mine = board.activity_of("human")
            if self.pending is not None and board.version > self.pending[1]:
                a, _, target = self.pending
                if (mine is not None and mine.subtask == a.subtask) if a.physical else board.state(a.subtask) is target:
                    self._outcome("accepted")
                    self.pending = None
            if mine is not None and mine != self.working and mine != self.finished:
                self.working = mine  # the planner accepted it: my body does it
                self._kitting_body(mine)
            self.push(force=True)

    def _kitting_body(self, work: st.Activity) -> None:
        if self.params.body == "nominal":
            t = self.params.timing
            took = t.human_handling_s if work.code is A.ActionCode.H3 else t.human_duration(work.color)
            self.done_at = work.started + took
            return
        self.done_at = None
        why = self.skills.start("remove" if work.code is A.ActionCode.H3 else "place", subtask=work.subtask,
                                color=work.color)
        if why:
            self._kitting_done(False, why)

    def _kitting_done(self, ok: bool, detail: str) -> None:
        self.publish(self.keys.action(self.name), AckFinish(member=self.name, subtask=self.working.subtask,
                                                            ok=ok, detail=detail))
        self.working, self.finished, self.done_at = None, self.working, None

    def on_schedule(self, env: Envelope) -> None:
        if isinstance(env.body, Schedule):
            with self.lock:
                if self.scenario == "kitting":
                    self.schedule = env.body
                else:
                    self.fb.schedule = env.body
                self.push(force=True)

    def on_command(self, env: Envelope) -> None:
        body = env.body
        with self.lock:
            if isinstance(body, Rejection):
                self.rejections.append({"kind": body.of_kind, "reason": body.reason, "time": env.time})
                self.bridge.broadcast({"type": "rejected", "kind": body.of_kind, "reason": body.reason})
                if self.scenario == "kitting" and self.pending is not None:
                    self._outcome(f"rejected: {body.reason}")
                    self.pending = None
                elif self.scenario != "kitting" and body.of_kind in ("allocation_choice", "sagat_answer"):
                    self._outcome(f"rejected: {body.reason}")
            elif self.scenario != "kitting":
                self.status = "running" if self.status == "waiting" else self.status
                if isinstance(body, AllocationRequest) and body.member == self.name:
                    self.fb.on_request(body, self.now)
                elif isinstance(body, Dispatch) and body.member == self.name:
                    self.fb.on_dispatch(body)
                elif isinstance(body, SagatFreeze) and body.member == self.name:
                    self.fb.on_freeze(body)
            self.push(force=True)

    def _outcome(self, outcome: str) -> None:
        for h in reversed(self.history):
            if h["outcome"] == "sent":
                h["outcome"] = outcome
                return

    def on_world(self, env: Envelope) -> None:
        ev = env.body
        with self.lock:
            if isinstance(ev, LightChanged):
                self.light, self.light_seen = ev.on, True
                self.push(force=True)
            else:
                self.skills.hear(ev)  # the end of our request, if it names it (-> _body_done)

    def on_member(self, member: str, alive: bool) -> None:
        with self.lock:
            self.skills.member(member, alive)

    def _body_done(self, ok: bool, why: str) -> None:
        """The avatar's skill ended (the world's word, or its cancel confirmed, or the world gone)."""
        if self.scenario == "kitting" and self.working is not None:
            self._kitting_done(ok, why)
        elif self.scenario != "kitting" and self.fb_current is not None:
            self._fb_finish(ok, why)
        self.push(force=True)

    def on_world_state(self, env: Envelope) -> None:
        if isinstance(env.body, WorldState) and self.scenario == "kitting" and env.body.light != self.light:
            with self.lock:
                self.light, self.light_seen = env.body.light, True
                self.push(force=True)

    def on_session(self, env: Envelope) -> None:
        if isinstance(env.body, SessionEnd):
            with self.lock:
                self.status, self.end_reason = "ended", env.body.reason
                self.push(force=True)

    # --- fetch/build work --------------------------------------------------------------------------
    def _fb_start(self, sid: str) -> None:
        lb, ub, kind = self.params.bounds.get(sid, (0.0, 0.0, "build" if sid.startswith("build") else "fetch"))
        self.publish(self.keys.action(self.name), AckStart(member=self.name, subtask=sid))
        self.fb_current = sid
        self.fb.dispatch[sid].update(state="started", started=round(self.now, 1))
        if self.params.body == "world":  # the avatar walks and works for the time the person means to take
            why = self.skills.start("build" if kind == "build" else "fetch", subtask=sid, seconds=max(lb, 0.0))
            if why:
                self._fb_finish(False, why)

    def _fb_finish(self, ok: bool, detail: str) -> None:
        sid, self.fb_current = self.fb_current, None
        self.publish(self.keys.action(self.name), AckFinish(member=self.name, subtask=sid, ok=ok, detail=detail))
        self.fb.dispatch[sid].update(state="finished" if ok else "failed", finished=round(self.now, 1),
                                     detail=detail)

    # --- time ----------------------------------------------------------------------------------------
    def on_tick(self, tick: Tick) -> None:
        with self.lock:
            self.skills.tick()  # a skill past its limit is cancelled; an unanswered cancel asked again
            if self.status == "waiting":
                self.status = "running"
            if self.scenario == "kitting":
                if not self.light_seen and self.board is not None:  # no world: the light is the robot at work
                    self.light = self.board.activity_of("robot") is not None
                if self.working is not None and self.done_at is not None and self.now >= self.done_at:
                    self._kitting_done(True, "")
                    self.push(force=True)
            self.push()

    def _view_frame(self) -> dict[str, Any]:
        if self.scenario == "kitting":
            pending = ""
            if self.pending is not None and self.board is not None:
                a = self.pending[0]
                pending = f"{a.code.value} on {self.board.label(a.subtask)}"
            body = K.view(self.board, self.sheet, schedule=self.schedule, light=self.light, now=self.now,
                          human=self.name, robot=self.params.robot, pending=pending)
        else:
            body = self.fb.view(self.now)
        status = "frozen" if self.status == "running" and body.get("sagat") else self.status  # the SAGAT probe
        return {"type": "view", "status": status, "end_reason": self.end_reason, "member": self.name,
                "rejections": self.rejections[-5:], "history": self.history[-8:], **body}

    def push(self, force: bool = False) -> None:
        """Send the view to every page (now when something changed; else at most every PUSH_EVERY s)."""
        now = time.monotonic()
        if not force and now - self.last_push < PUSH_EVERY:
            return
        self.last_push = now
        if self.bridge.open_pages:
            self.bridge.broadcast(self._view_frame())


__all__ = ["TabletGateway", "TabletSettings"]
