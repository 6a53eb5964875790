"""A Fetch-like mobile manipulator built from primitives, declared ManiSkill3-style.

The class ``Fetch`` declares the links (collision shapes only: boxes, capsules, one cylinder), the joints with
Fetch's real offsets and limits (fetch_description URDF: joint origins, position limits, velocity limits;
Fetch's published limits: base 1.0 m/s and 0.35 m/s^2, torso 0..0.386 m at 0.1 m/s, arm 1.256/1.0/1.57/1.5/1.57/2.26/2.26 rad/s),
keyframes, and the controller configuration (PD joint drives in acceleration mode, tracking Ruckig
trajectories with velocity feed-forward). ``Fetch.build(scene)`` makes a SAPIEN articulation and returns a
``FetchRobot`` handle.

The mobile base is modelled as ManiSkill models it: a fixed root link, then prismatic x, prismatic y and
revolute yaw joints. Accelerations and jerks are not published for Fetch; the values marked *chosen* are ours.

Link gravity is switched off: Fetch's joint controllers compensate gravity, so the drives here only track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

_S2 = math.sqrt(0.5)
# Quaternions (w, x, y, z) that turn a joint frame's x axis (SAPIEN's joint axis) onto a link axis.
_AXIS_QUAT = {
    "x": (1.0, 0.0, 0.0, 0.0),
    "y": (_S2, 0.0, 0.0, _S2),
    "-y": (_S2, 0.0, 0.0, -_S2),
    "z": (_S2, 0.0, -_S2, 0.0),
}
Q_X_TO_Z = _AXIS_QUAT["z"]  # also turns a capsule / cylinder (SAPIEN: along x) upright

ROBOT_COLLISION_BIT = 1 << 3  # g2 "ignore" bit shared by all robot shapes (and a held block): no self-collision


@dataclass(frozen=True)
class Shape:
    """A collision primitive in its link's frame. Capsules and cylinders run along the shape's local x."""

    kind: str  # "box" | "capsule" | "cylinder"
    size: tuple[float, ...]  # box: half sizes (3); capsule / cylinder: (radius, half_length)
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)

    def bounding_radius(self) -> float:
        """Distance from the link origin that the shape can reach."""
        p = math.hypot(*self.pos)
        if self.kind == "box":
            return p + math.hypot(*self.size)
        r, h = self.size
        return p + h + r


@dataclass(frozen=True)
class JointSpec:
    name: str
    type: str  # "fixed" | "prismatic" | "revolute" | "continuous"
    origin: tuple[float, float, float]  # in the parent link's frame
    axis: str = "x"  # "x" | "y" | "-y" | "z" in the parent frame
    limits: tuple[float, float] = (-math.inf, math.inf)
    velocity: float = 0.0  # real maximum velocity (m/s or rad/s)
    acceleration: float = 0.0  # *chosen* Ruckig acceleration limit
    jerk: float = 0.0  # *chosen* Ruckig jerk limit
    group: str = ""  # controller group


@dataclass(frozen=True)
class LinkSpec:
    name: str
    parent: str | None
    joint: JointSpec | None
    mass: float
    shapes: tuple[Shape, ...] = ()


@dataclass(frozen=True)
class DriveConfig:
    stiffness: float
    damping: float
    force_limit: float = 1e10
    mode: str = "acceleration"


@dataclass(frozen=True)
class Keyframe:
    qpos: tuple[float, ...]  # in active-joint order (Fetch.joint_names)


def _capsule_x(length: float, radius: float) -> Shape:
    """A capsule from the link origin to ``length`` along x."""
    return Shape("capsule", (radius, length / 2), (length / 2, 0.0, 0.0))


def _j(name, type_, origin, axis="x", limits=(-math.inf, math.inf), velocity=0.0, acceleration=0.0,
       jerk=0.0, group=""):
    return JointSpec(name, type_, origin, axis, limits, velocity, acceleration, jerk, group)


ARM_ACC = 1.5  # rad/s^2, *chosen*
ARM_JERK = 10.0  # rad/s^3, *chosen*


class Fetch:
    """Declarative Fetch: links, joints, limits, keyframes, controllers."""

    uid = "fetch"
    base_radius = 0.28
    tcp_link = "gripper_link"  # the TCP is the gripper link's origin, between the finger pads

    links: tuple[LinkSpec, ...] = (
        LinkSpec("root", None, None, 1.0),
        LinkSpec("base_x_link", "root", _j("base_x", "prismatic", (0, 0, 0), "x", (-50, 50), 1.0, 0.35, 1.0, "base"), 1.0),
        LinkSpec("base_y_link", "base_x_link", _j("base_y", "prismatic", (0, 0, 0), "y", (-50, 50), 1.0, 0.35, 1.0, "base"), 1.0),
        LinkSpec("base_link", "base_y_link",
                 _j("base_yaw", "revolute", (0, 0, 0), "z", (-1000.0, 1000.0), 1.0, 1.0, 4.0, "base"), 70.0,
                 (Shape("cylinder", (0.28, 0.175), (0.0, 0.0, 0.195), Q_X_TO_Z),)),
        LinkSpec("torso_lift_link", "base_link",
                 _j("torso_lift_joint", "prismatic", (-0.086875, 0.0, 0.37743), "z", (0.0, 0.38615), 0.1, 0.2, 2.0, "torso"),
                 10.8, (Shape("box", (0.11, 0.15, 0.3), (0.0, 0.0, 0.3)),)),
        LinkSpec("head_link", "torso_lift_link", _j("head_joint", "fixed", (0.195655, 0.0, 0.661)), 2.3,
                 (Shape("box", (0.08, 0.13, 0.08)),)),
        LinkSpec("shoulder_pan_link", "torso_lift_link",
                 _j("shoulder_pan_joint", "revolute", (0.119525, 0.0, 0.34858), "z", (-1.6056, 1.6056), 1.256, ARM_ACC, ARM_JERK, "arm"),
                 2.5, (_capsule_x(0.117, 0.06),)),
        LinkSpec("shoulder_lift_link", "shoulder_pan_link",
                 _j("shoulder_lift_joint", "revolute", (0.117, 0.0, 0.06), "y", (-1.221, 1.518), 1.0, ARM_ACC, ARM_JERK, "arm"),
                 2.6, (_capsule_x(0.219, 0.055),)),
        LinkSpec("upperarm_roll_link", "shoulder_lift_link",
                 _j("upperarm_roll_joint", "continuous", (0.219, 0.0, 0.0), "x", (-math.inf, math.inf), 1.57, ARM_ACC, ARM_JERK, "arm"),
                 2.3, (_capsule_x(0.133, 0.055),)),
        LinkSpec("elbow_flex_link", "upperarm_roll_link",
                 _j("elbow_flex_joint", "revolute", (0.133, 0.0, 0.0), "y", (-2.251, 2.251), 1.5, ARM_ACC, ARM_JERK, "arm"),
                 2.2, (_capsule_x(0.197, 0.05),)),
        LinkSpec("forearm_roll_link", "elbow_flex_link",
                 _j("forearm_roll_joint", "continuous", (0.197, 0.0, 0.0), "x", (-math.inf, math.inf), 1.57, ARM_ACC, ARM_JERK, "arm"),
                 1.6, (_capsule_x(0.1245, 0.05),)),
        LinkSpec("wrist_flex_link", "forearm_roll_link",
                 _j("wrist_flex_joint", "revolute", (0.1245, 0.0, 0.0), "y", (-2.16, 2.16), 2.26, ARM_ACC, ARM_JERK, "arm"),
                 1.7, (_capsule_x(0.1385, 0.045),)),
        LinkSpec("wrist_roll_link", "wrist_flex_link",
                 _j("wrist_roll_joint", "continuous", (0.1385, 0.0, 0.0), "x", (-math.inf, math.inf), 2.26, ARM_ACC, ARM_JERK, "arm"),
                 1.4, (_capsule_x(0.06, 0.045),)),
        LinkSpec("gripper_link", "wrist_roll_link", _j("gripper_axis", "fixed", (0.16645, 0.0, 0.0)), 1.5,
                 (Shape("box", (0.045, 0.065, 0.03), (-0.075, 0.0, 0.0)),)),
        LinkSpec("l_gripper_finger_link", "gripper_link",
                 _j("l_gripper_finger_joint", "prismatic", (0.0, 0.0, 0.0), "y", (0.0, 0.05), 0.05, 0.5, 10.0, "gripper"),
                 0.1, (Shape("box", (0.03, 0.007, 0.013), (0.0, 0.007, 0.0)),)),
        LinkSpec("r_gripper_finger_link", "gripper_link",
                 _j("r_gripper_finger_joint", "prismatic", (0.0, 0.0, 0.0), "-y", (0.0, 0.05), 0.05, 0.5, 10.0, "gripper"),
                 0.1, (Shape("box", (0.03, 0.007, 0.013), (0.0, -0.007, 0.0)),)),
    )

    controller_configs: dict[str, DriveConfig] = {
        "base": DriveConfig(stiffness=4e4, damping=4e2),
        "torso": DriveConfig(stiffness=4e4, damping=4e2),
        "arm": DriveConfig(stiffness=4e4, damping=4e2),
        "gripper": DriveConfig(stiffness=4e3, damping=1.3e2),
    }

    # Active joints: base_x, base_y, base_yaw, torso, 7 arm joints, l finger, r finger.
    joint_names: tuple[str, ...] = tuple(l.joint.name for l in links if l.joint and l.joint.type != "fixed")

    keyframes: dict[str, Keyframe] = {
        # torso down, arm folded back over the base, gripper closed
        "rest": Keyframe((0.0, 0.0, 0.0, 0.0, 1.32, 1.40, -0.2, 1.72, 0.0, 1.66, 0.0, 0.0, 0.0)),
    }

    @classmethod
    def link(cls, name: str) -> LinkSpec:
        for l in cls.links:
            if l.name == name:
                return l
        raise KeyError(name)

    @classmethod
    def joint(cls, name: str) -> JointSpec:
        for l in cls.links:
            if l.joint and l.joint.name == name:
                return l.joint
        raise KeyError(name)

    @classmethod
    def active_joints(cls) -> tuple[JointSpec, ...]:
        return tuple(cls.joint(n) for n in cls.joint_names)

    @classmethod
    def limits(cls) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(lower, upper, max velocity, max acceleration, max jerk) arrays in active-joint order."""
        js = cls.active_joints()
        return (np.array([j.limits[0] for j in js]), np.array([j.limits[1] for j in js]),
                np.array([j.velocity for j in js]), np.array([j.acceleration for j in js]),
                np.array([j.jerk for j in js]))

    @classmethod
    def children(cls, name: str) -> tuple[LinkSpec, ...]:
        return tuple(l for l in cls.links if l.parent == name)

    @classmethod
    def subtree_bound(cls, name: str) -> float:
        """How far any shape of link ``name`` or of its descendants can be from the link's origin,
        whatever the joint values: shape radii, joint offsets and prismatic travel along the chain."""
        link = cls.link(name)
        best = max((s.bounding_radius() for s in link.shapes), default=0.0)
        for c in cls.children(name):
            j = c.joint
            travel = max(abs(j.limits[0]), abs(j.limits[1])) if j.type == "prismatic" else 0.0
            best = max(best, math.hypot(*j.origin) + travel + cls.subtree_bound(c.name))
        return best

    @classmethod
    def horizontal_reach(cls) -> float:
        """A bound on the horizontal distance from the base's centre to any robot shape. Above the base,
        the torso slides and the shoulder pans about vertical axes only, so only their horizontal offsets
        count; the arm from the shoulder pan link on is bounded in 3-D."""
        torso = cls.joint("torso_lift_joint").origin
        pan = cls.joint("shoulder_pan_joint").origin
        arm = math.hypot(torso[0] + pan[0], torso[1] + pan[1]) + cls.subtree_bound("shoulder_pan_link")
        torso_shapes = math.hypot(torso[0], torso[1]) + max(
            max(math.hypot(*s.pos[:2]) + (math.hypot(*s.size) if s.kind == "box" else sum(s.size))
                for s in cls.link(n).shapes) + (math.hypot(*cls.link(n).joint.origin[:2]) if n == "head_link" else 0.0)
            for n in ("torso_lift_link", "head_link"))
        base = max(s.bounding_radius() for s in cls.link("base_link").shapes)
        return max(arm, torso_shapes, base)

    @classmethod
    def max_point_speed(cls) -> float:
        """A bound (m/s) on the speed of any point of the robot when every joint keeps its velocity limit:
        base speed + yaw rate x horizontal reach + each joint's speed x its lever arm; 25 % margin for
        tracking error."""
        base_lin = cls.joint("base_x").velocity  # the planner keeps the base's speed (x, y together) below it
        v = base_lin + cls.joint("base_yaw").velocity * cls.horizontal_reach()
        for l in cls.links:
            j = l.joint
            if j is None or j.group not in ("torso", "arm", "gripper"):
                continue
            v += j.velocity * (1.0 if j.type == "prismatic" else cls.subtree_bound(l.name))
        return 1.25 * v

    @classmethod
    def displacement_levers(cls, extra: float = 0.0) -> np.ndarray:
        """Per joint (in ``joint_names`` order): how far any point of the robot (and of what it holds, reaching
        ``extra`` beyond the gripper) moves at most per unit of that joint's motion; base x and y count together
        (``ZoneMonitor``: a point moves at most |d base xy| + sum |dq_j| * lever_j between two configurations)."""
        of_joint = {l.joint.name: l for l in cls.links if l.joint is not None}
        out = []
        for j in cls.active_joints():
            if j.name in ("base_x", "base_y"):
                out.append(0.0)  # the base's xy displacement is taken whole
            elif j.name == "base_yaw":
                out.append(cls.horizontal_reach() + extra)
            elif j.type == "prismatic":
                out.append(1.0)
            else:
                out.append(cls.subtree_bound(of_joint[j.name].name) + extra)
        return np.array(out)

    @classmethod
    def build(cls, scene, pose=None, name: str = "fetch") -> "FetchRobot":
        import sapien

        ab = scene.create_articulation_builder()
        builders = {}
        for spec in cls.links:
            parent = builders.get(spec.parent) if spec.parent else None
            lb = ab.create_link_builder(parent)
            lb.set_name(spec.name)
            lb.collision_groups = [1, 1, ROBOT_COLLISION_BIT, 0]
            for s in spec.shapes:
                sp = sapien.Pose(list(s.pos), list(s.quat))
                if s.kind == "box":
                    lb.add_box_collision(sp, half_size=list(s.size))
                elif s.kind == "capsule":
                    lb.add_capsule_collision(sp, radius=s.size[0], half_length=s.size[1])
                elif s.kind == "cylinder":
                    lb.add_cylinder_collision(sp, radius=s.size[0], half_length=s.size[1])
                else:
                    raise ValueError(s.kind)
            lb.set_mass_and_inertia(spec.mass, sapien.Pose(), _box_inertia(spec))
            if spec.joint is not None:
                j = spec.joint
                q = list(_AXIS_QUAT[j.axis])
                lo, hi = j.limits
                jtype = "revolute" if j.type == "continuous" else j.type
                if j.type == "revolute" and (hi - lo) > 2 * math.pi:
                    jtype = "revolute_unwrapped"
                limits = [[lo, hi]] if j.type in ("prismatic", "revolute") else [[-math.inf, math.inf]]
                if j.type == "fixed":
                    limits = []
                lb.set_joint_properties(jtype, limits, sapien.Pose(list(j.origin), q), sapien.Pose([0, 0, 0], q))
                lb.set_joint_name(j.name)
            builders[spec.name] = lb
        if pose is not None:
            ab.set_initial_pose(pose)
        art = ab.build(fix_root_link=True)
        art.set_name(name)
        return FetchRobot(cls, art)


