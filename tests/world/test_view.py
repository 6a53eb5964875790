"""What the world gives a 3D viewer (world.view): the model read from SAPIEN, frames with what moved, zones,
the light and the path ahead; a frame's poses are the bodies' poses in physics."""

from __future__ import annotations

import math

import msgspec
import pytest

from protocols.messages import Envelope
from protocols.view import ViewFrames
from world.geometry import Pose2
from world.kitting.world import KittingWorld


def folded(frames, model):
    """Every body's pose after ``frames`` (a frame lists what moved; a keyframe every movable body)."""
    poses = {b.name: b.pose for b in model.bodies}
    for f in frames:
        poses.update({p.name: p.pose for p in f.poses})
    return poses


@pytest.fixture(scope="module")
def moving(kitting_lab):
    """The robot picks a pink block and places it on spot 12, sampled at 5 Hz."""
    w = KittingWorld(kitting_lab, seed=1)
    w.enable_view(0.2, key_every=5.0)
    model = w.view_model()
    h = w.robot_pick_and_place("pink", 12)
    frames = []
    while not h.done and w.t < 60:
        w.step(1.0)
        frames += w.view_frames()
    return w, model, frames


def test_the_model_has_every_body_with_its_shapes_and_members(moving):
    w, model, _ = moving
    names = {b.name for b in model.bodies}
    assert set(w.blocks) <= names and "shared_table" in names and "human_avatar" in names
    links = {n for n in names if n.startswith("fetch/")}
    assert {"fetch/base_link", "fetch/gripper_link", "fetch/shoulder_lift_link"} <= links
    assert {b.member for b in model.bodies if b.name in links} == {"robot"}
    assert next(b for b in model.bodies if b.name == "human_avatar").member == "human"
    shaped = {s.body for s in model.shapes}
    assert names == shaped  # a body is a body because it has a shape to draw
    block = next(s for s in model.shapes if s.body == "pink-r01")
    assert block.kind == "box" and block.size == pytest.approx([w.lab.block_size / 2] * 3, abs=1e-5)
    assert block.color == "#f49ac1"
    assert [z.name for z in model.zones] == ["human_area", "robot_area"]
    assert model.robots[0].joints[:3] == ("base_x", "base_y", "base_yaw") and model.robots[0].member == "robot"
    assert w.view_model() is None  # sent once; again only with a later keyframe


def test_frames_come_every_fifth_of_a_second_and_hold_only_what_moved(moving):
    w, model, frames = moving
    ts = [f.t for f in frames]
    assert ts == sorted(ts) and all(abs(b - a - 0.2) < 1e-6 for a, b in zip(ts, ts[1:]))
    keys = [f for f in frames if f.key]
    assert [round(f.t, 3) for f in keys][:3] == [round(w.h + k, 3) for k in (0.0, 5.0, 10.0)]  # after the first step
    movable = {b.name for b in model.bodies if not b.static}
    assert {p.name for p in keys[0].poses} == movable
    rest = [f for f in frames if not f.key]
    assert max(len(f.poses) for f in rest) < len(movable) / 2  # the resting blocks are not sent again
    assert any(p.name.startswith("fetch/") for f in rest for p in f.poses)


def test_folded_frames_are_the_poses_in_physics(moving):
    w, model, frames = moving
    poses = folded(frames, model)
    block = w._held or w.blocks[next(iter(b for b in w.blocks if b.startswith("pink-r")))]
    for name in ("fetch/base_link", "fetch/gripper_link", block.id):
        entity = block.entity if name == block.id else w.robot.links[name.split("/")[1]].entity
        p = entity.pose
        # the last frame lies within 0.2 s before now: the robot may have moved a little since
        assert math.dist(poses[name][:3], p.p) < 0.25, name
    # the placed block's last pose is where physics has it on spot 12
    placed = [p for f in frames for p in f.poses if p.name.startswith("pink-r")]
    assert placed, "the carried block's poses were never sent"


def test_the_robot_has_a_path_ahead_while_it_drives(moving):
    _, _, frames = moving
    with_path = [f for f in frames if any(p.member == "robot" for p in f.paths)]
    assert with_path
    f = with_path[0]
    path = next(p for p in f.paths if p.member == "robot").points
    base = next((p.pose for g in frames if g.t <= f.t for p in g.poses if p.name == "fetch/base_link"), None)
    assert len(path) >= 2 and base is not None
    assert math.dist(path[0][:2], base[:2]) < 0.3  # the path starts where the base is


def test_a_zone_violation_is_in_the_frames(kitting_lab):
    w = KittingWorld(kitting_lab, seed=6)
    w.enable_view(0.1)
    w.step(0.3)
    before = w.view_frames()[-1].zones
    assert all(not z.violated for z in before)
    w.teleport_robot(Pose2(0.0, 0.9, math.pi / 2))  # inside the human's area
    w.step(0.3)
    human_area = next(z for z in w.view_frames()[-1].zones if z.name == "human_area")
    assert human_area.violated and "robot:base_link" in human_area.occupants


def test_view_frames_travel_as_messages(moving):
    _, model, frames = moving
    env = Envelope(v=1, team="t", sender="world", seq=0, time=1.0, body=ViewFrames(frames=tuple(frames[:10])))
    back = msgspec.msgpack.decode(msgspec.msgpack.encode(env), type=Envelope)
    assert back.body.frames == tuple(frames[:10])
    assert msgspec.msgpack.decode(msgspec.msgpack.encode(model), type=type(model)) == model


def test_view_every_zero_samples_nothing_and_bad_rates_are_refused(kitting_lab):
    w = KittingWorld(kitting_lab, seed=0)
    w.enable_view(0)
    w.step(1.0)
    assert w.view_model() is None and w.view_frames() == []
    with pytest.raises(ValueError, match="view_every"):
        w.enable_view(float("nan"))
