"""The fetch/build lab (001 / 003) in SAPIEN physics: the PR2's and the humans' fetches and builds, station
exclusivity, FCL zone checks, durations without physics, and the world peer's request validation."""

from __future__ import annotations

import math
from pathlib import Path

import fcl
import pytest

from protocols.messages import Envelope, SkillRequest, Tick
from protocols.session import PeerSettings
from protocols.events import (KitBuilt, KitFetched, SkillDone, StationEntered, StationLeft, StationQueued,
                              ZoneViolation)
from world.fetchbuild.durations import plan_walk, robot_fetch_seconds, segment_clear, walking_seconds
from world.fetchbuild.lab import LabError, load_fetchbuild_lab
from world.fetchbuild.motions import PR2Planner
from world.fetchbuild.peer import FetchBuildWorldPeer, check_request
from world.fetchbuild.world import FetchBuildWorld
from world.robots.pr2 import PR2
from world.zones import box_object


def kinds(events, cls):
    return [e for e in events if isinstance(e, cls)]


@pytest.fixture(scope="module")
def lab(fetchbuild_lab):
    return fetchbuild_lab


# ---- the lab and its durations, without physics -------------------------------------------------------------------
def test_lab_follows_the_papers(lab):
    assert [s.name for s in lab.fetch_stations] == ["station1", "station2"]
    assert lab.station_of(3).name == "station1" and lab.station_of(5).name == "station2"
    assert lab.kits == tuple(range(1, 9)) and len(lab.build_stations) == 2
    assert lab.deadline_s == 600.0 and lab.prefetched == ()
    for s in lab.fetch_stations:  # the queue point lies outside the reserved floor
        lo, hi = s.zone_box()
        assert not (lo[0] <= s.queue[0] <= hi[0] and lo[1] <= s.queue[1] <= hi[1])


def test_lab_errors_name_the_file_and_the_field(tmp_path, fetchbuild_lab_path):
    text = Path(fetchbuild_lab_path).read_text()
    bad = tmp_path / "dup.toml"
    bad.write_text(text.replace("kits = [5, 6, 7, 8]", "kits = [4, 6, 7, 8]"))
    with pytest.raises(LabError, match=r"dup\.toml: fetch_stations\[1\]\.kits: kit 4 is also at station1"):
        load_fetchbuild_lab(bad)
    typo = tmp_path / "typo.toml"
    typo.write_text(text.replace("density = 280.0", "density = -1.0"))
    with pytest.raises(LabError, match=r"typo\.toml: .*\$\.kit\.density"):
        load_fetchbuild_lab(typo)
    pre = tmp_path / "pre.toml"
    pre.write_text(text.replace("prefetched = []", "prefetched = [1, 9]"))
    with pytest.raises(LabError, match=r"pre\.toml: prefetched"):
        load_fetchbuild_lab(pre)


def test_durations_without_physics(lab):
    robot = robot_fetch_seconds(lab)
    assert set(robot) == {f"fetch{k}" for k in lab.kits}
    assert all(100 < s < 140 for s in robot.values()), robot  # about two minutes (deploy/problems/fetchbuild.json)
    for k in lab.kits:
        walk = walking_seconds(lab, "subject", f"fetch{k}")
        assert 5 < walk < 25  # a human's fetch is a minute mostly because of the inspection
        assert walking_seconds(lab, "assistant", f"build{k}") < walk
    with pytest.raises(ValueError, match="not a human"):
        walking_seconds(lab, "robot", "fetch1")
    with pytest.raises(ValueError, match="fetch<k>"):
        walking_seconds(lab, "subject", "kit1")


