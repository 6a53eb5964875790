"""KittingWorld in physics: robot and human skills, the conveyor, the light, the separation zones."""

from __future__ import annotations

import math

import pytest

from protocols.events import (BlockDelivered, BlockOnConveyor, BlockPicked, BlockPlaced, LightChanged, SkillDone,
                              SkillEnd, ZoneViolation)
from world.geometry import Pose2
from world.kitting.walking import path_length, plan_path
from world.kitting.world import KittingWorld


def kinds(events, cls):
    return [e for e in events if isinstance(e, cls)]


def test_scene_builds_headless(kitting_lab):
    w = KittingWorld(kitting_lab, seed=0)
    assert len(w.blocks) == 4 * 10 + 4 * 8
    assert "orange-h03" in w.blocks and "pink-r05" in w.blocks and "pink-r09" not in w.blocks
    assert w.robot.dof == 13
    w.step(0.5)
    # every block rests where it started, nothing lies on a spot, the light is off
    for b in w.blocks.values():
        assert w._table_under(b.entity.pose.p) is not None, b.id
    assert all(c is None for c in w.spot_contents().values())
    assert not w.light_on and w.events() == []
    snap = w.poses()
    assert set(snap.blocks) == set(w.blocks) and len(snap.robot_qpos) == 13


@pytest.fixture(scope="module")
def placed(kitting_lab):
    """The robot places a pink block on spot 12 (W3, spot 2)."""
    w = KittingWorld(kitting_lab, seed=1)
    h = w.robot_pick_and_place("pink", 12)
    progress = []
    while not h.done and w.t < 60:
        w.step(1.0)
        progress.append(h.progress)
    w.step(0.5)
    return w, h, progress, w.events()


def test_robot_pick_and_place_puts_the_right_block_on_the_spot(placed):
    w, h, progress, events = placed
    assert h.ok, h.result
    bid = h.detail["block"]
    assert bid.startswith("pink-r")
    p = w.block_pose(bid).p
    sx, sy, sz = w.lab.spot_position(12)
    assert abs(p[0] - sx) < 0.01 and abs(p[1] - sy) < 0.01
    assert abs(p[2] - (sz + w.lab.block_size / 2)) < 0.002
    assert w.spot_contents()[12] == "pink"
    assert sum(c is not None for c in w.spot_contents().values()) == 1
    picked = kinds(events, BlockPicked)
    assert picked[0].block == bid and picked[0].member == "robot" and picked[0].source == "robot_near"
    placed_ev = kinds(events, BlockPlaced)
    assert placed_ev == [BlockPlaced(t=placed_ev[0].t, member="robot", spot=12, color="pink", block=bid)]
    # the skill took what the Ruckig plan said, and reported progress on the way
    assert h.result.duration == pytest.approx(h.detail["planned_s"], abs=0.1)
    assert progress == sorted(progress) and progress[0] < 0.2 and progress[-2] > 0.8


def test_normal_operation_has_no_zone_violation(placed):
    w, _h, _p, events = placed
    assert kinds(events, ZoneViolation) == []
    assert 0 < w.zones.min_robot_clearance < 0.5  # it did reach over the shared table
    assert w.zones.robot_checks > 10


def test_light_on_while_robot_works_at_the_shared_table(placed):
    w, h, _p, events = placed
    lights = kinds(events, LightChanged)
    assert [e.on for e in lights] == [True, False]
    picked_t = kinds(events, BlockPicked)[0].t
    assert picked_t < lights[0].t < lights[1].t  # on for the approach after the pick
    assert lights[1].t == pytest.approx(h.result.t, abs=0.01)  # off when the arm is back


def test_far_table_pick_takes_longer_and_uses_the_far_table(kitting_lab):
    w = KittingWorld(kitting_lab, seed=2)
    near = w.robot_pick_and_place("green", 1)
    w.run_until(near, 60)
    far = w.robot_pick_and_place("blue", 2)
    w.run_until(far, 60)
    assert near.ok and far.ok, (near.result, far.result)
    assert far.detail["source"] == "robot_far"
    assert far.result.duration > near.result.duration
    assert w.spot_contents()[1] == "green" and w.spot_contents()[2] == "blue"


