"""What the world says lies on each spot: the planner goes by it when a member's report differs (#17).

Kept from the world's events (``block_placed``, a ``block_picked`` from a spot, ``block_on_conveyor``) and from its
pose snapshots (``world_state.spots``, the colour physics finds on each spot). A member's report of a placement
or a removal is checked against it: where they differ the world is right, and the disagreement is recorded."""
from __future__ import annotations

from protocols import actions as A
from protocols.events import BlockOnConveyor, BlockPicked, BlockPlaced
from protocols.messages import WorldState

C = A.ActionCode
PLACING = (C.H1, C.H4, C.R1)
TAKING = (C.H3, C.R3)


class SpotWatch:
    def __init__(self) -> None:
        self.spots: dict[int, str | None] = {}
        self.heard = False  # a world is in the team (its events came)
        self.disagreements: list[dict] = []

    def hear(self, body) -> None:
        if isinstance(body, BlockPlaced):
            self.spots[body.spot] = body.color
        elif isinstance(body, BlockPicked) and body.source.startswith("spot:"):
            self.spots[int(body.source.split(":", 1)[1])] = None
        elif isinstance(body, BlockOnConveyor):
            self.spots[body.spot] = None
        elif isinstance(body, WorldState) and body.spots:
            self.spots.update({i + 1: c for i, c in enumerate(body.spots)})
        else:
            return
        self.heard = True

    def happened(self, activity) -> bool | None:
        """Has ``activity`` (a placement or a removal) happened in physics? None without a world to say."""
        if not self.heard or activity is None or activity.code not in PLACING + TAKING:
            return None
        there = self.spots.get(activity.subtask)
        return there is not None if activity.code in PLACING else there is None

    def settle(self, activity, reported_ok: bool, member: str, t: float) -> bool:
        """Did ``activity`` happen? The world's word where there is a world (a disagreement is recorded)."""
        happened = self.happened(activity)
        if happened is None:
            return reported_ok
        there = self.spots.get(activity.subtask)
        if happened != reported_ok:
            self.disagreements.append({"t": t, "member": member, "action": activity.code.value,
                                       "subtask": activity.subtask, "reported_ok": reported_ok,
                                       "world": there or "empty"})
        return happened