def test_planned_paths_pass_no_table(lab):
    """The PR2's base (its footprint box, turning on the way) and the humans' walks stay off every table."""
    planner = PR2Planner(lab, rate=20.0)
    tables = [box_object((c[0] - s[0] / 2, c[1] - s[1] / 2, 0.0), (c[0] + s[0] / 2, c[1] + s[1] / 2, h))
              for _, c, s, h in lab.tables()]
    foot = fcl.CollisionObject(fcl.Box(2 * PR2.base_half, 2 * PR2.base_half, 0.3), fcl.Transform())
    req = fcl.DistanceRequest(enable_signed_distance=True)
    home = planner.ready_q(lab.robot.home_pose())
    for k in lab.kits:
        for _name, segs in planner.fetch(home, k):
            for seg in segs:
                for q in seg.q:
                    yaw = q[2]
                    foot.setTransform(fcl.Transform((math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)), (q[0], q[1], 0.2)))
                    d = min(fcl.distance(foot, t, req, fcl.DistanceResult()) for t in tables)
                    assert d > 0.05, (k, seg.name, q[:3], d)
        for m in ("subject", "assistant"):
            start = lab.human_spec(m).start
            st, sl = lab.human_station_stand(k), lab.human_slot_stand(k)
            for a, b in ((start, (st.x, st.y)), ((st.x, st.y), (sl.x, sl.y))):
                path = plan_walk(lab, a, b)
                assert all(segment_clear(lab, p, q) for p, q in zip(path, path[1:]))


# ---- the PR2 in physics ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def robot_fetch(lab):
    w = FetchBuildWorld(lab, seed=1)
    h = w.fetch("robot", 1)
    assert w.run_until(h, 200)
    return w, h, w.events()


def test_pr2_fetch_puts_kit_1_in_the_build_area(robot_fetch, lab):
    w, h, events = robot_fetch
    assert h.ok, h.result
    p = w.kits[1].pose.p
    sx, sy, sz = lab.slot_center(1)
    assert math.hypot(p[0] - sx, p[1] - sy) < 0.01 and abs(p[2] - sz) < 0.003  # resting on its slot
    assert w.kit_state()[1] == "fetched" and all(s == "at_station" for k, s in w.kit_state().items() if k != 1)
    assert kinds(events, KitFetched) == [KitFetched(t=kinds(events, KitFetched)[0].t, member="robot", kit=1)]
    robot_station = [(type(e), e.station) for e in events
                     if isinstance(e, (StationEntered, StationLeft)) and e.member == "robot"]
    assert robot_station == [(StationEntered, "station1"), (StationLeft, "station1")]
    assert kinds(events, ZoneViolation) == []
    assert math.dist(w.member_xy("robot"), lab.robot.home[:2]) < 1e-6  # back home


def test_pr2_fetch_time_in_physics_matches_the_planner(robot_fetch, lab):
    _w, h, _ = robot_fetch
    planned = robot_fetch_seconds(lab)["fetch1"]
    assert h.result.duration == pytest.approx(planned, rel=0.01)
    assert h.expected_s == pytest.approx(planned, rel=1e-9)


# ---- the humans in physics --------------------------------------------------------------------------------------------
def test_human_fetches_then_builds(lab):
    w = FetchBuildWorld(lab, seed=2)
    f = w.fetch("subject", 2, 60.0)
    assert w.run_until(f, 100)
    assert f.ok and f.result.duration == pytest.approx(60.0, abs=2 * w.h) and f.result.note == ""
    assert w.kit_state()[2] == "fetched"
    b = w.build("subject", 2, 120.0)
    w.step(3.0)
    assert w.kit_state()[2] == "building"
    assert w.run_until(b, 200)
    assert b.ok, b.result
    assert b.result.duration == pytest.approx(120.0, abs=2 * w.h)
    assert w.kit_state()[2] == "built"
    p = w.kits[2].pose.p
    bs = lab.build_station("build1")  # the subject's own
    assert bs.contains_xy(p[0], p[1]) and abs(p[2] - (bs.height + lab.kit.size[2] / 2)) < 0.003
    ev = w.events()
    assert [type(e) for e in ev if isinstance(e, (KitFetched, KitBuilt))] == [KitFetched, KitBuilt]
    assert kinds(ev, KitBuilt)[0].station == "build1"
    assert kinds(ev, ZoneViolation) == []


