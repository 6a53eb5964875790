"""What both world peers do each tick: step the physics to the tick's time, publish every event it
produced (as it is: the worlds name their bodies by member), and the poses soon after anything moved."""
from __future__ import annotations

from typing import ClassVar

from protocols.events import ZoneViolation
from protocols.messages import Tick
from protocols.peer import Peer


class LabPeer(Peer):
    """A world peer; the lab's own class gives ``world``, ``moves`` and ``_publish_state``."""

    moves: ClassVar[tuple[type, ...]] = ()  # events after which the poses are published at once
    next_state = 0.0  # simulated time of the next regular pose publication

    def step_and_publish(self, tick: Tick) -> None:
        self.world.step(max(0.0, tick.time - self.world.t))
        moved = False
        for event in self.world.events():
            if isinstance(event, ZoneViolation):
                self.log.error("zone violation: %s (%s) in %s by %.3f m", event.member, event.part or event.other,
                               event.zone, event.depth)
            self.publish(self.keys.world_event, event)
            moved |= isinstance(event, self.moves)
        if tick.time >= self.next_state or moved:
            self._publish_state()
            self.next_state = tick.time + self.params.state_every

    def _publish_state(self) -> None:
        raise NotImplementedError
