"""A dispatch lab in SAPIEN physics (001 Fig. 2, 003 eqs. 1-12; 004 section IV.A): the world base both labs share.

``DispatchWorld`` runs the members' skills over simulated time: ``step(dt)`` advances physics in fixed substeps
(``world.motion.RATE_HZ``, 50 Hz) and every running skill (a generator, one ``next`` a substep). Skills, one at a time per
member, are the lab's ``fetch`` and ``build`` of a part (a kit, a bin); a refused skill ends at once, failed, with
the reason; ``cancel`` stops one where physics has it; ``emergency_stop`` holds the robots (``world.estop``) while
the people go on. ``events()`` returns and clears the facts (``protocols.events``) in time order.

The robots are lift-and-reach robots (``Bot``: a ``world.robots.fetch.FetchRobot`` handle, its pad, its commanded
joints, what it holds) that track the Ruckig segments of ``world.dispatch.motions``; the people are avatars
(``world.avatars.Avatar``) that walk and carry a part in their hands.

A lab's world gives: its scene (``_build_scene``), its rules (``refusal``), what frees a member's claims when its
skill ends (``_free``), its people's hands (``_hand_pose``), its monitor (``_watch``) and what it does with the
monitor's events (``_heard``), and its restore from a recording (``restore_from``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Iterator

import numpy as np
import sapien

from protocols.events import WorldEvent
from protocols.view import ViewPath, ViewZone, ZoneState
from world.estop import Brake
from world.grasping import hold, let_go, lift_path, offset_in
from world.motion import RATE_HZ, Segment
from world.view import ViewedWorld, segment_ahead, walk_ahead
from world.skills import Running, RunsUntil, SkillError, SkillHandle

from .scene import DispatchScene, Part


@dataclass
class Bot:
    """A robot of the lab and what the world knows of it."""

    name: str
    robot: object  # the FetchRobot handle
    pad: object
    q: np.ndarray  # the commanded joint values (where the next motion is planned from)
    held: Part | None = None
    grip: object = None
    parked: bool = False  # wheeled out of the way (a member whose process died)
    driving: bool = False  # its base is following a segment
    segment: tuple | None = None  # (the segment it follows, when it started)


class DispatchWorld(DispatchScene, ViewedWorld, RunsUntil):
    """The world base: time, skills, cancel, the emergency stop, the robots' segment tracking."""

    RUN_DT = 0.5
    PART: ClassVar[str] = "part"  # what the lab calls its parts in skills' args and reasons ("kit", "bin")

    def __init__(self, lab, seed: int = 0, rate_hz: float = RATE_HZ):
        self.lab = lab
        self.seed = seed
        self.rate = float(rate_hz)
        self.h = 1.0 / self.rate
        self._rng = np.random.default_rng(seed)
        self._steps = 0
        self._t_goal = 0.0
        self._events: list[WorldEvent] = []
        self._skill_ids = 0
        self._runs: dict[str, Running] = {}
        self._brakes: dict[str, Brake] = {}  # the emergency stop is engaged: the robots are held (world.estop)
        self.parts: dict[int, Part] = {}
        self.bots: dict[str, Bot] = {}
        self.avatars: dict = {}

    # ---- time ----------------------------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._steps * self.h

    def step(self, dt: float) -> None:
        """Advance by ``dt`` seconds (in whole substeps; remainders carry over)."""
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        self._t_goal += dt
        for _ in range(int(math.floor((self._t_goal - self.t) * self.rate + 1e-6))):
            self._substep()

    def _substep(self) -> None:
        t_next = self.t + self.h
        for brake in self._brakes.values():
            brake.step()
        for member in list(self._runs):
            if member not in self._brakes:  # a held robot's skill waits; the people go on
                self._tick(member)
        self._move_people(t_next)
        self.scene.step()
        self._steps += 1
        self._view_step()
        events = self._watch()
        for e in events:
            self._heard(e)
        self._events.extend(events)

    def _tick(self, member: str) -> None:
        run = self._runs[member]
        try:
            next(run.gen)
        except StopIteration:
            self._end(member, True)
        except (SkillError, ValueError) as e:  # a motion the planner cannot make fails the skill too
            self._end(member, False, str(e))

    def _move_people(self, t_next: float) -> None:
        """The avatars to where their walks have them at ``t_next``, and what they carry in their hands."""
        for av in self.avatars.values():
            av.update(t_next)
            if av.carrying is not None and not av.carrying.moving:
                av.carrying.body.set_kinematic_target(self._hand_pose(av))

    def _end(self, member: str, ok: bool, reason: str = "") -> None:
        h = self._runs.pop(member).handle
        self._free(member)
        for part in self.parts.values():
            if part.reserved_by == member:
                part.reserved_by = None
        self._events.append(h.finish(self.t, ok, reason))

    def events(self) -> list[WorldEvent]:
        out, self._events = self._events, []
        return out

    # ---- the 3D view (world.view) ---------------------------------------------------------------------------------
    def _view_member(self, name: str) -> str:
        for member, bot in self.bots.items():
            if bot.robot.articulation.name == name:
                return member
        return name[len("avatar_"):] if name.startswith("avatar_") and name[len("avatar_"):] in self.avatars else ""

    def _view_zones(self) -> tuple[ViewZone, ...]:
        return tuple(ViewZone(name=n, lo=tuple(map(float, lo)), hi=tuple(map(float, hi)), kind="zone")
                     for n, (lo, hi) in self.lab.zones().items())

    def _view_zone_states(self) -> tuple[ZoneState, ...]:
        mon = self.monitor
        violated = mon.violated_zones()
        return tuple(ZoneState(name=z, occupants=tuple(m for m in mon.members if z in mon.inside[m]),
                               violated=z in violated) for z in mon.zones)  # the lab's zones, built once

    def _view_paths(self) -> tuple[ViewPath, ...]:
        out = []
        for member, bot in self.bots.items():
            if bot.segment is not None:
                seg, t0 = bot.segment
                pts = segment_ahead(seg, round((self.t - t0) * self.rate))
                if pts:
                    out.append(ViewPath(member=member, points=pts))
        for member, av in self.avatars.items():
            pts = walk_ahead(av.walk, self.t)
            if pts:
                out.append(ViewPath(member=member, points=pts))
        return tuple(out)

    # ---- members -------------------------------------------------------------------------------------------------
    def members(self) -> tuple[str, ...]:
        return (*self.bots, *self.avatars)

    def busy(self, member: str) -> bool:
        return member in self._runs

    def running(self, member: str) -> SkillHandle | None:
        run = self._runs.get(member)
        return run.handle if run else None

    def part_reservations(self) -> dict[int, str]:
        """Parts a running skill is about to move or moves: part -> member."""
        return {k: p.reserved_by for k, p in self.parts.items() if p.reserved_by is not None}

    # ---- skills ----------------------------------------------------------------------------------------------------
    def _start(self, member: str, skill: str, part: int, seconds, gen_fn, request: int | None = None) -> SkillHandle:
        """Start ``gen_fn(handle, part)`` for ``member`` unless ``refusal`` says why not (then it ends at once)."""
        self._skill_ids += 1
        h = SkillHandle(self._skill_ids, skill, member, self.t, {self.PART: int(part)}, subtask=f"{skill}{int(part)}",
                        requested_s=None if seconds is None else float(seconds), request=request)
        problem = self.refusal(member, skill, part, seconds)
        if problem:
            self._events.append(h.finish(self.t, False, problem))
            return h
        self._starting(h, seconds)
        self._runs[member] = Running(h, gen_fn(h, part))
        return h

    def _starting(self, h: SkillHandle, seconds) -> None:
        """An accepted skill is about to run: its part is reserved for its member."""
        self.parts[h.args[self.PART]].reserved_by = h.member

    def cancel(self, member: str, reason: str = "cancelled") -> SkillHandle | None:
        """Stop ``member``'s skill where physics has it (a carried part stays in hand, a build stays partly done);
        its end is a SkillFailed with ``reason``. None when it runs nothing."""
        run = self._runs.get(member)
        if run is None:
            return None
        run.gen.close()
        bot = self.bots.get(member)
        if bot is not None:  # stopped mid-motion: hold here, and plan the next motion from here
            q = bot.robot.qpos()
            bot.q = q
            bot.robot.set_targets(q, np.zeros(len(q)), range(len(q)))
        self._end(member, False, reason)
        return run.handle

    def emergency_stop(self, engaged: bool) -> None:
        """Engage: the robots' skills stop advancing and the robots are held (``world.estop.Brake``). Release:
        they go on from where they were held."""
        if engaged and not self._brakes:
            self._brakes = {n: Brake(b.robot, self.h) for n, b in self.bots.items()}
        elif not engaged:
            self._brakes = {}

    @property
    def stopped(self) -> bool:
        return bool(self._brakes)

    # ---- the robots: tracking segments, holding a part -------------------------------------------------------------
    def _follow(self, h: SkillHandle, bot: Bot, seg: Segment) -> Iterator:
        """Track one segment: targets for the end of each coming substep."""
        h.phase = seg.name
        idx = seg.indices
        bot.driving = any(i in idx for i in (0, 1, 2))
        bot.segment = (seg, self.t)  # for the path ahead (world.view)
        for k in range(1, seg.steps + 1):
            bot.robot.set_targets(seg.q[k], seg.qd[k], idx)
            h.elapsed_s = self.t - h.t_start
            yield
        bot.segment = None
        if idx:
            bot.robot.set_targets(seg.goal, np.zeros(len(seg.goal)), idx)
        bot.q = np.array(seg.goal)
        bot.driving = False
        if seg.action == "attach":
            self._attach(bot, h.args[self.PART])
        elif seg.action == "release":
            self._detach(bot)

    def _run(self, h: SkillHandle, bot: Bot, segs) -> Iterator:
        for seg in segs:
            yield from self._follow(h, bot, seg)

    def _attach(self, bot: Bot, part_id: int) -> None:
        part = self.parts[part_id]
        rel = offset_in(bot.pad, part.entity)
        want = -(self.lab.part.size[2] / 2 + self.lab.robot.grasp_clearance)  # the part's centre below the pad
        miss = math.hypot(rel.p[0], rel.p[1], rel.p[2] - want)
        if miss > 0.02:
            raise SkillError(f"the pad missed {self.PART} {part_id} by {miss:.3f} m")
        bot.grip, bot.held = hold(self.scene, bot.pad, part.entity, part.body, rel), part
        part.state = "carried"

    def _detach(self, bot: Bot) -> None:
        if bot.held is None:
            return
        let_go(bot.grip)
        bot.grip = bot.held = None

    # ---- the people's hands ---------------------------------------------------------------------------------------
    def _g_hands(self, part: Part, end: sapien.Pose, seconds: float) -> Iterator:
        """Move ``part`` kinematically from where it is to ``end`` over ``seconds``: up, across, down (hands)."""
        part.body.set_kinematic(True)
        q = list(end.q)
        for p in lift_path(part.pose.p, end.p, 0.05, max(1, int(round(seconds / self.h)))):
            part.body.set_kinematic_target(sapien.Pose(list(p), q))
            yield

    def _link_poses(self, bot: Bot) -> dict:
        return bot.robot.link_poses()

    def refusal(self, member: str, skill: str, part: int, seconds: float | None) -> str:
        """Why the world cannot start this skill now ("" when it can): what every lab refuses, then the lab's
        rules (``lab_refusal``)."""
        if member not in self.members():
            return f"no member {member!r} in this world (members: {', '.join(self.members())})"
        if member in self._runs:
            return f"{member} is busy with {self._doing(self._runs[member].handle)}"
        if part not in self.parts:
            return f"no {self.PART} {part!r} ({self.PART}s {self._part_ids()})"
        if seconds is not None and not (math.isfinite(seconds) and seconds >= 0):
            return f"seconds must be finite and >= 0, got {seconds!r}"
        p = self.parts[part]
        if p.reserved_by is not None:
            return f"{self.PART} {part} is being moved by {p.reserved_by}"
        return self.lab_refusal(member, skill, p, seconds)

    def _doing(self, h: SkillHandle) -> str:
        return str(h.subtask)

    def _part_ids(self) -> str:
        return ", ".join(map(str, self.parts))

    # ---- the lab's own ---------------------------------------------------------------------------------------------
    def lab_refusal(self, member: str, skill: str, part: Part, seconds: float | None) -> str:
        """Why the lab's rules do not let this skill start now ("" when they do)."""
        return ""

    def _free(self, member: str) -> None:
        """``member``'s skill ended: free what it claimed (stations, the shelf)."""

    def _hand_pose(self, av):
        raise NotImplementedError

    def _watch(self) -> list[WorldEvent]:
        """The monitor's events of this substep (zones entered and left, violations)."""
        return []

    def _heard(self, event: WorldEvent) -> None:
        """What the world does with one of the monitor's events."""

    def published_poses(self) -> tuple[list[tuple[str, float, float, float]], dict[int, list[float]]]:
        """For ``world/state``: (member, x, y, heading) of every body, and each part's pose [x, y, z, qw, qx, qy, qz]."""
        raise NotImplementedError