def test_return_puts_the_block_on_the_conveyor_to_the_human_side(kitting_lab):
    w = KittingWorld(kitting_lab, seed=3)
    hp = w.human_place("blue", 4)
    w.run_until(hp, 30)
    assert hp.ok, hp.result
    bid = hp.detail["block"]
    r = w.robot_return(4)
    w.run_until(r, 60)
    assert r.ok, r.result
    assert w.spot_contents()[4] is None
    w.step(w.lab.conveyor.ride_time(w.lab.block_size) + 2.0)
    ev = w.events()
    on = kinds(ev, BlockOnConveyor)
    assert on and on[0].block == bid and on[0].spot == 4
    delivered = kinds(ev, BlockDelivered)
    assert delivered and delivered[0].block == bid
    p = w.block_pose(bid).p
    assert p[1] > w.lab.zones.human_area_min[1]  # on the human's side
    assert abs(p[0] - w.lab.conveyor.end[0]) < 0.05 and p[2] > w.lab.conveyor.height
    assert kinds(ev, ZoneViolation) == []


def test_human_walk_time_is_distance_over_walking_speed(kitting_lab):
    w = KittingWorld(kitting_lab, seed=4)
    lab = w.lab
    start = w.avatar.xy
    table = lab.table("human_far")
    stand = (table.standoff().x, table.standoff().y)
    shared = lab.shared_table.human_stand(16)
    h = w.human_place("pink", 16)
    w.run_until(h, 60)
    assert h.ok, h.result
    walked = path_length(plan_path(lab, start, stand)) + path_length(plan_path(lab, stand, shared))
    assert h.detail["walked_m"] == pytest.approx(walked, rel=1e-6)
    expected = walked / 1.3 + lab.human.pick_s + lab.human.place_s
    assert h.result.duration == pytest.approx(expected, abs=2 * w.h + 1e-6)
    assert w.spot_contents()[16] == "pink"
    assert math.dist(w.avatar.xy, shared) < 1e-6


def test_human_placement_waits_for_the_light(kitting_lab):
    w = KittingWorld(kitting_lab, seed=5)
    r = w.robot_pick_and_place("green", 11)
    # start the human when the robot is on its way to the shared table (light on)
    assert w.run_until(lambda: w.light_on, 40)
    h = w.human_place("green", 1)
    saw_wait = False
    while not h.done and w.t < 80:
        w.step(0.1)
        if h.phase == "waiting_for_light":
            saw_wait = True
            assert w.light_on
    assert saw_wait and h.ok and r.done and r.ok
    ev = w.events()
    off = [e.t for e in kinds(ev, LightChanged) if not e.on]
    human_placed = [e for e in kinds(ev, BlockPlaced) if e.member == "human"][0]
    assert human_placed.t - w.lab.human.place_s >= off[0] - 1e-6  # it began placing after the light went off
    assert h.result.duration > h.expected_s + 0.5


def test_robot_in_the_human_area_is_a_violation(kitting_lab):
    w = KittingWorld(kitting_lab, seed=6)
    w.step(0.1)
    assert w.events() == []
    w.teleport_robot(Pose2(0.0, 0.9, math.pi / 2))  # inside the human's area
    w.step(0.02)
    viol = kinds(w.events(), ZoneViolation)
    assert viol and all(v.member == "robot" and v.zone == "human_area" and v.depth > 0 for v in viol)
    assert "base_link" in {v.part for v in viol}
    # reported once per entry, not every step
    w.step(0.2)
    assert kinds(w.events(), ZoneViolation) == []
    # signed distance: the arm reaching over the shared table stays outside, with a margin
    w.teleport_robot(w.lab.shared_table.robot_standoff(10))
    w.step(0.02)
    best, inside = w.zones.robot_clearance(w._robot_link_poses())
    assert inside == [] and 0.1 < best.distance < 0.5


def test_avatar_in_the_robot_area_is_a_violation(kitting_lab):
    w = KittingWorld(kitting_lab, seed=7)
    assert w.zones.avatar_clearance(w.avatar.xy).distance > 0.5
    c = w.zones.avatar_clearance((0.0, -1.0))
    assert c.distance < 0
    w.avatar.xy = (0.0, -1.0)
    w.zones.invalidate()
    w.step(0.02)
    viol = kinds(w.events(), ZoneViolation)
    assert [(v.member, v.zone) for v in viol] == [("human", "robot_area")]


