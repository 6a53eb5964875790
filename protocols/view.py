"""What a 3D viewer needs of the lab, as the world publishes it (``view/model``, ``view/frames``).

``ViewModel``: every body of the lab as physics has it, its collision shapes (the world has no visuals: these
are what a viewer draws), which member a body belongs to, the robots' joint names, and the separation zones
as boxes. The world publishes it once it has built its scene and again every 30 simulated seconds or so (with
a keyframe), so a viewer that joins late draws the lab from then on.

``ViewFrames``: the poses the world sampled during one tick (every ``view_every`` simulated seconds, inside the
tick, so a viewer gets motion finer than the ticks). A frame lists only the bodies that moved since the frame
before it (a keyframe lists every body that can move), the robots' joint values when they changed, each zone's
occupants and whether it is violated, the light, and the path ahead of each moving member.

Poses are ``[x, y, z, qw, qx, qy, qz]`` in the lab's frame (metres, z up). A capsule's or cylinder's axis is
its shape frame's x axis (SAPIEN's convention).
"""
from __future__ import annotations

from typing import Annotated, Literal

import msgspec

from .base import Seconds, _Body

Vec3 = tuple[float, float, float]
Pose7 = Annotated[tuple[float, ...], msgspec.Meta(min_length=7, max_length=7)]
ShapeKind = Literal["box", "capsule", "cylinder", "sphere"]


class ViewShape(msgspec.Struct, frozen=True, array_like=True):
    """One collision shape of a body. ``size``: a box's half extents (x, y, z); a capsule's or cylinder's
    radius and half length; a sphere's radius."""

    body: str
    kind: ShapeKind
    size: tuple[float, ...]
    pose: Pose7  # in the body's frame
    color: str  # "#rrggbb"


class ViewBody(msgspec.Struct, frozen=True, array_like=True):
    """A body (a frame): ``member`` whose body it is ("" for the lab's furniture and parts); ``static`` bodies
    never move, their pose is given here once."""

    name: str  # a robot's link is "<robot>/<link>"
    member: str = ""
    static: bool = False
    pose: Pose7 = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # where it was when the model was taken


class ViewRobot(msgspec.Struct, frozen=True, array_like=True):
    name: str  # the articulation: its links are "<name>/<link>"
    member: str
    joints: tuple[str, ...]  # the active joints, in the order of ``ViewJoints.values``


class ViewZone(msgspec.Struct, frozen=True, array_like=True):
    """A separation zone as an axis-aligned box (000 IV.B; 003 eq. 10; 004 eqs. 6-7)."""

    name: str
    lo: Vec3
    hi: Vec3
    kind: str = ""  # what it separates ("human_area", "station", ...)


class ViewModel(_Body, frozen=True, tag="view_model"):
    """The lab's bodies, their shapes, the robots and the zones, as a viewer draws them (at the start, and again
    now and then for a viewer that joins late)."""

    lab: str  # "kitting" | "fetchbuild" | "pilot"
    t: Seconds = 0.0
    bodies: tuple[ViewBody, ...] = ()
    shapes: tuple[ViewShape, ...] = ()
    robots: tuple[ViewRobot, ...] = ()
    zones: tuple[ViewZone, ...] = ()


class BodyPose(msgspec.Struct, frozen=True, array_like=True):
    name: str
    pose: Pose7


class ViewJoints(msgspec.Struct, frozen=True, array_like=True):
    robot: str
    values: tuple[float, ...]


class ZoneState(msgspec.Struct, frozen=True, array_like=True):
    name: str
    occupants: tuple[str, ...] = ()  # members (kitting: "<member>:<part>") inside it
    violated: bool = False  # someone is inside who must keep out, or two where one may be


class ViewPath(msgspec.Struct, frozen=True, array_like=True):
    """Where a member's body is going: points (x, y, z) from where it is to the end of its current motion."""

    member: str
    points: tuple[Vec3, ...]


class ViewFrame(msgspec.Struct, frozen=True, array_like=True):
    t: Seconds
    poses: tuple[BodyPose, ...] = ()
    joints: tuple[ViewJoints, ...] = ()
    zones: tuple[ZoneState, ...] = ()
    light: bool | None = None  # None: the lab has no warning light
    paths: tuple[ViewPath, ...] = ()
    key: bool = False  # a keyframe: ``poses`` holds every body that can move


class ViewFrames(_Body, frozen=True, tag="view_frames"):
    """The frames the world sampled during one tick, in time order."""

    frames: tuple[ViewFrame, ...]


__all__ = ["ViewModel", "ViewFrames", "ViewFrame", "ViewShape", "ViewBody", "ViewRobot", "ViewZone", "BodyPose",
           "ViewJoints", "ZoneState", "ViewPath", "ShapeKind"]
