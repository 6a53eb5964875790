"""The fetch/build lab in SAPIEN physics (001 Fig. 2; 003 eqs. 1-12): the PR2, two human avatars, eight part kits,
the stations.

``FetchBuildWorld(lab, seed)`` builds the scene (``world.fetchbuild.scene``) and runs skills over simulated time;
``step(dt)`` advances physics in fixed substeps (250 Hz by default) and every running skill (generators, one
``next`` a substep, as in ``world.kitting.world``).

Skills, one at a time per member: ``fetch(member, kit, seconds=None)`` (the PR2's in
``world.fetchbuild.robot_skills``, the humans' in ``world.fetchbuild.human_skills``) and ``build(member, kit,
seconds)`` (humans only). A refused skill ends at once, failed, with the reason.

Stations: one member at a station at a time (003 eq. 10). A member heading for a fetching station claims it; one
that finds it claimed waits at the station's queue point until the holder has left the station's zone.
``world.zones.StationMonitor`` checks with FCL, by conservative advancement (exact at every step where a change
is possible), that no two bodies are in one station's zone and that members keep their separation distances.

``events()`` returns and clears the facts (``protocols.events``) in time order; ``poses()`` is a snapshot for
publishing; ``kit_state()`` maps each kit to at_station | carried | fetched | building | built.
"""

from __future__ import annotations

import math
from typing import Iterator

import numpy as np

from protocols.events import KitFetched, StationEntered, StationLeft, StationQueued, WorldEvent
from world.fetchbuild.human_skills import HumanSkills
from world.fetchbuild.lab import FetchBuildLab
from world.fetchbuild.motions import PR2Planner, phases_duration
from world.fetchbuild.robot_skills import PR2Skills
from world.fetchbuild.scene import Kit, FetchBuildScene
from world.robots.pr2 import PR2
from world.estop import Brake
from world.geometry import Pose2, yaw_quat
from world.skills import Running, RunsUntil, SkillError, SkillHandle
from world.zones import StationMonitor


