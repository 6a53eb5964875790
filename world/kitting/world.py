"""The kitting lab in SAPIEN physics (000 IV.A): the Fetch, the human avatar, 72 blocks, the conveyor and the light.

``KittingWorld(lab, seed)`` builds the scene (``world.kitting.scene``) and runs skills over simulated time:
``step(dt)`` advances physics in fixed substeps (``world.motion.RATE_HZ``, 50 Hz) and every running skill, one generator
``next`` a substep.

Robot skills (``world.kitting.robot_skills``, one at a time): ``navigate(target)``, ``pick(color)``,
``place(spot)``, ``return_block(spot)`` and the composites ``robot_pick_and_place(color, spot)`` and
``robot_return(spot)``. Human skills (``world.kitting.human_skills``, one at a time): ``human_place(color, spot)``
and ``human_remove(spot)``.

The light: the robot holds a lease on the shared table from the moment it starts towards it (navigation to the
shared table, or an arm skill there) until its arm is back from the table or its skill ends (a robot idling at
the shared table does not keep the light on); while it holds the lease the light is on and the human waits
before placing or picking there (it may walk and pick at its own tables meanwhile). The robot in turn waits for
a human who is already handling a block at the shared table (a few seconds at most) before it turns the light
on, so the two never work on the shared table at once.

``events()`` returns, and clears, the physical facts (``protocols.events``, their ``member`` the names given as
``robot`` / ``human``) in order; ``poses()`` is a snapshot for publishing; ``spot_contents()`` reads, from
physics, which colour lies on each spot.
"""

from __future__ import annotations

import math

import numpy as np

from protocols.events import WorldEvent
from protocols.view import ViewPath, ViewZone, ZoneState
from world.estop import Brake
from world.geometry import Pose2, yaw_quat
from world.kitting.human_skills import HumanSkills
from world.kitting.lab import Lab
from world.kitting.motions import MotionPlanner
from world.motion import RATE_HZ
from world.kitting.robot_skills import RobotSkills
from world.kitting.scene import Block, KittingScene
from world.skills import Running, RunsUntil, SkillError, SkillHandle
from world.view import ViewedWorld, segment_ahead, walk_ahead
from world.zones import ZoneMonitor

ROLES = ("robot", "human")


