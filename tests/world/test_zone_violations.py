"""Every separation zone of every lab, entered by a member that moves there (a drive or a walk, not a teleport):
the monitor reports it, and in the kitting lab on the very physics step the first part went in (an exact FCL query
every step says when that was). The monitors ask FCL only where a motion could change the answer; these tests are
what holds them to catching every violation an exact query every step would catch."""
from __future__ import annotations

import math

import pytest

from protocols.events import ZoneViolation
from tests.world.conftest import SCENARIOS
from world.avatars import Walk
from world.fetchbuild.lab import load_fetchbuild_lab
from world.geometry import Pose2


def _violations(events):
    return [e for e in events if isinstance(e, ZoneViolation)]


def _first_inside_step(w, inside, limit):
    """Step ``w`` one physics step at a time until ``inside()`` (an exact query) holds; that step's time."""
    end = w.t + limit
    while w.t < end:
        w.step(w.h)
        if inside():
            return w.t
    raise AssertionError("the member never went in")


# ---- kitting: the robot in the human's area, the avatar in the robot's --------------------------------------------
def test_the_robot_driving_into_the_human_area_is_caught_the_step_it_enters(kitting_lab):
    from world.kitting.world import KittingWorld

    w = KittingWorld(kitting_lab, seed=3)
    assert w.run_until(w.navigate(Pose2(-2.0, -0.9, math.pi / 2)), 60)  # west of the shared table, in the aisle
    assert _violations(w.events()) == []
    h = w.navigate(Pose2(-2.0, 0.9, math.pi / 2))  # north, across the strip, into the human's area
    t_in = _first_inside_step(w, lambda: w.zones.robot_clearance(w._robot_link_poses())[0].distance < 0, 30)
    viol = _violations(w.events())
    assert viol and viol[0].t == pytest.approx(t_in) and viol[0].member == "robot" and viol[0].zone == "human_area"
    assert w.run_until(h, 30)
    assert w.zones.inside()["human_area"]  # still in when the drive ends


def test_the_avatar_walking_into_the_robot_area_is_caught_the_step_it_enters(kitting_lab):
    from world.kitting.world import KittingWorld

    w = KittingWorld(kitting_lab, seed=4)
    w.step(0.5)
    assert _violations(w.events()) == []
    x, y = w.avatar.xy
    w.avatar.start_walk(w.t, [(x, y), (-2.0, y), (-2.0, -1.0)])  # round the shared table's west end, south
    t_in = _first_inside_step(w, lambda: w.zones.avatar_clearance(w.avatar.xy).distance < 0, 30)
    viol = _violations(w.events())
    assert [(v.member, v.zone) for v in viol] == [("human", "robot_area")]
    assert viol[0].t == pytest.approx(t_in)


# ---- fetch/build: two members in one station's zone, for every station ------------------------------------------------
def _walk_to(w, av, xy):
    av.walk = Walk([av.xy, xy], w.t, av.speed)


@pytest.mark.parametrize("zone", list(load_fetchbuild_lab(SCENARIOS / "fetchbuild-lab.toml").zones()))
def test_two_people_walking_into_one_station_zone_are_caught(fetchbuild_lab, zone):
    from world.fetchbuild.world import FetchBuildWorld

    (x0, y0, _), (x1, y1, _) = fetchbuild_lab.zones()[zone]
    w = FetchBuildWorld(fetchbuild_lab, seed=9)
    w.step(0.1)
    w.events()
    for dx, name in ((-0.1, "subject"), (0.1, "assistant")):  # both stand in its middle
        _walk_to(w, w.avatars[name], ((x0 + x1) / 2 + dx * (x1 - x0) / 2, (y0 + y1) / 2))
    w.step(30.0)
    viol = [v for v in _violations(w.events()) if v.zone == zone]
    assert len(viol) == 1 and {viol[0].member, viol[0].other} == {"subject", "assistant"} and viol[0].depth > 0



# ---- pilot: the human walking into a zone a youBot stands in, for every zone --------------------------------------------
def test_the_human_walking_into_any_pilot_zone_with_a_robot_in_it_is_caught():
    from world.pilot.lab import load_pilot_lab
    from world.pilot.world import PilotWorld

    lab = load_pilot_lab(SCENARIOS / "pilot-lab.toml")
    for zone, ((x0, y0, _), (x1, y1, _)) in lab.zones().items():
        w = PilotWorld(lab, seed=2)
        av = w.avatar
        av.walk = Walk([av.xy, (0.0, 0.0)], w.t, lab.human.speed)  # out of every zone first (it starts at a bench)
        w.step(20.0)
        robot = w.robot_names[0]
        bot = w.bots[robot]
        q = bot.robot.qpos()
        q[0], q[1] = x0 + 0.25 * (x1 - x0), (y0 + y1) / 2  # the youBot stands in the zone's west half
        bot.robot.set_qpos(q)
        bot.q = q
        w.step(0.1)
        assert not [v for v in _violations(w.events()) if v.zone == zone], zone
        av.walk = Walk([av.xy, (x0 + 0.75 * (x1 - x0), (y0 + y1) / 2)], w.t, lab.human.speed)  # into its east half
        w.step(20.0)
        viol = [v for v in _violations(w.events()) if v.zone == zone]
        assert viol and {viol[0].member, viol[0].other} == {robot, w.human_name}, zone
