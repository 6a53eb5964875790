"""The world peer: the kitting lab in SAPIEN physics as a member of the team.

It steps physics with the clock, serves the skill interface of the simulated bodies
(``skill/<member>``: the Fetch and the participant's avatar; requests, cancels and the
emergency stop as ``world.lab_peer`` says), and publishes every physical fact
(``world/event``: the ``protocols.events`` the world reports, as they are) and the poses
(``world/state``)."""
from __future__ import annotations

from pathlib import Path

import msgspec

from protocols.actions import COLORS
from protocols.events import BlockOnConveyor, BlockPicked, BlockPlaced, SkillFailed
from protocols.messages import Envelope, Pose, SkillRequest, Tick, WorldState

from ..lab_peer import LabPeer
from .lab import N_SPOTS, load_lab
from .restore import read_recording

SKILLS = {"robot": ("pick_and_place", "return_block", "navigate"), "human": ("place", "remove")}
MOVES_BLOCKS = (BlockPlaced, BlockOnConveyor, BlockPicked)  # a pose publication follows soon after these


class WorldSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    lab: str  # the scenario file of the lab (the team file gives it, e.g. deploy/scenarios/kitting-lab.toml)
    robot: str = "fetch"  # the member whose body is the simulated Fetch
    human: str = "participant"  # the member whose body is the avatar
    state_every: float = 1.0  # simulated seconds between pose publications
    view_every: float = 0.2  # simulated seconds between the 3D view's frames (world.view; 0: none)


class WorldPeer(LabPeer):
    kind = "world"
    settings_type = WorldSettings
    moves = MOVES_BLOCKS

    def setup(self) -> None:
        from .world import KittingWorld  # SAPIEN is imported by the world peer only

        p = self.params
        self.world = KittingWorld(load_lab(p.lab), seed=self.settings.seed, robot=p.robot, human=p.human)
        self.bodies = {p.robot: "robot", p.human: "human"}
        if self.settings.restarted and self.settings.recording and Path(self.settings.recording).exists():
            rec = read_recording(self.settings.recording, p.robot, p.human)  # a restart: the lab as recorded
            self.world.restore(rec.t, rec.on_spots, rec.robot_base, rec.avatar)
            self.now = rec.t
            self.log.warning("restarted: the lab rebuilt from %s at t=%.1f: %d blocks on the spots",
                             self.settings.recording, rec.t, len(rec.on_spots))
        self.world.enable_view(p.view_every)
        self.serve_bodies(self.bodies)

    def check(self, env: Envelope, req: SkillRequest) -> str:
        body = self.bodies.get(req.member)
        if body is None or env.sender != req.member:
            return f"{env.sender!r} has no body here to move for {req.member!r}"
        if req.skill not in SKILLS[body]:
            return f"the {body} has no skill {req.skill!r}; it has {', '.join(SKILLS[body])}"
        if req.skill != "navigate" and not (isinstance(req.subtask, int) and 1 <= req.subtask <= N_SPOTS):
            return f"{req.skill} needs a spot 1..{N_SPOTS}, got {req.subtask!r}"
        if req.skill in ("pick_and_place", "place") and req.color not in COLORS:
            return f"{req.skill} needs a color of {', '.join(COLORS)}, got {req.color!r}"
        if self.world.busy(body) or any(q[0].member == req.member for q in self.queued):
            running = self.world.running(body)
            return f"the {body} is busy with {(running.skill if running else req.skill)}"
        return ""

    def on_tick(self, tick: Tick) -> None:
        self.start_due(tick)
        self.step_and_publish(tick)

    def start(self, req: SkillRequest):
        w = self.world
        start = {
            "pick_and_place": lambda: w.robot_pick_and_place(req.color, req.subtask),
            "return_block": lambda: w.robot_return(req.subtask),
            "navigate": lambda: w.navigate(req.target),
            "place": lambda: w.human_place(req.color, req.subtask),
            "remove": lambda: w.human_remove(req.subtask),
        }[req.skill]
        try:
            handle = start()
        except (ValueError, KeyError) as e:  # a target the lab does not know
            self._publish_end(SkillFailed(t=w.t, member=req.member, skill=req.skill, reason=str(e),
                                          subtask=req.subtask, color=req.color, request=req.id))
            return None
        handle.subtask, handle.color = req.subtask, req.color  # its end names the spot and color asked for
        return handle  # (never refused here: ``check`` turned a busy body down already)

    def _publish_state(self) -> None:
        (x, y, yaw), avatar, held = self.world.state_poses()
        p = self.params
        poses = [Pose(p.robot, x, y, 0.0, yaw), Pose(p.human, *avatar[:2], 0.0, avatar[2])]
        for block, (bx, by, bz) in held.items():
            poses.append(Pose(block, bx, by, bz))
        contents = self.world.spot_contents()
        spots = tuple(contents[i] for i in range(1, N_SPOTS + 1))
        self.publish(self.keys.world_state, WorldState(poses=tuple(poses), light=self.world.light_on, spots=spots))

    def teardown(self) -> None:
        self.log.info("world: %.1f s simulated, %d zone violations", self.world.t, self.world.zones.violations)
