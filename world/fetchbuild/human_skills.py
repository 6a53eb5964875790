"""The humans' skills in the fetch/build lab (001 section 3.1; 003 eqs. 1-12): fetch a kit, build one.

- ``fetch``: walk to the kit's fetching station (claimed first; a member that finds it claimed waits at its queue
  point), spend the rest of ``seconds`` there inspecting, take the kit, carry it to its build-area slot, put it
  down.
- ``build``: walk to the kit's slot, take it, carry it to a free build station (the member's own first), put it
  down, build for the rest of ``seconds``.
A human who is given fewer ``seconds`` than walking and handling need takes what they need; the handle's note
(on the ``SkillDone``) says so. A human walks at the lab's speed along ``world.fetchbuild.durations.plan_walk``,
gives way to the others, and carries a kit as a kinematic body (``world.grasping.lift_path``).
"""

from __future__ import annotations

import math
from typing import Iterator

import sapien

from protocols.events import KitBuilt
from world.avatars import Avatar, Walk
from world.fetchbuild.durations import human_route, path_length, plan_walk, segment_clear
from world.fetchbuild.scene import Kit
from world.geometry import Pose2, Vec2, yaw_quat
from world.robots.pr2 import PR2
from world.skills import SkillError, SkillHandle

APPROACH_M = 0.7  # a human may come in to a standing point from this far behind it, past members beside it
GIVE_WAY_DT = 0.1  # s between a walker's looks ahead for other people
GIVE_WAY_LOOKAHEAD = 1.0  # s it looks ahead
GIVE_WAY_MAX = 10.0  # s a walk may wait for others in all


