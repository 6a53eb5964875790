"""``mixteam export RUN --mcap FILE``: a recording as an MCAP file that the Foxglove app opens as it is.

Channels (Foxglove's well-known protobuf schemas unless said otherwise):

``/tf``        FrameTransforms: every body of the lab (``protocols.view``) is a frame whose parent is ``world``;
               the static bodies once at 0 s, the moving ones at each view frame, the bodies that frame moved.
``/scene``     SceneUpdate: one entity per body (its shapes: boxes as cubes, cylinders, spheres, a capsule as a
               cylinder and two spheres), locked to the body's frame so it moves with ``/tf``; one text label
               per member; the separation zones as translucent cubes, pale / amber / red when free / occupied /
               violated, sent again whenever a zone's state changes.
``/log``       Log: every recorded message but the per-tick noise (tick, tick_ack, view_frames, view_model,
               world_state) as one line: ``name`` its sender, ``message`` its kind and its body as compact JSON,
               warning for an incident (``deploy.reports.data.INCIDENT_KINDS``), error for invalid or dropped.
``/schedule``, ``/board``, ``/belief``  the team's schedule, task board and belief as recorded (JSON, their
               JSON Schema from the msgspec type).
``/joints``    the robots' joint values when they change (JSON: ``RobotJoints``).
``/light``     the warning light when it changes (JSON: ``Light``), in a lab that has one.

Time base: every message's log time (and its header timestamp) is its simulated time since the session
started, in nanoseconds (Foxglove shows it as a date in January 1970: read the clock as seconds from the start).
"""
from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path

import foxglove
import msgspec
from foxglove import messages as fm
from foxglove.channels import FrameTransformsChannel, LogChannel, SceneUpdateChannel

from deploy.reports.data import INCIDENT_KINDS
from deploy.web.view3d.timeline import Timeline
from protocols.messages import KINDS
from protocols.view import ViewModel, ViewShape, ViewZone, ZoneState

NOISE_KINDS = ("tick", "tick_ack", "view_frames", "view_model", "world_state")
STATE_TOPICS = {"schedule": "/schedule", "task_board": "/board", "belief": "/belief"}
ZONE_RGBA = {"free": (0.6, 0.8, 1.0, 0.12), "occupied": (1.0, 0.7, 0.1, 0.3), "violated": (0.9, 0.1, 0.1, 0.45)}
LABEL_HEIGHT = 2.0  # metres above the floor where a member's name floats (at the model's pose)


class RobotJoints(msgspec.Struct, frozen=True):
    """One robot's joint values (``/joints``), in the order of ``joints``."""

    robot: str
    joints: tuple[str, ...]
    values: tuple[float, ...]


class Light(msgspec.Struct, frozen=True):
    """The lab's warning light (``/light``)."""

    on: bool


class ExportResult(msgspec.Struct, frozen=True):
    path: str
    messages: dict[str, int]  # per topic
    seconds: float  # wall time the export took
    size: int  # bytes


def _ns(t: float) -> int:
    return max(0, round(t * 1e9))


def _stamp(t: float) -> fm.Timestamp:
    ns = _ns(t)
    return fm.Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _pose(p) -> fm.Pose:
    """A ``protocols.view`` pose ``[x, y, z, qw, qx, qy, qz]`` as Foxglove's."""
    return fm.Pose(position=fm.Vector3(x=p[0], y=p[1], z=p[2]),
                   orientation=fm.Quaternion(x=p[4], y=p[5], z=p[6], w=p[3]))


def _qmul(a, b) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def _along_x(p, d: float) -> tuple[float, ...]:
    """Pose ``p`` moved by ``d`` along its own x axis (a capsule's end caps)."""
    w, x, y, z = p[3:7]
    ax = (1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y))  # the rotated x axis
    return (p[0] + d * ax[0], p[1] + d * ax[1], p[2] + d * ax[2], *p[3:7])


_X_FROM_Z = (0.7071067811865476, 0.0, 0.7071067811865476, 0.0)  # +90 deg about y: Foxglove's z axis onto x


def _color(hexrgb: str, a: float = 1.0) -> fm.Color:
    h = hexrgb.lstrip("#")
    return fm.Color(r=int(h[0:2], 16) / 255, g=int(h[2:4], 16) / 255, b=int(h[4:6], 16) / 255, a=a)