def test_too_few_seconds_take_the_walking_time(lab):
    w = FetchBuildWorld(lab, seed=3)
    f = w.fetch("assistant", 7, 3.0)
    assert w.run_until(f, 60)
    need = walking_seconds(lab, "assistant", "fetch7")
    assert f.ok and f.result.duration == pytest.approx(need, abs=3 * w.h)
    assert f.requested_s == 3.0 and "asked 3.0 s" in f.result.note


def test_two_members_at_one_station_never_overlap(lab):
    """The PR2 heads for station1 first; the subject, sent at the same moment and faster, waits at the queue
    point until the PR2 has left the station's zone."""
    w = FetchBuildWorld(lab, seed=4)
    r = w.fetch("robot", 1)
    s = w.fetch("subject", 2, 40.0)
    assert w.run_until(lambda: r.done and s.done, 400)
    assert r.ok and s.ok, (r.result, s.result)
    ev = w.events()
    assert kinds(ev, StationQueued) == [StationQueued(t=0.0, member="subject", station="station1")]
    inside = {}
    for e in ev:
        if isinstance(e, (StationEntered, StationLeft)) and e.station == "station1":
            inside.setdefault(e.member, []).append(e.t)
    (r_in, r_out), (s_in, s_out) = inside["robot"], inside["subject"]
    assert r_out < s_in  # one at a time
    assert kinds(ev, ZoneViolation) == []
    assert s.result.duration > 40.0  # the wait is on top of what it meant to take
    assert w.kit_state()[1] == w.kit_state()[2] == "fetched"


def test_monitor_reports_two_bodies_in_one_zone(lab):
    """Physics never lets it happen by itself: put the assistant into station1's zone by hand."""
    w = FetchBuildWorld(lab, seed=5)
    f = w.fetch("subject", 1, 30.0)
    w.step(8.0)  # the subject inspects at station1
    av = w.avatars["assistant"]
    st = lab.human_station_stand(4)
    av.xy = (st.x, st.y)
    w.monitor.invalidate()  # a teleport, not a motion: the monitor's conservative advancement must be told
    w.step(0.1)
    ev = w.events()
    zv = [e for e in kinds(ev, ZoneViolation) if e.zone == "station1"]
    assert zv and {zv[0].member, zv[0].other} == {"subject", "assistant"} and zv[0].depth > 0
    assert not f.done


def test_prefetched_kits_start_in_the_build_area(tmp_path, lab, fetchbuild_lab_path):
    path = tmp_path / "pre.toml"
    path.write_text(Path(fetchbuild_lab_path).read_text().replace("prefetched = []", "prefetched = [1, 4]"))
    w = FetchBuildWorld(load_fetchbuild_lab(path), seed=6)
    w.step(0.5)
    assert {k for k, s in w.kit_state().items() if s == "fetched"} == {1, 4}
    p = w.kits[4].pose.p
    assert math.dist(p[:2], lab.slot_center(4)[:2]) < 0.01
    refused = w.fetch("robot", 4)
    assert refused.done and not refused.ok and "already fetched" in refused.result.reason


# ---- the peer's request validation (no Zenoh) ---------------------------------------------------------------------------
def _ask(lab, kit_state, member="subject", skill="build", subtask="build3", **kw):
    req = SkillRequest(member=member, skill=skill, subtask=subtask, seconds=kw.pop("seconds", 100.0),
                       target=kw.pop("target", None))
    return check_request(req, lab, robot="robot", humans=("subject", "assistant"), kit_state=kit_state, **kw)


