"""The fetch/build lab in SAPIEN physics (001 Fig. 2; 003 eqs. 1-12): the PR2, two human avatars, eight part kits,
the stations.

``FetchBuildWorld(lab, seed)`` builds the scene (``world.fetchbuild.scene``) and runs skills over simulated time
(``world.dispatch.world.DispatchWorld``: fixed substeps, 50 Hz by default, every running skill a generator).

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

from typing import Iterator

import sapien

from protocols.events import KitFetched, StationEntered, StationLeft, StationQueued, WorldEvent
from world.dispatch.world import DispatchWorld
from world.motion import RATE_HZ
from world.fetchbuild.human_skills import HumanSkills
from world.fetchbuild.lab import FetchBuildLab
from world.fetchbuild.motions import PR2Planner, phases_duration
from world.dispatch.restore import Recorded
from world.fetchbuild.robot_skills import PR2Skills
from world.fetchbuild.scene import Kit, FetchBuildScene
from world.robots.pr2 import PR2
from world.geometry import Pose2, yaw_quat
from world.skills import SkillError, SkillHandle
from world.zones import StationMonitor


class FetchBuildWorld(FetchBuildScene, PR2Skills, HumanSkills, DispatchWorld):
    """The lab in physics with its skills. ``robot`` / ``humans`` rename the lab's members (same order)."""

    PART = "kit"

    VIEW_LAB = "fetchbuild"

    def __init__(self, lab: FetchBuildLab, seed: int = 0, rate_hz: float = RATE_HZ,
                 robot: str | None = None, humans: tuple[str, ...] | None = None):
        super().__init__(lab, seed, rate_hz)
        self.robot_name = robot or self.lab.robot.name
        names = tuple(humans) if humans is not None else tuple(h.name for h in self.lab.humans)
        if len(names) != len(self.lab.humans):
            raise ValueError(f"the lab has {len(self.lab.humans)} humans, got names {names}")
        self.human_names = names
        self._spec = {n: h for n, h in zip(names, self.lab.humans)}  # member -> its HumanSpec in the lab
        if len({self.robot_name, *names}) != 1 + len(names):
            raise ValueError(f"member names must be distinct, got {self.robot_name!r} and {names}")
        self._give_way_at = 0.0  # when the walkers next look ahead for each other
        self._claims: dict[str, str] = {}  # station -> the member holding it
        self._entered: set[tuple[str, str]] = set()  # (station, member) the holder has been inside
        self._queues: dict[str, list[str]] = {}
        self._home_station = {n: self._spec[n].build_station for n in names}
        self.planner = PR2Planner(self.lab, rate=self.rate)
        self._build_scene()
        self.monitor = StationMonitor(self.lab, self.robot_name, names, PR2)

    # ---- each substep (``DispatchWorld._substep``) -------------------------------------------------------------------
    def _move_people(self, t_next: float) -> None:
        self._give_way(t_next)
        super()._move_people(t_next)

    def _watch(self) -> list[WorldEvent]:
        held = self._held
        return self.monitor.step(
            self.t, self._robot_link_poses,
            (lambda: (held.pose.p, held.pose.q)) if held is not None else (lambda: None),
            {n: av.xy for n, av in self.avatars.items()})

    def _heard(self, e: WorldEvent) -> None:
        if isinstance(e, StationEntered) and self._claims.get(e.station) == e.member:
            self._entered.add((e.station, e.member))
        elif isinstance(e, StationLeft) and (e.station, e.member) in self._entered \
                and e.station not in self._build_station_names():
            self._release(e.station, e.member)  # a fetching station is free once its holder has left

    def _free(self, member: str) -> None:
        for station in [s for s, m in self._claims.items() if m == member]:
            self._release(station, member)
        for q in self._queues.values():
            if member in q:
                q.remove(member)

    def restore(self, t: float, kits: dict[int, tuple[str, str, str]], robot_base: Pose2 | None = None,
                humans: dict[str, tuple[float, float, float]] | None = None) -> None:
        """Rebuild the state a recording gives (``world.dispatch.restore``): the clock at ``t``; each kit of
        ``kits`` (kit -> (state, by, station)) fetched or built, on its build-area slot; the PR2's base and the
        humans where they stood. A kit in hand when the world died lies where it started (a departure)."""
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

    def restore_from(self, rec: Recorded) -> None:
        """The lab a recording gives (``world.dispatch.restore``: the dispatch wing's, as the pilot world takes it)."""
        base = rec.bodies.get(self.robot_name)
        self.restore(rec.t, rec.parts, None if base is None else Pose2(*base),
                     {n: p for n, p in rec.bodies.items() if n != self.robot_name})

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

    def _doing(self, h: SkillHandle) -> str:
        return f"{h.skill} of kit {h.args['kit']}"

    def _part_ids(self) -> str:
        return f"{min(self.kits)}..{max(self.kits)}"

    def lab_refusal(self, member, skill, k: Kit, seconds) -> str:
        kit = k.id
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