def _shape(s: ViewShape, prims: dict[str, list]) -> None:
    """Add shape ``s`` to an entity's primitives (SAPIEN's capsule/cylinder axis is x, Foxglove's z)."""
    color = _color(s.color)
    if s.kind == "box":
        prims["cubes"].append(fm.CubePrimitive(pose=_pose(s.pose), color=color,
                                               size=fm.Vector3(x=2 * s.size[0], y=2 * s.size[1], z=2 * s.size[2])))
    elif s.kind == "sphere":
        d = 2 * s.size[0]
        prims["spheres"].append(fm.SpherePrimitive(pose=_pose(s.pose), color=color, size=fm.Vector3(x=d, y=d, z=d)))
    else:
        r, half = s.size[0], s.size[1]
        axis = (*s.pose[:3], *_qmul(tuple(s.pose[3:7]), _X_FROM_Z))
        prims["cylinders"].append(fm.CylinderPrimitive(pose=_pose(axis), color=color, bottom_scale=1.0, top_scale=1.0,
                                                       size=fm.Vector3(x=2 * r, y=2 * r, z=2 * half)))
        if s.kind == "capsule":
            for end in (-half, half):
                prims["spheres"].append(fm.SpherePrimitive(pose=_pose(_along_x(s.pose, end)), color=color,
                                                           size=fm.Vector3(x=2 * r, y=2 * r, z=2 * r)))


def body_entities(model: ViewModel, t: float) -> list[fm.SceneEntity]:
    """Every body's shapes as one entity in the body's frame, and one name label per member."""
    prims: dict[str, dict[str, list]] = {}
    for s in model.shapes:
        _shape(s, prims.setdefault(s.body, {"cubes": [], "cylinders": [], "spheres": []}))
    out = [fm.SceneEntity(timestamp=_stamp(t), frame_id=body, id=f"body:{body}", frame_locked=True, **p)
           for body, p in prims.items()]
    bodies = {b.name: b for b in model.bodies}
    anchors = {r.member: f"{r.name}/base_link" for r in model.robots if f"{r.name}/base_link" in bodies}
    for b in model.bodies:
        if b.member:
            anchors.setdefault(b.member, b.name)  # a robot's base link, else the member's first body
    for member, body in anchors.items():
        z = max(0.3, LABEL_HEIGHT - bodies[body].pose[2])
        text = fm.TextPrimitive(pose=_pose((0.0, 0.0, z, 1.0, 0.0, 0.0, 0.0)), billboard=True, font_size=16.0,
                                scale_invariant=True, color=fm.Color(r=0.1, g=0.1, b=0.1, a=1.0), text=member)
        out.append(fm.SceneEntity(timestamp=_stamp(t), frame_id=body, id=f"label:{member}", frame_locked=True,
                                  texts=[text]))
    return out


def zone_state(z: ZoneState) -> str:
    return "violated" if z.violated else "occupied" if z.occupants else "free"


def zone_entity(zone: ViewZone, state: str, t: float) -> fm.SceneEntity:
    center = tuple((lo + hi) / 2 for lo, hi in zip(zone.lo, zone.hi))
    size = [hi - lo for lo, hi in zip(zone.lo, zone.hi)]
    r, g, b, a = ZONE_RGBA[state]
    cube = fm.CubePrimitive(pose=_pose((*center, 1.0, 0.0, 0.0, 0.0)), color=fm.Color(r=r, g=g, b=b, a=a),
                            size=fm.Vector3(x=size[0], y=size[1], z=size[2]))
    return fm.SceneEntity(timestamp=_stamp(t), frame_id="world", id=f"zone:{zone.name}", cubes=[cube],
                          metadata=[fm.KeyValuePair(key="state", value=state),
                                    fm.KeyValuePair(key="kind", value=zone.kind)])


def transforms(poses, t: float) -> fm.FrameTransforms:
    """``(name, pose7)`` pairs as one FrameTransforms message, each body a child of ``world``."""
    return fm.FrameTransforms(transforms=[fm.FrameTransform(
        timestamp=_stamp(t), parent_frame_id="world", child_frame_id=name,
        translation=fm.Vector3(x=p[0], y=p[1], z=p[2]), rotation=fm.Quaternion(x=p[4], y=p[5], z=p[6], w=p[3]))
        for name, p in poses])


def _inline(schema: dict) -> dict:
    """msgspec's JSON Schema with every ``$ref`` into ``$defs`` replaced by its definition (a viewer that
    reads the schema for its fields need not resolve references)."""
    defs = schema.get("$defs", {})

    def walk(node, seen: tuple[str, ...]):
        if isinstance(node, dict):
            ref = node.get("$ref", "")
            if ref.startswith("#/$defs/"):
                name = ref.removeprefix("#/$defs/")
                return {} if name in seen else walk(defs[name], seen + (name,))  # {}: a recursive type, any value
            return {k: walk(v, seen) for k, v in node.items() if k != "$defs"}
        if isinstance(node, list):
            return [walk(v, seen) for v in node]
        return node

    return walk(schema, ())