class HumanSkills:
    """The humans' skills (a part of ``FetchBuildWorld``: it needs the scene, ``avatars``, the stations' claims and
    ``_put_down``). A skill is a generator that yields once a physics substep."""

    # ---- how long a human needs (for the peer's replies) ----------------------------------------------------------
    def human_min_seconds(self, member: str, kind: str, kit: int) -> float:
        """The least time human ``member`` needs for a fetch / build of ``kit`` from where it stands now."""
        take, put = self._human_route(member, kind, kit)
        hp = self.lab.human
        walk = path_length(plan_walk(self.lab, self.avatars[member].xy, take)) + path_length(plan_walk(self.lab, take, put))
        return walk / hp.speed + hp.take_s + hp.put_s

    def _human_route(self, member: str, kind: str, kit: int) -> tuple[Vec2, Vec2]:
        if kind == "fetch":
            return human_route(self.lab, self._spec[member].name, kind, kit)
        take = self.lab.human_slot_stand(kit)
        stand = self.lab.build_station(self._choose_build_station(member, None)).stand(self.lab.human.clearance)
        return (take.x, take.y), (stand.x, stand.y)

    # ---- walking among the others -----------------------------------------------------------------------------
    def _give_way(self, t_next: float) -> None:
        """People do not walk into each other. Every GIVE_WAY_DT each walker looks GIVE_WAY_LOOKAHEAD
        ahead: if it would close in on a human walking earlier in the members' order, it waits (its walk
        is delayed) while the other passes; if it would close in on one standing in its way, it walks
        round them. A walk waits at most GIVE_WAY_MAX in all, so nobody waits forever."""
        if t_next < self._give_way_at:
            return
        self._give_way_at = t_next + GIVE_WAY_DT
        r2 = 2 * self.lab.human.radius + self.lab.separation.human_human + 0.05
        names = list(self.avatars)
        waiting = {n for n, a in self.avatars.items() if a.waiting}
        for k, name in enumerate(names):
            av = self.avatars[name]
            w, av.waiting = av.walk, False
            if w is None or av.waited_total >= GIVE_WAY_MAX:
                continue
            for n in names:
                o = self.avatars[n]
                if n == name or not self._closing_in(av, o, t_next, r2):
                    continue
                if o.walk is None or n in waiting:  # standing (or waiting) in the way: round them
                    avoid = self._standing_in_the_way(name) + ([(*o.xy, r2)] if o.walk is not None else [])
                    w.points, w.t0 = plan_walk(self.lab, av.xy, w.goal, avoid), t_next
                elif names.index(n) < k:
                    w.t0 += GIVE_WAY_DT  # wait here while they pass
                    av.waited_total += GIVE_WAY_DT
                    av.waiting = True
                    break

    def _standing_in_the_way(self, member: str) -> list[tuple[float, float, float]]:
        """(x, y, radius) of what a walker goes round: humans standing, the PR2 parked (with its separation)."""
        others = [(*o.xy, self.lab.human.radius) for n, o in self.avatars.items() if n != member and o.walk is None]
        if not self._driving:
            others.append((float(self._q_cmd[0]), float(self._q_cmd[1]),
                           math.hypot(PR2.base_half, PR2.base_half) + self.lab.separation.robot_human))
        return others

    @staticmethod
    def _closing_in(av: Avatar, o: Avatar, t: float, r2: float) -> bool:
        now = math.dist(av.xy, o.xy)
        for k in range(1, int(GIVE_WAY_LOOKAHEAD / GIVE_WAY_DT) + 1):
            tau = t + k * GIVE_WAY_DT
            d = math.dist(av.walk.at(tau)[0], o.walk.at(tau)[0] if o.walk is not None else o.xy)
            if d < r2 and d < now:
                return True
        return False

    def _hand_pose(self, av: Avatar) -> sapien.Pose:
        hp = self.lab.human
        r = hp.radius + 0.2
        z = hp.carry_height + self.lab.kit.size[2] / 2
        return sapien.Pose([av.xy[0] + r * math.cos(av.heading), av.xy[1] + r * math.sin(av.heading), z],
                           yaw_quat(av.heading))

    def _g_walk(self, h: SkillHandle, goal, phase: str, facing: float | None = None) -> Iterator:
        """Walk to ``goal``; ``facing``: the heading at the goal, to come in from behind it if members stand
        beside it."""
        av = self.avatars[h.member]
        others = self._standing_in_the_way(h.member)
        via = () if facing is None else ((goal[0] - APPROACH_M * math.cos(facing), goal[1] - APPROACH_M * math.sin(facing)),)
        w = Walk(plan_walk(self.lab, av.xy, goal, others, via), self.t, av.speed)
        av.walk, av.waited_total = w, 0.0
        h.phase = phase
        while av.walk is w:
            yield

    def _stand_for(self, member: str, stand: Pose2) -> Pose2:
        """``stand``, or the nearest point beside it along the table (one or two slot spacings) when another
        human stands there: the hands reach a kit from beside its slot."""
        lab = self.lab
        lx, ly = -math.sin(stand.yaw), math.cos(stand.yaw)
        others = [o.xy for n, o in self.avatars.items() if n != member and o.walk is None]
        for k in (0, 1, -1, 2, -2):
            d = k * lab.build_area.slot_spacing
            c = Pose2(stand.x + d * lx, stand.y + d * ly, stand.yaw)
            if all(math.dist((c.x, c.y), o) >= 2 * lab.human.radius for o in others) \
                    and segment_clear(lab, (c.x, c.y), (c.x, c.y)):
                return c
        return stand

    def _g_move_kit(self, h: SkillHandle, kit: Kit, end: sapien.Pose, seconds: float, phase: str) -> Iterator:
        """Move a kinematic kit from where it is to ``end`` over ``seconds``: up, across, down (hands)."""
        h.phase = phase
        yield from self._g_hands(kit, end, seconds)

    def _g_take(self, h: SkillHandle, kit: Kit, state: str) -> Iterator:
        av = self.avatars[h.member]
        av.face(kit.pose.p[:2])
        kit.state, kit.moving = state, True
        av.carrying = kit
        yield from self._g_move_kit(h, kit, self._hand_pose(av), self.lab.human.take_s, "take")
        kit.moving = False

    def _g_put(self, h: SkillHandle, kit: Kit, center, yaw: float) -> Iterator:
        av = self.avatars[h.member]
        av.face(center[:2])
        hp = self.lab.human
        settle = min(0.3, hp.put_s / 3)
        kit.moving = True
        drop = self.lab.robot.place_drop
        yield from self._g_move_kit(h, kit, sapien.Pose([center[0], center[1], center[2] + drop], yaw_quat(yaw)),
                                    hp.put_s - settle, "put")
        kit.body.set_kinematic(False)
        kit.body.set_linear_velocity([0, 0, 0])
        kit.body.set_angular_velocity([0, 0, 0])
        av.carrying, kit.moving = None, False
        for _ in range(int(round(settle / self.h))):
            yield

    def _g_hold_until(self, h: SkillHandle, t_end: float, phase: str) -> Iterator:
        h.phase = phase
        while self.t + self.h <= t_end + 1e-9:
            yield

    def _plan_rest(self, h: SkillHandle, remaining_min: float) -> float:
        """When the member's work at the station / build station should end: the rest of ``seconds`` after what
        is still needed; a note when ``seconds`` is too short."""
        if h.requested_s is None:
            return self.t + self.lab.human.inspection_s
        end = h.t_start + h.requested_s - remaining_min
        if end < self.t - 1e-9:
            h.note = (f"asked {h.requested_s:.1f} s; walking and handling need "
                      f"{self.t - h.t_start + remaining_min:.1f} s, which the member takes")
        return max(end, self.t)

    def _g_human_fetch(self, h: SkillHandle, kit_id: int) -> Iterator:
        lab, hp = self.lab, self.lab.human
        kit = self.kits[kit_id]
        station = lab.station_of(kit_id)
        stand, slot_stand = lab.human_station_stand(kit_id), lab.human_slot_stand(kit_id)
        h.expected_s = max(h.requested_s or 0.0, self.human_min_seconds(h.member, "fetch", kit_id))
        if h.requested_s is None:
            h.expected_s += hp.inspection_s
        yield from self._g_acquire(h, station.name, lambda: self._g_walk(h, station.queue, "to_queue"))
        yield from self._g_walk(h, (stand.x, stand.y), "to_station", stand.yaw)
        av = self.avatars[h.member]
        av.face(kit.pose.p[:2])
        walk_back = path_length(plan_walk(lab, (stand.x, stand.y), (slot_stand.x, slot_stand.y))) / hp.speed
        yield from self._g_hold_until(h, self._plan_rest(h, hp.take_s + walk_back + hp.put_s), "inspect")
        yield from self._g_take(h, kit, "carried")
        slot_stand = self._stand_for(h.member, slot_stand)
        yield from self._g_walk(h, (slot_stand.x, slot_stand.y), "to_build_area", slot_stand.yaw)
        slot = lab.slot_center(kit_id)
        yield from self._g_put(h, kit, slot, lab.build_area.robot_yaw)
        self._put_down(kit, slot, "fetched", h.member)

    def _choose_build_station(self, member: str, wanted: str | None) -> str:
        """``wanted``, else the member's own build station, else the first other one that is unclaimed and has
        nobody else in its zone; the member's own when all are taken (it then waits there)."""
        if wanted is not None:
            self.lab.build_station(wanted)
            return wanted
        names = [self._home_station[member]] + [s.name for s in self.lab.build_stations
                                                if s.name != self._home_station[member]]
        for s in names:
            others_in = any(s in self.monitor.inside[m] for m in self.members() if m != member)
            if self._claims.get(s) in (None, member) and not others_in:
                return s
        return names[0]

    def _free_place(self, station) -> int | None:
        kh = self.lab.kit.size[2]
        for i in range(len(station.places)):
            c = station.place_center(i, kh)
            held = {self._held.id if self._held else None} | {a.carrying.id for a in self.avatars.values() if a.carrying}
            if all(math.hypot(k.pose.p[0] - c[0], k.pose.p[1] - c[1]) > 0.1 for k in self.kits.values()
                   if k.id not in held):
                return i
        return None

    def _g_human_build(self, h: SkillHandle, kit_id: int, wanted: str | None) -> Iterator:
        lab, hp = self.lab, self.lab.human
        kit = self.kits[kit_id]
        name = self._choose_build_station(h.member, wanted)
        bs = lab.build_station(name)
        h.expected_s = max(h.requested_s, self.human_min_seconds(h.member, "build", kit_id))
        while name in self._claims and self._claims[name] != h.member:  # only when told to use a taken one
            h.phase = f"wait_{name}"
            yield
        self._claims[name] = h.member
        slot_stand, stand = self._stand_for(h.member, lab.human_slot_stand(kit_id)), bs.stand(hp.clearance)
        yield from self._g_walk(h, (slot_stand.x, slot_stand.y), "to_build_area", slot_stand.yaw)
        yield from self._g_take(h, kit, "building")
        yield from self._g_walk(h, (stand.x, stand.y), f"to_{name}", stand.yaw)
        place = self._free_place(bs)
        if place is None:
            raise SkillError(f"no free place for kit {kit_id} on {name}")
        center = bs.place_center(place, lab.kit.size[2])
        yield from self._g_put(h, kit, center, bs.front_yaw)
        if not self._rests_at(kit, center):
            raise SkillError(f"kit {kit_id} did not come to rest on {name}")
        yield from self._g_hold_until(h, self._plan_rest(h, 0.0), "build")
        kit.state, kit.by, kit.station = "built", h.member, name
        self._events.append(KitBuilt(t=self.t, member=h.member, kit=kit_id, station=name))
