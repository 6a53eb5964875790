"""The fetch/build world peer: the lab of 001 / 003 in SAPIEN physics as a member of the team.

It steps physics with the clock, serves the bodies' skill interface (``skill/<member>``: the PR2 and the two
humans' avatars), and publishes every physical fact (``world/event``) and the poses (``world/state``). A request
is answered at once: accepted with the expected duration, or refused with the reason (``check_request``); an
accepted skill starts at the first tick after the request, so a lockstep run does not depend on when it came.

World events (``protocols.events``, published as the world reports them): ``SkillDone`` / ``SkillFailed``
(subtask = "fetch3", the duration; the note says why it took longer than asked, the reason why it failed),
``StationEntered`` / ``StationLeft`` / ``StationQueued``, ``KitFetched`` / ``KitBuilt`` (with the build station),
``ZoneViolation`` (the zone, the two members, the depth in m).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping

import msgspec

from protocols.events import KitBuilt, KitFetched
from protocols.messages import Envelope, Pose, SkillRequest, Tick, WorldState

from ..lab_peer import LabPeer
from .durations import parse_subtask
from .lab import FetchBuildLab, load_fetchbuild_lab
from .restore import read_recording

SKILLS = ("fetch", "build")
MOVES_KITS = (KitFetched, KitBuilt)  # a pose publication follows soon after these


class FetchBuildWorldSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    lab: str  # the scenario file of the lab (the team file gives it, e.g. deploy/scenarios/fetchbuild-lab.toml)
    robot: str = "robot"  # the member whose body is the simulated PR2
    humans: tuple[str, ...] = ("subject", "assistant")  # the members whose bodies are the avatars (the lab's order)
    state_every: float = 1.0  # simulated seconds between pose publications


def check_request(req: SkillRequest, lab: FetchBuildLab, *, robot: str, humans: tuple[str, ...],
                  kit_state: Mapping[int, str], claimed: Mapping[int, str] = {}, busy: Mapping[str, str] = {},
                  sender: str | None = None) -> str:
    """Why the world refuses ``req`` ("" when it accepts it). ``kit_state``: kit -> at_station | carried |
    fetched | building | built; ``claimed``: kit -> the member whose accepted or running skill moves it;
    ``busy``: member -> what it is doing; ``sender``: who asked (a member moves only its own body)."""
    member = req.member
    if member != robot and member not in humans:
        return f"{member!r} has no body in this world (bodies: {', '.join((robot, *humans))})"
    if sender is not None and sender != member:
        return f"{sender!r} cannot move {member!r}'s body"
    if req.skill not in SKILLS:
        return f"the fetch/build world has no skill {req.skill!r}; it has {', '.join(SKILLS)}"
    if member == robot and req.skill != "fetch":
        return f"{member} is the PR2: it only fetches"
    try:
        kind, kit = parse_subtask(req.subtask)
    except ValueError as e:
        return str(e)
    if kind != req.skill:
        return f"a {req.skill} cannot do subtask {req.subtask!r}"
    if kit not in lab.kits:
        return f"no kit {kit} in lab {lab.name!r} (kits {lab.kits[0]}..{lab.kits[-1]})"
    if req.target is not None:
        if kind == "fetch" and req.target != lab.station_of(kit).name:
            return f"kit {kit} lies at {lab.station_of(kit).name}, not at {req.target!r}"
        if kind == "build" and req.target not in {s.name for s in lab.build_stations}:
            return f"no build station {req.target!r} (build stations: {', '.join(s.name for s in lab.build_stations)})"
    if kind == "build" and req.seconds is None:
        return "a build needs seconds: how long the member means to take"
    if member in busy:
        return f"{member} is busy with {busy[member]}"
    if kit in claimed:
        return f"kit {kit} is already being moved by {claimed[kit]}"
    state = kit_state[kit]
    if kind == "fetch" and state != "at_station":
        return f"kit {kit} is already fetched (it is {state.replace('_', ' ')})"
    if kind == "build":
        if state == "at_station":
            return f"kit {kit} is not fetched yet: build{kit} needs fetch{kit} first"
        if state == "carried":
            return f"kit {kit} is still being fetched"
        if state in ("building", "built"):
            return f"kit {kit} is already {state}"
    return ""


class FetchBuildWorldPeer(LabPeer):
    kind = "fetchbuild-world"
    settings_type = FetchBuildWorldSettings
    moves = MOVES_KITS

    def setup(self) -> None:
        from .world import FetchBuildWorld  # SAPIEN is imported by the world peer only

        p = self.params
        self.lab = load_fetchbuild_lab(p.lab)
        self.world = FetchBuildWorld(self.lab, seed=self.settings.seed, robot=p.robot, humans=tuple(p.humans))
        if self.settings.restarted and self.settings.recording and Path(self.settings.recording).exists():
            rec = read_recording(self.settings.recording, p.robot, tuple(p.humans))  # a restart: the lab as recorded
            self.world.restore(rec.t, rec.kits, rec.robot_base, rec.humans)
            self.now = rec.t
            self.log.warning("restarted: the lab rebuilt from %s at t=%.1f: %d kits fetched or built",
                             self.settings.recording, rec.t, len(rec.kits))
        self.serve_bodies(self.world.members())

    # ---- requests ----------------------------------------------------------------------------------------------
    def _claims(self) -> tuple[dict[int, str], dict[str, str]]:
        claimed = dict(self.world.kit_reservations())
        busy = {m: f"{h.subtask}" for m in self.world.members() if (h := self.world.running(m)) is not None}
        for req, _ in self.queued:
            claimed[parse_subtask(req.subtask)[1]] = req.member
            busy[req.member] = f"{req.subtask} (starting)"
        return claimed, busy

    def check(self, env: Envelope, req: SkillRequest) -> str:
        claimed, busy = self._claims()
        p = self.params
        reason = check_request(req, self.lab, robot=p.robot, humans=tuple(p.humans), kit_state=self.world.kit_state(),
                               claimed=claimed, busy=busy, sender=env.sender)
        return reason

    def expected(self, req: SkillRequest) -> float:
        kind, kit = parse_subtask(req.subtask)
        if req.member == self.params.robot:
            return self.world.robot_fetch_seconds(kit)
        least = self.world.human_min_seconds(req.member, kind, kit)
        if req.seconds is None:
            return least + self.lab.human.inspection_s
        return max(float(req.seconds), least)

    def on_tick(self, tick: Tick) -> None:
        self.start_due(tick)
        self.step_and_publish(tick)

    def start(self, req: SkillRequest):
        kind, kit = parse_subtask(req.subtask)
        if kind == "fetch":
            handle = self.world.fetch(req.member, kit, req.seconds, request=req.id)
        else:  # a refusal comes back as a SkillFailed naming the request
            handle = self.world.build(req.member, kit, req.seconds, req.target, request=req.id)
        return None if handle.done else handle

    # ---- poses -----------------------------------------------------------------------------------------------------
    def _publish_state(self) -> None:
        snap = self.world.poses()
        x, y, yaw = snap.robot_base
        poses = [Pose(self.params.robot, x, y, 0.0, yaw)]
        poses += [Pose(n, hx, hy, 0.0, hh) for n, (hx, hy, hh) in snap.humans.items()]
        for k, (kx, ky, kz, qw, _qx, _qy, qz) in snap.kits.items():
            poses.append(Pose(f"kit{k}", kx, ky, kz, 2 * math.atan2(qz, qw)))
        self.publish(self.keys.world_state, WorldState(poses=tuple(poses)))

    def teardown(self) -> None:
        self.log.info("fetch/build world: %.1f s simulated, %d zone violations", self.world.t, self.world.monitor.violations)
