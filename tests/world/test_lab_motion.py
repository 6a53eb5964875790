"""Lab layout and Ruckig motion: limits, durations, IK against physics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from world.kitting.lab import N_SPOTS, workspace_and_index
from world.kitting.motions import MotionPlanner, robot_task_durations
from world.kitting.walking import human_task_durations, plan_path
from world.motion import ArmIK
from world.robots.fetch import Fetch


@pytest.fixture(scope="module")
def lab(kitting_lab):
    return kitting_lab


def test_layout_follows_the_paper(lab):
    near_h = next(t for t in lab.tables_of("human") if t.proximity == "near")
    far_h = next(t for t in lab.tables_of("human") if t.proximity == "far")
    near_r = next(t for t in lab.tables_of("robot") if t.proximity == "near")
    far_r = next(t for t in lab.tables_of("robot") if t.proximity == "far")
    assert set(near_h.colors) == {"orange", "green"} and set(far_h.colors) == {"pink", "blue"}
    assert set(near_r.colors) == {"pink", "green"} and set(far_r.colors) == {"orange", "blue"}
    assert all(t.blocks_per_color == 10 for t in lab.tables_of("human"))
    assert all(t.blocks_per_color == 8 for t in lab.tables_of("robot"))
    assert workspace_and_index(1) == (1, 1) and workspace_and_index(7) == (2, 2) and workspace_and_index(20) == (4, 5)
    xs = [lab.spot_position(s)[0] for s in range(1, N_SPOTS + 1)]
    assert xs == sorted(xs) and len(set(xs)) == N_SPOTS
    # human tables in the human's area, robot tables in the robot's; the conveyor crosses from one to the other
    z = lab.zones
    for t in lab.tables_of("human"):
        assert t.center[1] - t.size[1] / 2 > z.human_area_min[1]
    for t in lab.tables_of("robot"):
        assert t.center[1] + t.size[1] / 2 < z.robot_area_max[1]
    assert lab.conveyor.drop_point[1] < z.robot_area_max[1] and lab.conveyor.end[1] > z.human_area_min[1]


def _segment_clear(lab, a, b, radius, ignore=()):
    """Does a disc of ``radius`` moving from a to b stay off every table (and the belt)?"""
    boxes = [(t.name, t.center, t.size) for t in lab.tables] + [("shared", lab.shared_table.center, lab.shared_table.size)]
    cv = lab.conveyor
    boxes.append(("conveyor", cv.center(), (cv.width, cv.length())))
    for k in range(101):
        f = k / 100
        x, y = a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
        for name, c, s in boxes:
            if name in ignore:
                continue
            dx = max(abs(x - c[0]) - s[0] / 2, 0.0)
            dy = max(abs(y - c[1]) - s[1] / 2, 0.0)
            if math.hypot(dx, dy) < radius:
                return name
    return None


def test_straight_paths_pass_no_table(lab):
    mp = MotionPlanner(lab, sample=False)
    st = lab.shared_table
    robot_points = [st.robot_standoff(s) for s in (1, 5, 10, 16, 20)]
    for t in lab.tables_of("robot"):
        for _c, _k, (x, y, _z) in t.slots():
            robot_points.append(mp.aligned(t.standoff(), (x, y))[0])
    robot_points.append(mp.aligned(lab.conveyor.robot_pose(), lab.conveyor.drop_point)[0])
    for a in robot_points:
        for b in robot_points:
            hit = _segment_clear(lab, (a.x, a.y), (b.x, b.y), Fetch.base_radius)
            assert hit is None, f"robot path {a} -> {b} hits {hit}"
    # the human walks straight between the shared table and its tables / the belt; elsewhere a path exists
    shared = [st.human_stand(s) for s in (1, 6, 11, 16)]
    others = [(t.standoff().x, t.standoff().y) for t in lab.tables_of("human")] + [lab.conveyor.human_stand]
    for a in shared:
        for b in others + shared:
            hit = _segment_clear(lab, a, b, lab.human.radius)
            assert hit is None, f"human path {a} -> {b} hits {hit}"
    for a in others:
        for b in others:
            path = plan_path(lab, a, b)
            for p, q in zip(path, path[1:]):
                assert _segment_clear(lab, p, q, lab.human.radius) is None


def test_base_trajectory_respects_fetch_limits(lab):
    mp = MotionPlanner(lab)
    q = mp.ready_q(lab.shared_table.robot_standoff(20))
    far = lab.table("robot_far").standoff()
    seg = mp.base(q, far)
    v = np.linalg.norm(seg.qd[:, :2], axis=1)
    assert v.max() <= 1.0 + 1e-6
    assert v.max() > 0.95  # a 4 m drive reaches cruise speed
    acc = np.linalg.norm(np.diff(seg.qd[:, :2], axis=0), axis=1) * mp.rate
    assert acc.max() <= 0.35 + 0.01
    assert abs(seg.goal[0] - far.x) < 1e-9 and abs(seg.goal[1] - far.y) < 1e-9
    # duration is at least the trapezoid bound distance / v + v / a
    d = math.hypot(far.x - q[0], far.y - q[1])
    assert seg.duration >= d / 1.0 + 1.0 / 0.35 - 1e-6


def test_arm_and_torso_trajectories_respect_limits(lab):
    mp = MotionPlanner(lab)
    lo, hi, vmax, *_ = Fetch.limits()
    q = mp.ready_q(lab.table("robot_near").standoff())
    q[3] = 0.0  # torso down: the first move raises it
    _c, _k, (x, y, z) = lab.table("robot_near").slots()[3]
    segs = mp.pick(q, lab.table("robot_near").standoff(), (x, y, z + lab.block_size / 2))
    assert [s.name for s in segs] == ["align", "pre_grasp", "grasp", "close", "lift", "carry"]
    for s in segs:
        assert np.all(np.abs(s.qd) <= vmax + 1e-6), s.name
        assert np.all(s.q >= lo - 1e-6) and np.all(s.q <= hi + 1e-6)
    torso_v = np.abs(segs[1].qd[:, 3]).max()
    assert 0.09 < torso_v <= 0.1 + 1e-9  # 0.3 m of torso at 0.1 m/s
    assert segs[1].duration >= 0.3 / 0.1
    assert segs[3].duration >= lab.robot.close_s - 1e-9


def test_robot_durations_far_longer_than_near_and_slower_than_human(lab):
    d = robot_task_durations(lab)
    assert d["pick_place_far_s"] > d["pick_place_near_s"] > 10.0
    assert d["pick_place_far_min_s"] <= d["pick_place_far_s"] <= d["pick_place_far_max_s"]
    assert d["return_s"] > 5.0 and d["conveyor_ride_s"] > 0
    hd = human_task_durations(lab)
    assert hd["place_far_s"] > hd["place_near_s"]
    assert hd["place_near_s"] == pytest.approx(2 * hd["walk_near_m"] / 1.3 + 3.0)
    assert d["pick_place_near_s"] > hd["place_near_s"] and d["pick_place_far_s"] > hd["place_far_s"]


def test_ik_matches_physics(lab):
    import sapien

    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    scene.add_ground(0, render=False)
    robot = Fetch.build(scene)
    ik = ArmIK()
    for fwd, z, torso, roll in [(0.55, 0.753, 0.3, 0.0), (0.69, 0.873, 0.3, 0.0), (0.62, 1.0, 0.3, math.pi / 2),
                                (0.7, 0.8, 0.1, 0.0)]:
        q = np.zeros(Fetch.dof if hasattr(Fetch, "dof") else len(Fetch.joint_names))
        q[0], q[1], q[2] = 1.0, -2.0, 0.7
        q[3] = torso
        q[4:11] = ik.solve(fwd, z, torso, roll)
        robot.set_qpos(q)
        p = robot.tcp_pose()
        want = (1.0 + fwd * math.cos(0.7), -2.0 + fwd * math.sin(0.7), z)
        assert np.allclose(p.p, want, atol=1e-4), (p.p, want)
        down = p.to_transformation_matrix()[:3, 0]  # gripper x axis points down
        assert np.allclose(down, [0, 0, -1], atol=1e-4)


def test_reach_and_speed_bounds_hold(lab):
    import sapien

    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    scene.add_ground(0, render=False)
    robot = Fetch.build(scene)
    lo, hi, *_ = Fetch.limits()
    rng = np.random.default_rng(3)
    reach = Fetch.horizontal_reach()
    for _ in range(200):
        q = rng.uniform(np.maximum(lo, -math.pi), np.minimum(hi, math.pi))
        q[0] = q[1] = 0.0
        robot.articulation.set_qpos(q.astype(np.float32))
        for name, link, shapes in robot.shaped_links():
            pose = link.entity_pose
            for s in shapes:
                c = pose * sapien.Pose(list(s.pos))
                r = s.bounding_radius() - math.hypot(*s.pos)
                assert math.hypot(c.p[0], c.p[1]) + r <= reach + 1e-6, name


def test_fetch_declaration_is_consistent():
    lo, hi, v, a, j = Fetch.limits()
    assert len(Fetch.joint_names) == 13
    assert Fetch.joint_names[:4] == ("base_x", "base_y", "base_yaw", "torso_lift_joint")
    assert list(v[4:11]) == [1.256, 1.0, 1.57, 1.5, 1.57, 2.26, 2.26]
    assert v[0] == v[1] == 1.0 and a[0] == a[1] == 0.35 and v[3] == 0.1 and hi[3] == pytest.approx(0.386, abs=1e-3)
    assert np.all(a > 0) and np.all(j > 0)
    for name, kf in Fetch.keyframes.items():
        q = np.array(kf.qpos)
        assert q.shape == (13,) and np.all(q >= lo) and np.all(q <= hi), name