class KittingWorld(KittingScene, RobotSkills, HumanSkills, ViewedWorld, RunsUntil):
    """The lab in physics with its skills. ``robot`` / ``human``: the members whose bodies are the Fetch and the
    avatar (the names on the events)."""

    def __init__(self, lab: Lab, seed: int = 0, rate_hz: float = RATE_HZ, robot: str = "robot", human: str = "human"):
        if robot == human:
            raise ValueError(f"the robot and the human need two names, got {robot!r} twice")
        self.lab = lab
        self.seed = seed
        self.robot_name, self.human_name = robot, human
        self._role = {robot: "robot", human: "human"}
        self.rate = float(rate_hz)
        self.h = 1.0 / self.rate
        self._rng = np.random.default_rng(seed)
        self._steps = 0
        self._t_goal = 0.0
        self._events: list[WorldEvent] = []
        self._skill_ids = 0
        self.planner = MotionPlanner(self.lab, rate=self.rate)
        self._build_scene()
        self.zones = ZoneMonitor(self.lab, robot=robot, human=human)
        self._light = False
        self._robot_lease = False
        self._human_at_shared = False
        self._runs: dict[str, Running | None] = {role: None for role in ROLES}
        self._held: Block | None = None  # by the robot
        self._grip = None  # the robot's hold on it (world.grasping.Grip)
        self._human_held: Block | None = None
        self._human_hand_target = None  # pose the carried block is driven to (kinematic)
        self._next_delivery_check = 0.0
        self._stopped_mid_motion = False  # a skill was cancelled or failed mid-motion: recover the arm first
        self._brake: Brake | None = None  # the emergency stop is engaged: the robot is held (world.estop)
        self._segment = None  # (the Ruckig segment the robot follows, when it started)

    # ---- the 3D view (world.view) ---------------------------------------------------------------------------
    VIEW_LAB = "kitting"

    def _view_member(self, name: str) -> str:
        return {"fetch": self.robot_name, "human_avatar": self.human_name}.get(name, "")

    def _view_zones(self) -> tuple[ViewZone, ...]:
        z = self.lab.zones
        return (ViewZone("human_area", tuple(z.human_area_min), tuple(z.human_area_max), kind="human_area"),
                ViewZone("robot_area", tuple(z.robot_area_min), tuple(z.robot_area_max), kind="robot_area"))

    def _view_zone_states(self) -> tuple[ZoneState, ...]:
        return tuple(ZoneState(name=z, occupants=parts, violated=bool(parts)) for z, parts in self.zones.inside().items())

    def _view_light(self) -> bool | None:
        return self._light

    def _view_paths(self) -> tuple[ViewPath, ...]:
        out = []
        if self._segment is not None:
            seg, t0 = self._segment
            pts = segment_ahead(seg, round((self.t - t0) * self.rate))
            if pts:
                out.append(ViewPath(member=self.robot_name, points=pts))
        pts = walk_ahead(self.avatar.walk, self.t)
        if pts:
            out.append(ViewPath(member=self.human_name, points=pts))
        return tuple(out)

    # ---- time ---------------------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._steps * self.h

    @property
    def light_on(self) -> bool:
        return self._light

    def step(self, dt: float) -> None:
        """Advance the simulation by ``dt`` seconds (in whole physics substeps; remainders carry over)."""
        if not (dt >= 0 and math.isfinite(dt)):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        self._t_goal += dt
        n = int(math.floor((self._t_goal - self.t) * self.rate + 1e-6))
        for _ in range(n):
            self._substep()

    def settle(self, seconds: float = 0.5) -> None:
        self.step(seconds)

    def _substep(self) -> None:
        t_next = self.t + self.h
        if self._brake is not None:
            self._brake.step()  # the robot's skill waits; the human walks on
            self._tick("human")
        else:
            for role in ROLES:
                self._tick(role)
        self.avatar.update(t_next)
        if self._human_hand_target is not None and self._human_held is not None:
            self._human_held.body.set_kinematic_target(self._human_hand_target)
        self._belt_body.set_entity_pose(self._belt_home)
        self._belt_body.set_kinematic_target(self._belt_next)
        self.scene.step()
        self._steps += 1
        self._view_step()
        t = self.t
        held = self._held
        self._events.extend(self.zones.step(
            t, self._robot_link_poses,
            (lambda: (held.entity.pose.p, held.entity.pose.q)) if held is not None else None,
            self.avatar.xy, self.robot.articulation.get_qpos()))
        if t >= self._next_delivery_check:
            self._next_delivery_check = t + 0.1
            self._check_deliveries()

    def _tick(self, role: str) -> None:
        run = self._runs[role]
        if run is None:
            return
        h = run.handle
        try:
            next(run.gen)
            h.elapsed_s += self.h
        except StopIteration:
            self._end(role, h.finish(self.t, True))
        except (SkillError, ValueError) as e:  # a motion the planner cannot make (out of reach) fails the skill too
            if run.cleanup:
                run.cleanup()
            if role == "robot":
                self._hold_robot_here()
            self._end(role, h.finish(self.t, False, str(e)))

    def _end(self, role: str, result: WorldEvent) -> None:
        self._events.append(result)
        self._runs[role] = None
        if role == "robot":
            self._release_lease()
        else:
            self._human_at_shared = False

    def events(self) -> list[WorldEvent]:
        out, self._events = self._events, []
        return out

    def emergency_stop(self, engaged: bool) -> None:
        """Engage: the robot's skill stops advancing and the robot is held (``world.estop.Brake``); the light
        stays as it was. Release: the skill goes on from where it was held."""
        if engaged and self._brake is None:
            self._brake = Brake(self.robot, self.h)
        elif not engaged:
            self._brake = None

    @property
    def stopped(self) -> bool:
        return self._brake is not None

    def running(self, who: str) -> SkillHandle | None:
        run = self._runs[self._role.get(who, who)]
        return run.handle if run is not None else None

    def cancel(self, who: str, reason: str = "cancelled") -> SkillHandle | None:
        """Stop the robot's or the human's skill where physics has it: a held block stays held, a placed one
        placed, the light goes off; its end is a SkillFailed with ``reason``. None when it runs nothing."""
        role = self._role.get(who, who)
        run = self._runs[role]
        if run is None:
            return None
        run.gen.close()
        if run.cleanup:
            run.cleanup()
        if role == "robot":
            self._hold_robot_here()
        self._end(role, run.handle.finish(self.t, False, reason))
        return run.handle

    def _hold_robot_here(self) -> None:
        """After a skill stopped mid-motion: the drives hold where the robot is, the next plan starts there, and the
        next skill first brings the arm back to its carry pose (``RobotSkills._g_recover``)."""
        q = self.robot.qpos()
        q[11:13] = self._q_cmd[11:13]  # the fingers keep their command (a held block stays held)
        self._q_cmd = q
        self.robot.set_targets(q, np.zeros(len(q)), range(len(q)))
        self._stopped_mid_motion = True

    # ---- skill plumbing -------------------------------------------------------------------------------------
    def _start(self, role: str, skill: str, gen_fn, args: dict, cleanup=None) -> SkillHandle:
        """Start a skill of the robot or the human; it is labelled with its ``spot`` and ``color`` (a peer may
        relabel it with the request it serves before the first step)."""
        self._skill_ids += 1
        h = SkillHandle(self._skill_ids, skill, self.robot_name if role == "robot" else self.human_name, self.t,
                        args, subtask=args.get("spot"), color=args.get("color"))
        running = self._runs[role]
        if running is not None:
            self._events.append(h.finish(self.t, False, f"busy with {running.handle.skill} #{running.handle.id}"))
            return h
        self._runs[role] = Running(h, gen_fn(h, **args), cleanup)
        return h

    def busy(self, who: str) -> bool:
        """Is the robot or the human (a role, or its member's name) running a skill?"""
        return self._runs[self._role.get(who, who)] is not None

    # ---- a restarted world ------------------------------------------------------------------------------------------
    def restore(self, t: float, on_spots: dict[int, str], robot_base: Pose2 | None = None,
                avatar: tuple[float, float, float] | None = None) -> None:
        """Rebuild the state a recording gives (``world.kitting.restore``): the clock at ``t``, each block of
        ``on_spots`` (spot -> block id, or ``any:<colour>``) lying on its spot, the robot's base and the avatar where they were.
        What was in hand or on the belt is not kept: it is back on its table (a departure, docs/faults.md)."""
        import sapien

        size = self.lab.block_size
        placed = set(on_spots.values())
        for spot, bid in on_spots.items():
            if bid.startswith("any:"):  # a block of that colour (which one was not recorded): one on a table
                color = bid.split(":", 1)[1]
                bid = next((b.id for b in self.blocks.values() if b.color == color and b.state == "table"
                            and b.id not in placed), "")
                placed.add(bid)
            b = self.blocks.get(bid)
            if b is None:
                continue
            x, y, z = self.lab.spot_position(spot)
            b.entity.set_pose(sapien.Pose([x, y, z + size / 2]))
            b.body.set_linear_velocity([0.0, 0.0, 0.0])
            b.body.set_angular_velocity([0.0, 0.0, 0.0])
            b.state, b.reserved = "spot", False
        if robot_base is not None:
            self.teleport_robot(robot_base, self.planner.ready_q(robot_base)[3:])
        if avatar is not None:
            av = self.avatar
            av.xy, av.heading, av.walk = (avatar[0], avatar[1]), avatar[2], None
            if av._body is not None:
                av._body.set_kinematic_target(sapien.Pose([avatar[0], avatar[1], 0.0], yaw_quat(avatar[2])))
        self._steps = int(round(t * self.rate))
        self._t_goal = self.t
        self._next_delivery_check = self.t
        self.zones.invalidate()

    # ---- test / fault hooks -------------------------------------------------------------------------------------
    def teleport_robot(self, base: Pose2, arm_q=None) -> None:
        """Put the robot (not running a skill) at ``base``; the arm keeps its pose unless ``arm_q`` is given."""
        if self._runs["robot"] is not None:
            raise RuntimeError("robot is running a skill")
        q = np.array(self._q_cmd)
        q[0], q[1], q[2] = base.x, base.y, base.yaw
        if arm_q is not None:
            q[3:] = arm_q
        self._q_cmd = q
        self.robot.set_qpos(q)
        self.zones.invalidate()