class FetchBuildWorld(FetchBuildScene, PR2Skills, HumanSkills, RunsUntil):
    """The lab in physics with its skills. ``robot`` / ``humans`` rename the lab's members (same order)."""

    RUN_DT = 0.5

    def __init__(self, lab: FetchBuildLab, seed: int = 0, rate_hz: float = 250.0,
                 robot: str | None = None, humans: tuple[str, ...] | None = None):
        self.lab = lab
        self.seed = seed
        self.rate = float(rate_hz)
        self.h = 1.0 / self.rate
        self._rng = np.random.default_rng(seed)
        self.robot_name = robot or self.lab.robot.name
        names = tuple(humans) if humans is not None else tuple(h.name for h in self.lab.humans)
        if len(names) != len(self.lab.humans):
            raise ValueError(f"the lab has {len(self.lab.humans)} humans, got names {names}")
        self.human_names = names
        self._spec = {n: h for n, h in zip(names, self.lab.humans)}  # member -> its HumanSpec in the lab
        if len({self.robot_name, *names}) != 1 + len(names):
            raise ValueError(f"member names must be distinct, got {self.robot_name!r} and {names}")
        self._steps = 0
        self._t_goal = 0.0
        self._events: list[WorldEvent] = []
        self._skill_ids = 0
        self._runs: dict[str, Running] = {}
        self._brake: Brake | None = None  # the emergency stop is engaged: the PR2 is held (world.estop)
        self._give_way_at = 0.0  # when the walkers next look ahead for each other
        self._claims: dict[str, str] = {}  # station -> the member holding it
        self._entered: set[tuple[str, str]] = set()  # (station, member) the holder has been inside
        self._queues: dict[str, list[str]] = {}
        self._home_station = {n: self._spec[n].build_station for n in names}
        self.planner = PR2Planner(self.lab, rate=self.rate)
        self._build_scene()
        self.monitor = StationMonitor(self.lab, self.robot_name, names, PR2)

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
        if self._brake is not None:
            self._brake.step()
        for member in list(self._runs):
            if self._brake is None or member != self.robot_name:  # the robot's skill waits; humans go on
                self._tick(member)
        self._give_way(t_next)
        for av in self.avatars.values():
            av.update(t_next)
            if av.carrying is not None and not av.carrying.moving:
                av.carrying.body.set_kinematic_target(self._hand_pose(av))
        self.scene.step()
        self._steps += 1
        held = self._held
        events = self.monitor.step(
            self.t, self._robot_link_poses,
            (lambda: (held.pose.p, held.pose.q)) if held is not None else (lambda: None),
            {n: av.xy for n, av in self.avatars.items()})
        for e in events:
            if isinstance(e, StationEntered) and self._claims.get(e.station) == e.member:
                self._entered.add((e.station, e.member))
            elif isinstance(e, StationLeft) and (e.station, e.member) in self._entered \
                    and e.station not in self._build_station_names():
                self._release(e.station, e.member)  # a fetching station is free once its holder has left
        self._events.extend(events)

    def _tick(self, member: str) -> None:
        run = self._runs[member]
        try:
            next(run.gen)
        except StopIteration:
            self._end(member, True)
        except (SkillError, ValueError) as e:  # a motion the planner cannot make fails the skill too
            self._end(member, False, str(e))

    def _end(self, member: str, ok: bool, reason: str = "") -> None:
        h = self._runs.pop(member).handle
        for station in [s for s, m in self._claims.items() if m == member]:
            self._release(station, member)
        for q in self._queues.values():
            if member in q:
                q.remove(member)
        for kit in self.kits.values():
            if kit.reserved_by == member:
                kit.reserved_by = None
        self._events.append(h.finish(self.t, ok, reason))

    def events(self) -> list[WorldEvent]:
        out, self._events = self._events, []
        return out

    def restore(self, t: float, kits: dict[int, tuple[str, str, str]], robot_base: Pose2 | None = None,
                humans: dict[str, tuple[float, float, float]] | None = None) -> None:
        """Rebuild the state a recording gives (``world.fetchbuild.restore``): the clock at ``t``; each kit of
        ``kits`` (kit -> (state, by, station)) fetched or built, on its build-area slot; the PR2's base and the
        humans where they stood. A kit in hand when the world died lies where it started (a departure)."""
        import sapien

        for k, (state, by, station) in kits.items():
            kit = self.kits.get(k)
            if kit is None:
                continue
            x, y, z = self.lab.slot_center(k)
            kit.entity.set_pose(sapien.Pose([x, y, z], yaw_quat(self.lab.build_area.robot_yaw)))
            kit.body.set_linear_velocity([0.0, 0.0, 0.0])
            kit.body.set_angular_velocity([0.0, 0.0, 0.0])
            kit.state, kit.by, kit.station, kit.reserved_by = state, by, station, None
        if robot_base is not None:
            q = self.planner.ready_q(robot_base)
            self._q_cmd = q
            self.robot.set_qpos(q)
        for name, (x, y, yaw) in (humans or {}).items():
            av = self.avatars.get(name)
            if av is not None:
                av.xy, av.heading, av.walk = (x, y), yaw, None
                av.body.set_kinematic_target(sapien.Pose([x, y, 0.0], yaw_quat(yaw)))
        self._steps = int(round(t * self.rate))
        self._t_goal = self.t

    def emergency_stop(self, engaged: bool) -> None:
        """Engage: the PR2's skill stops advancing and the PR2 is held (``world.estop.Brake``). Release: it
        goes on from where it was held."""
        if engaged and self._brake is None:
            self._brake = Brake(self.robot, self.h)
        elif not engaged:
            self._brake = None

    @property
    def stopped(self) -> bool:
        return self._brake is not None

    def cancel(self, member: str, reason: str = "cancelled") -> SkillHandle | None:
        """Stop ``member``'s skill where physics has it (a carried kit stays in hand, a build stays partly done);
        its end is a SkillFailed with ``reason``. None when it runs nothing."""
        run = self._runs.get(member)
        if run is None:
            return None
        run.gen.close()
        if member == self.robot_name:  # stopped mid-motion: hold here, and plan the next motion from here
            q = self.robot.qpos()
            self._q_cmd = q
            self.robot.set_targets(q, np.zeros(len(q)), range(len(q)))
        self._end(member, False, reason)
        return run.handle

    # ---- expected durations (for the peer's replies; the humans' in ``HumanSkills``) -------------------------------
    def robot_fetch_seconds(self, kit: int) -> float:
        """The PR2's fetch of ``kit`` from where it is now (no queueing)."""
        return phases_duration(PR2Planner(self.lab, sample=False).fetch(self._q_cmd, kit))

    # ---- skills (public) --------------------------------------------------------------------------------------------
    def fetch(self, member: str, kit: int, seconds: float | None = None, request: int | None = None) -> SkillHandle:
        """Fetch ``kit`` (see the module doc). The robot ignores ``seconds``: its motions set its time.
        ``request``: the member's request id its end names."""
        if member == self.robot_name:
            return self._start(member, "fetch", kit, seconds, self._g_robot_fetch, request)
        return self._start(member, "fetch", kit, seconds, self._g_human_fetch, request)

    def build(self, member: str, kit: int, seconds: float, station: str | None = None,
              request: int | None = None) -> SkillHandle:
        """Build ``kit`` at ``station`` (default: the member's own build station if free, else a free one)."""
        return self._start(member, "build", kit, seconds, lambda h, k: self._g_human_build(h, k, station), request)

    def _start(self, member: str, skill: str, kit: int, seconds, gen_fn, request: int | None = None) -> SkillHandle:
        self._skill_ids += 1
        h = SkillHandle(self._skill_ids, skill, member, self.t, {"kit": int(kit)}, subtask=f"{skill}{int(kit)}",
                        requested_s=None if seconds is None else float(seconds), request=request)
        problem = self._refuse(member, skill, kit, seconds)
        if problem:
            self._events.append(h.finish(self.t, False, problem))
            return h
        self.kits[kit].reserved_by = member
        self._runs[member] = Running(h, gen_fn(h, kit))
        return h

    def _refuse(self, member, skill, kit, seconds) -> str:
        if member not in self.members():
            return f"no member {member!r} in this world (members: {', '.join(self.members())})"
        if member in self._runs:
            r = self._runs[member].handle
            return f"{member} is busy with {r.skill} of kit {r.args['kit']}"
        if kit not in self.kits:
            return f"no kit {kit!r} (kits {min(self.kits)}..{max(self.kits)})"
        if seconds is not None and not (math.isfinite(seconds) and seconds >= 0):
            return f"seconds must be finite and >= 0, got {seconds!r}"
        k = self.kits[kit]
        if k.reserved_by is not None:
            return f"kit {kit} is being moved by {k.reserved_by}"
        if skill == "fetch" and k.state != "at_station":
            return f"kit {kit} is already fetched ({self.kit_state()[kit]})"
        if skill == "build":
            if member == self.robot_name:
                return "the robot only fetches"
            if seconds is None:
                return "a build needs seconds (how long the member means to take)"
            if k.state != "fetched":
                return f"kit {kit} is {self.kit_state()[kit].replace('_', ' ')}, not fetched: it cannot be built"
        return ""

    # ---- stations -----------------------------------------------------------------------------------------------------
    def _release(self, station: str, member: str) -> None:
        if self._claims.get(station) == member:
            del self._claims[station]
        self._entered.discard((station, member))

    def _g_acquire(self, h: SkillHandle, station: str, go_queue) -> Iterator:
        """Claim ``station`` for ``h.member``; if it is held (or others wait), wait at the queue point
        (``go_queue()`` moves there) until the holder has left and it is this member's turn."""
        member = h.member
        queue = self._queues.setdefault(station, [])
        if station not in self._claims and not queue:
            self._claims[station] = member
            return
        self._events.append(StationQueued(t=self.t, member=member, station=station))
        queue.append(member)
        h.phase = f"queue_{station}"
        yield from go_queue()
        h.phase = f"wait_{station}"
        while station in self._claims or queue[0] != member:
            yield
        queue.pop(0)
        self._claims[station] = member

    def _put_down(self, kit: Kit, center, state: str, by: str) -> None:
        if not self._rests_at(kit, center):  # the kit keeps its state: it is not where it should be
            p = kit.pose.p
            raise SkillError(f"kit {kit.id} came to rest at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}), "
                             f"not at ({center[0]:.3f}, {center[1]:.3f}, {center[2]:.3f})")
        kit.state, kit.by, kit.reserved_by = state, by, None  # a fetched kit may be asked for a build at once
        if state == "fetched":
            self._events.append(KitFetched(t=self.t, member=by, kit=kit.id))