def _box_inertia(spec: LinkSpec) -> list[float]:
    """Diagonal inertia of the link's mass spread over the bounding box of its shapes (a fair guess)."""
    if not spec.shapes:
        return [1e-2, 1e-2, 1e-2]
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for s in spec.shapes:
        r = s.bounding_radius() - math.hypot(*s.pos)
        p = np.array(s.pos)
        lo = np.minimum(lo, p - r)
        hi = np.maximum(hi, p + r)
    a, b, c = np.maximum(hi - lo, 0.02)
    m = spec.mass
    return [m * (b * b + c * c) / 12, m * (a * a + c * c) / 12, m * (a * a + b * b) / 12]


@dataclass
class FetchRobot:
    """Handle on a built Fetch articulation: joint targets in, joint positions and link poses out."""

    spec: type
    articulation: object
    joints: list = field(init=False)
    links: dict = field(init=False)

    BASE = slice(0, 3)
    TORSO = 3
    ARM = slice(4, 11)
    FINGERS = slice(11, 13)

    def __post_init__(self):
        by_name = {j.name: j for j in self.articulation.get_active_joints()}
        self.joints = [by_name[n] for n in self.spec.joint_names]
        self.links = {l.name: l for l in self.articulation.get_links()}
        self._shaped = [(name, link) for name, link, _ in self.shaped_links()]
        for spec_link in self.spec.links:
            self.links[spec_link.name].disable_gravity = True
        for jspec, joint in zip(self.spec.active_joints(), self.joints):
            cfg = self.spec.controller_configs[jspec.group]
            joint.set_drive_property(cfg.stiffness, cfg.damping, cfg.force_limit, cfg.mode)
            joint.set_friction(0.0)
        self.articulation.set_solver_position_iterations(4)
        self.articulation.set_solver_velocity_iterations(2)

    @property
    def dof(self) -> int:
        return len(self.joints)

    def qpos(self) -> np.ndarray:
        return np.asarray(self.articulation.get_qpos(), dtype=float)

    def set_qpos(self, q) -> None:
        """Teleport the joints and hold them there (targets = q, velocities zero)."""
        q = _checked(q, self.dof)
        self.articulation.set_qpos(q.astype(np.float32))
        self.articulation.set_qvel(np.zeros(self.dof, dtype=np.float32))
        self.set_targets(q, np.zeros(self.dof), range(self.dof))

    def set_keyframe(self, name: str) -> None:
        self.set_qpos(self.spec.keyframes[name].qpos)

    def set_targets(self, q, qd, indices) -> None:
        """Drive targets (positions and feed-forward velocities) for the joints in ``indices``. Not checked
        for NaN here (it runs every substep): ``world.motion`` checks every sampled segment it plans."""
        joints = self.joints
        for i in indices:
            j = joints[i]
            j.set_drive_target(float(q[i]))
            j.set_drive_velocity_target(float(qd[i]))

    def link_pose(self, name: str):
        return self.links[name].entity_pose

    def tcp_pose(self):
        return self.links[self.spec.tcp_link].entity_pose

    def base_xy(self) -> tuple[float, float]:
        q = self.articulation.get_qpos()
        return float(q[0]), float(q[1])

    def shaped_links(self):
        """(link name, link component, shapes) for every link that has collision shapes."""
        return [(l.name, self.links[l.name], l.shapes) for l in self.spec.links if l.shapes]

    def link_poses(self) -> dict:
        """Link name -> (p, q wxyz) as lists of Python floats, for every link with shapes (the zone monitors'
        input: one pose read a link, and float arithmetic, not NumPy scalars', in their loops)."""
        out = {}
        for name, link in self._shaped:
            pose = link.entity_pose
            out[name] = (pose.p.tolist(), pose.q.tolist())
        return out


def _checked(q, n: int) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (n,):
        raise ValueError(f"expected {n} joint values, got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"non-finite joint target {q!r} (NaN drives poison the articulation)")
    return q