def test_peer_refuses_what_the_world_cannot_do(lab):
    fresh = {k: "at_station" for k in lab.kits}
    assert "not fetched yet" in _ask(lab, fresh)  # a build of an unfetched kit
    fetched = {**fresh, 3: "fetched"}
    assert _ask(lab, fetched) == ""
    assert "still being fetched" in _ask(lab, {**fresh, 3: "carried"})
    assert "already built" in _ask(lab, {**fresh, 3: "built"})
    assert "only fetches" in _ask(lab, fetched, member="robot")
    assert "no body" in _ask(lab, fetched, member="visitor")
    assert "cannot move" in _ask(lab, fetched, sender="assistant")
    assert "cannot do subtask" in _ask(lab, fetched, skill="fetch")
    assert "fetch<k>" in _ask(lab, fetched, subtask="kit3")
    assert "no kit 9" in _ask(lab, fetched, skill="fetch", subtask="fetch9")
    assert "needs seconds" in _ask(lab, fetched, seconds=None)
    assert "busy" in _ask(lab, fetched, busy={"subject": "fetch5"})
    assert "already being moved by assistant" in _ask(lab, fetched, claimed={3: "assistant"})
    assert "already fetched" in _ask(lab, fetched, member="robot", skill="fetch", subtask="fetch3")
    assert _ask(lab, fresh, member="robot", skill="fetch", subtask="fetch3", seconds=None) == ""
    assert "lies at station1" in _ask(lab, fresh, skill="fetch", subtask="fetch3", target="station2")
    assert _ask(lab, fetched, target="build2") == ""


def test_peer_needs_the_lab():
    with pytest.raises(ValueError, match="missing required field `lab`"):
        FetchBuildWorldPeer(PeerSettings(name="world", kind="fetchbuild-world", team="t", params={}))


def test_peer_starts_accepted_skills_at_the_next_tick_and_reports_them(fetchbuild_lab_path):
    """The peer's request and tick handling, with Zenoh replaced by lists."""
    peer = FetchBuildWorldPeer(PeerSettings(name="world", kind="fetchbuild-world", team="t",
                                            params={"lab": str(fetchbuild_lab_path), "state_every": 5.0}))
    served, sent = [], []
    peer.serve = lambda key, handler: served.append(key)
    peer.publish = lambda key, body: sent.append((key, body, peer.world.t))
    peer.setup()
    assert served == [f"mixteam/t/skill/{m}" for m in ("robot", "subject", "assistant")]

    def ask(sender, t, **kw):
        return peer.on_skill(Envelope(v=1, team="t", sender=sender, seq=0, time=t, body=SkillRequest(member=sender, **kw)))

    refused = ask("subject", 0.0, skill="build", subtask="build2", seconds=90.0)
    assert not refused.accepted and "not fetched yet" in refused.reason
    ok = ask("subject", 0.0, skill="fetch", subtask="fetch2", seconds=20.0)
    assert ok.accepted and ok.expected_duration == pytest.approx(20.0)
    assert "busy" in ask("subject", 0.5, skill="fetch", subtask="fetch3", seconds=20.0).reason
    assert "being moved by subject" in ask("assistant", 0.5, skill="fetch", subtask="fetch2", seconds=20.0).reason
    for i in range(1, 24):
        peer.on_tick(Tick(tick=i, time=float(i), dt=1.0, mode="fast"))
    events = [b for k, b, _ in sent if k.endswith("world/event")]
    done = [(e, t) for k, e, t in sent if k.endswith("world/event") and isinstance(e, SkillDone)]
    assert [(e.member, e.subtask) for e, _ in done] == [("subject", "fetch2")]
    assert done[0][0].duration == pytest.approx(20.0, abs=0.01)
    assert done[0][1] == pytest.approx(21.0)  # started with the tick at t = 1, after the request at t = 0
    assert [e.kit for e in events if isinstance(e, KitFetched)] == [2]
    assert ("subject", "station1") in [(e.member, e.station) for e in events if isinstance(e, StationEntered)]
    assert not [e for e in events if isinstance(e, ZoneViolation)]
    states = [b for k, b, _ in sent if k.endswith("world/state")]
    assert states and {p.name for p in states[-1].poses} >= {"robot", "subject", "assistant", "kit2"}
    assert ask("subject", 23.0, skill="build", subtask="build2", seconds=90.0).accepted