def json_schema(t: type) -> foxglove.Schema:
    return foxglove.Schema(name=f"mixteam.{t.__name__}", encoding="jsonschema",
                           data=json.dumps(_inline(msgspec.json.schema(t))).encode())


class _Events:
    """What goes into the file, collected first and written in time order (channels only for what occurs)."""

    def __init__(self, ctx: foxglove.Context):
        self.ctx = ctx
        self.channels: dict[str, object] = {}
        self.items: list[tuple[float, str, object]] = []

    def channel(self, topic: str, schema_type: type | None = None):
        if topic not in self.channels:
            typed = {"/tf": FrameTransformsChannel, "/scene": SceneUpdateChannel, "/log": LogChannel}.get(topic)
            self.channels[topic] = (typed(topic, context=self.ctx) if typed else
                                    foxglove.Channel(topic, schema=json_schema(schema_type), message_encoding="json",
                                                     context=self.ctx))
        return self.channels[topic]

    def add(self, t: float, topic: str, msg, schema_type: type | None = None) -> None:
        self.channel(topic, schema_type)
        self.items.append((t, topic, msg))

    def write(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for t, topic, msg in sorted(self.items, key=lambda e: e[0]):
            self.channels[topic].log(msg, log_time=_ns(t))
            counts[topic] = counts.get(topic, 0) + 1
        return counts


def _view(ev: _Events, tl: Timeline) -> None:
    model = tl.model
    if model is not None:
        ev.add(0.0, "/tf", transforms([(b.name, b.pose) for b in model.bodies if b.static], 0.0))
        ev.add(0.0, "/scene", fm.SceneUpdate(entities=body_entities(model, 0.0)))
    zones = {z.name: z for z in model.zones} if model else {}
    robots = {r.name: r for r in model.robots} if model else {}
    zone_was: dict[str, str] = {}
    light_was = None
    for f in tl.frames:
        if f.poses:
            ev.add(f.t, "/tf", transforms([(p.name, p.pose) for p in f.poses], f.t))
        changed = [zone_entity(zones[z.name], s, f.t) for z in f.zones
                   if z.name in zones and zone_was.get(z.name) != (s := zone_state(z))]
        zone_was.update({z.name: zone_state(z) for z in f.zones})
        if changed:
            ev.add(f.t, "/scene", fm.SceneUpdate(entities=changed))
        for j in f.joints:
            names = robots[j.robot].joints if j.robot in robots else ()
            ev.add(f.t, "/joints", msgspec.json.encode(RobotJoints(j.robot, names, j.values)), RobotJoints)
        if f.light is not None and f.light != light_was:
            ev.add(f.t, "/light", msgspec.json.encode(Light(f.light)), Light)
            light_was = f.light


def _level(kind: str) -> fm.LogLevel:
    if kind in ("invalid", "dropped"):
        return fm.LogLevel.Error
    return fm.LogLevel.Warning if kind in INCIDENT_KINDS else fm.LogLevel.Info


def _messages(ev: _Events, db: Path) -> None:
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        marks = ",".join("?" * len(NOISE_KINDS))
        rows = con.execute(f"SELECT time, sender, kind, body FROM messages WHERE kind NOT IN ({marks}) "
                           "ORDER BY time, id", NOISE_KINDS).fetchall()
    finally:
        con.close()
    for t, sender, kind, body in rows:
        ev.add(t, "/log", fm.Log(timestamp=_stamp(t), level=_level(kind), name=sender, message=f"{kind} {body}"))
        if kind in STATE_TOPICS:
            ev.add(t, STATE_TOPICS[kind], body.encode(), KINDS[kind])


def export_mcap(rundir: str | Path, out: str | Path | None = None) -> ExportResult:
    """Write the recording of ``rundir`` (its session.sqlite) as MCAP to ``out`` (default RUN/session.mcap,
    replaced if it exists)."""
    start = time.perf_counter()
    rundir = Path(rundir)
    out = Path(out) if out is not None else rundir / "session.mcap"
    tl = Timeline.from_recording(rundir)  # raises FileNotFoundError for a folder without a recording
    ctx = foxglove.Context()
    ev = _Events(ctx)
    _view(ev, tl)
    _messages(ev, rundir / "session.sqlite")
    with foxglove.open_mcap(out, allow_overwrite=True, context=ctx):
        counts = ev.write()
    return ExportResult(str(out), counts, time.perf_counter() - start, out.stat().st_size)