def test_busy_member_rejects_a_second_skill_and_bad_requests_fail(kitting_lab):
    w = KittingWorld(kitting_lab, seed=8)
    a = w.robot_pick_and_place("pink", 1)
    b = w.navigate("robot_far")
    assert b.done and not b.ok and "busy" in b.result.reason
    w.run_until(a, 60)
    c = w.pick("pink")  # at the shared table, not at a table
    w.step(0.1)
    assert c.done and not c.ok and "stand-off" in c.result.reason
    d = w.robot_pick_and_place("pink", 1)  # occupied spot
    w.step(0.1)
    assert not d.ok and "occupied" in d.result.reason
    e = w.human_remove(2)
    w.step(0.1)
    assert not e.ok and "empty" in e.result.reason
    results = kinds(w.events(), SkillEnd)
    assert [isinstance(r, SkillDone) for r in results] == [False, True, False, False, False]


def test_primitive_skills_compose(kitting_lab):
    w = KittingWorld(kitting_lab, seed=9)
    for step in (lambda: w.navigate("robot_near"), lambda: w.pick("green"), lambda: w.navigate("shared"),
                 lambda: w.place(5)):
        h = step()
        w.run_until(h, 60)
        assert h.ok, h.result
    w.step(0.5)
    assert w.spot_contents()[5] == "green"
    rm = w.human_remove(5)
    w.run_until(rm, 60)
    assert rm.ok, rm.result
    assert w.spot_contents()[5] is None
    bid = rm.detail["block"]
    assert w._table_under(w.block_pose(bid).p).name == "human_near"


def test_events_and_poses_encode_as_msgpack(placed):
    import msgspec

    from protocols.events import WorldEvent
    from world.kitting.scene import WorldPoses

    w, _h, _p, events = placed
    data = msgspec.msgpack.encode(events)
    assert msgspec.msgpack.decode(data, type=list[WorldEvent]) == events
    snap = w.poses()
    assert msgspec.msgpack.decode(msgspec.msgpack.encode(snap), type=WorldPoses) == snap


def test_world_names_the_bodies_by_their_members(kitting_lab):
    w = KittingWorld(kitting_lab, seed=10, robot="fetch", human="participant")
    h = w.human_place("green", 2)
    assert w.busy("participant") and w.busy("human") and not w.busy("fetch")
    w.run_until(h, 30)
    ev = w.events()
    assert h.ok and {e.member for e in ev if isinstance(e, (BlockPicked, BlockPlaced, SkillDone))} == {"participant"}
    assert h.result == SkillDone(t=h.result.t, member="participant", skill="human_place", subtask=2, color="green",
                                 duration=h.result.duration)


def test_peer_needs_the_lab_and_publishes_the_events_as_they_are(kitting_lab_path):
    from protocols.messages import Envelope, SkillRequest, Tick
    from protocols.session import PeerSettings
    from world.kitting.peer import WorldPeer

    with pytest.raises(ValueError, match="missing required field `lab`"):
        WorldPeer(PeerSettings(name="world", kind="world", team="t", params={}))
    peer = WorldPeer(PeerSettings(name="world", kind="world", team="t", params={"lab": str(kitting_lab_path)}))
    served, sent = [], []
    peer.serve = lambda key, handler: served.append(key)
    peer.publish = lambda key, body: sent.append((key, body))
    peer.setup()
    assert served == ["mixteam/t/skill/fetch", "mixteam/t/skill/participant"]

    def ask(sender, t, **kw):
        return peer.on_skill(Envelope(v=1, team="t", sender=sender, seq=0, time=t, body=SkillRequest(member=sender, **kw)))

    assert ask("participant", 0.0, skill="place", subtask=3, color="green").accepted
    assert "busy" in ask("participant", 0.5, skill="remove", subtask=3).reason
    assert "needs a spot" in ask("fetch", 0.5, skill="pick_and_place", subtask=0, color="pink").reason
    for i in range(1, 20):
        peer.on_tick(Tick(tick=i, time=float(i), dt=1.0, mode="fast"))
    events = [b for k, b in sent if k.endswith("world/event")]
    done = [e for e in events if isinstance(e, SkillEnd)]
    assert [(type(e), e.member, e.skill, e.subtask, e.color) for e in done] == [
        (SkillDone, "participant", "human_place", 3, "green")]
    assert [(e.member, e.spot) for e in events if isinstance(e, BlockPlaced)] == [("participant", 3)]
    states = [b for k, b in sent if k.endswith("world/state")]
    assert states[-1].spots[2] == "green"
