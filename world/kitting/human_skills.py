"""The participant's skills in the kitting lab (000 IV.B): place a block on a spot, remove one.

The avatar walks at 1.3 m/s along ``world.kitting.walking``'s paths; a block it carries is kinematic and follows
its hand (``world.grasping.lift_path`` when it picks or puts down). Before it works at the shared table it waits
while the light is on (the robot's lease, see ``world.kitting.world``).
"""

from __future__ import annotations

import math

import sapien

from protocols.events import BlockPicked, BlockPlaced, BlockStored
from world.grasping import lift_path
from world.kitting.lab import workspace_and_index
from world.kitting.scene import Block
from world.kitting.walking import plan_path, walk_time
from world.skills import SkillError, SkillHandle


class HumanSkills:
    """The human's skills (a part of ``KittingWorld``: it needs the scene, ``avatar``, ``_light`` and ``_start``).
    Each skill is a generator that yields once a physics substep."""

    def _g_walk(self, h, goal, phase: str):
        w = self.avatar.start_walk(self.t, plan_path(self.lab, self.avatar.xy, goal))
        h.phase = phase
        while self.avatar.walk is w:
            yield
            if self.t >= w.t0 + w.duration - 1e-9:
                break
        self.avatar.xy = w.goal
        h.detail["walked_m"] = float(h.detail.get("walked_m", 0.0)) + w.length

    def _g_move_block(self, h, block: Block, start, end, seconds: float, phase: str, lift: float = 0.1):
        """Carry ``block`` (kinematic) from ``start`` to ``end`` over ``seconds``: up, across, down."""
        h.phase = phase
        q = list(block.entity.pose.q)
        for p in lift_path(start, end, lift, max(1, int(round(seconds / self.h)))):
            self._human_hand_target = sapien.Pose(list(p), q)
            yield

    def _human_take(self, block: Block) -> None:
        block.reserved = True
        block.state = "human"
        block.body.set_kinematic(True)
        self._human_held = block
        self._human_hand_target = block.entity.pose

    def _human_let_go(self) -> Block:
        block = self._human_held
        self._human_hand_target = None
        block.body.set_kinematic(False)
        block.body.set_linear_velocity([0, 0, 0])
        block.body.set_angular_velocity([0, 0, 0])
        block.state = "free"
        block.reserved = False
        self._human_held = None
        return block

    def _human_follow_hand(self):
        """While walking, the carried block rides in the hand."""
        if self._human_held is not None:
            p = self.avatar.hand_position()
            self._human_hand_target = sapien.Pose(list(p), list(self._human_held.entity.pose.q))

    def _g_walk_carrying(self, h, goal, phase):
        w = self.avatar.start_walk(self.t, plan_path(self.lab, self.avatar.xy, goal))
        h.phase = phase
        while True:
            self._human_follow_hand()
            yield
            if self.avatar.walk is not w or self.t >= w.t0 + w.duration - 1e-9:
                break
        self._human_follow_hand()
        h.detail["walked_m"] = float(h.detail.get("walked_m", 0.0)) + w.length

    def _human_source(self, color: str):
        """A free block of ``color`` for the human: on its table of that colour, else delivered by the belt."""
        table = self.lab.table_of("human", color)
        stand = table.standoff()
        best, best_d = None, math.inf
        for b in self.blocks.values():
            if b.color != color or b.reserved or b.state not in ("table", "free"):
                continue
            p = b.entity.pose.p
            if table.contains_xy(p[0], p[1]) and self._rests_on(p, table.height):
                d = math.hypot(p[0] - stand.x, p[1] - stand.y)
                if d < best_d:
                    best, best_d = b, d
        if best is not None:
            return best, (stand.x, stand.y), table.name
        for b in self.blocks.values():
            if b.color == color and b.state == "delivered" and not b.reserved:
                return b, tuple(self.lab.conveyor.human_stand), "conveyor"
        return None, None, None

    def _g_wait_light(self, h):
        while self._light:
            h.phase = "waiting_for_light"
            yield
        self._human_at_shared = True

    def _expected_human(self, legs) -> float:
        return sum(walk_time(self.lab, a, b) for a, b in legs)

    def _g_human_place(self, h, color, spot):
        workspace_and_index(spot)
        hp = self.lab.human
        st = self.lab.shared_table
        stand_shared = st.human_stand(spot)
        if self._human_held is not None and self._human_held.color != color:
            yield from self._g_put_away(h, self._human_held, "put_back")  # left in hand by a failed skill
        if self._human_held is None:
            block, stand, source = self._human_source(color)
            if block is None:
                raise SkillError(f"no free {color} block for the human")
            block.reserved = True
            h.expected_s = self._expected_human([(self.avatar.xy, stand), (stand, stand_shared)]) + hp.handling_s
            yield from self._g_walk(h, stand, f"walk_to_{source}")
            p0 = block.entity.pose.p
            self.avatar.face(p0[:2])
            self._human_take(block)
            yield from self._g_move_block(h, block, p0, self.avatar.hand_position(), hp.pick_s, "pick")
            self._events.append(BlockPicked(t=self.t, member=self.human_name, block=block.id, color=block.color,
                                            source=source))
        else:
            block = self._human_held
            h.expected_s = self._expected_human([(self.avatar.xy, stand_shared)]) + hp.place_s
        h.detail.update(block=block.id, color=color, spot=spot)
        yield from self._g_walk_carrying(h, stand_shared, "walk_to_shared")
        yield from self._g_wait_light(h)
        if spot in self.spot_blocks():
            self._human_at_shared = False
            raise SkillError(f"spot {spot} is occupied")
        target = self.planner.spot_target(spot)
        self.avatar.face(target[:2])
        settle = min(0.2, hp.place_s / 3)
        yield from self._g_move_block(h, block, block.entity.pose.p, target, hp.place_s - settle, "place")
        self._human_let_go()
        for _ in range(int(round(settle / self.h))):
            yield
        self._human_at_shared = False
        got = self.spot_of_position(block.entity.pose.p)
        if got != spot:
            raise SkillError(f"{block.id} came to rest {'on spot %d' % got if got else 'off the spots'}")
        block.state = "spot"
        self._events.append(BlockPlaced(t=self.t, member=self.human_name, spot=spot, color=block.color, block=block.id))

    def _free_slot(self, table, color):
        """A free place for a ``color`` block on ``table``: an empty slot of its row, else the back row."""
        half = self.lab.block_size / 2
        cands = [xyz for c, _k, xyz in table.slots() if c == color] + table.put_away_slots()
        for x, y, z in cands:
            if all(b is self._human_held or b is self._held
                   or math.hypot(b.entity.pose.p[0] - x, b.entity.pose.p[1] - y) > self.lab.block_size * 1.2
                   for b in self.blocks.values()):
                return (x, y, z + half + 0.002)
        return None

    def _g_human_remove(self, h, spot):
        workspace_and_index(spot)
        hp = self.lab.human
        if self.spot_blocks().get(spot) is None:
            raise SkillError(f"spot {spot} is empty")
        if self._human_held is not None:
            yield from self._g_put_away(h, self._human_held, "put_back")  # left in hand by a failed skill
        stand_shared = self.lab.shared_table.human_stand(spot)
        h.expected_s = self._expected_human([(self.avatar.xy, stand_shared)]) + hp.handling_s
        yield from self._g_walk(h, stand_shared, "walk_to_shared")
        yield from self._g_wait_light(h)
        block = self.spot_blocks().get(spot)
        if block is None:
            self._human_at_shared = False
            raise SkillError(f"spot {spot} is empty")
        p0 = block.entity.pose.p
        self.avatar.face(p0[:2])
        self._human_take(block)
        yield from self._g_move_block(h, block, p0, self.avatar.hand_position(), hp.pick_s, "pick")
        self._human_at_shared = False
        self._events.append(BlockPicked(t=self.t, member=self.human_name, block=block.id, color=block.color,
                                        source=f"spot:{spot}"))
        h.detail.update(block=block.id, color=block.color, spot=spot)
        yield from self._g_put_away(h, block, "put_away")

    def _g_put_away(self, h, block, phase: str):
        """Carry the block in hand to its colour's table of the human and put it down there."""
        table = self.lab.table_of("human", block.color)
        slot = self._free_slot(table, block.color)
        if slot is None:
            raise SkillError(f"no free slot for {block.id} on {table.name}")
        stand = table.standoff()
        h.expected_s += self._expected_human([(self.avatar.xy, (stand.x, stand.y))])
        yield from self._g_walk_carrying(h, (stand.x, stand.y), f"walk_to_{table.name}")
        self.avatar.face(slot[:2])
        yield from self._g_move_block(h, block, block.entity.pose.p, slot, self.lab.human.place_s, phase)
        self._human_let_go()
        block.state, block.reserved = "table", False
        self._events.append(BlockStored(t=self.t, member=self.human_name, block=block.id, color=block.color,
                                        table=table.name))

    def _human_cleanup(self) -> None:
        self._human_at_shared = False

    # human skills (public) -----------------------------------------------------------------------------------
    def human_place(self, color: str, spot: int) -> SkillHandle:
        """Walk to the table of ``color``, pick a block, walk to the shared table, (wait for the light), place."""
        return self._start("human", "human_place", self._g_human_place, {"color": color, "spot": int(spot)},
                           self._human_cleanup)

    def human_remove(self, spot: int) -> SkillHandle:
        """Walk to the shared table, (wait for the light), take the block off ``spot``, put it back on its table."""
        return self._start("human", "human_remove", self._g_human_remove, {"spot": int(spot)}, self._human_cleanup)
