"""The 3D view (deploy/web/view3d): its JSON endpoints, the live path from Zenoh, and the page in the real
browser drawing a robot where the world's frames put it (recorded in-process from the kitting world's
physics: the robot drives away from its start, so a view that ignored the poses would leave it there)."""
from __future__ import annotations

import json
import math
import time
import urllib.request

import pytest

from deploy.web.serve import PageServer
from deploy.web.view3d import View3D, Timeline, write_static_page
from deploy.web.view3d.server import view3d_app
from protocols import codec
from protocols.keys import TeamKeys
from protocols.messages import Envelope
from protocols.session import ZenohSettings, free_endpoint, open_session
from protocols.view import BodyPose, ViewBody, ViewFrame, ViewFrames, ViewModel, ViewShape
from tests.conftest import REPO

BASE, TORSO = "fetch/base_link", "fetch/torso_lift_link"


@pytest.fixture(scope="module")
def drive():
    """The kitting robot drives to the far table and on to the conveyor, its view sampled every 0.2 s: the
    timeline, the first frame's time (the robot at its start) and a time it is far from there."""
    from protocols.view import ViewFrames as Frames
    from world.kitting.lab import load_lab
    from world.kitting.world import KittingWorld

    w = KittingWorld(load_lab(REPO / "deploy/scenarios/kitting-lab.toml"), seed=1)
    w.enable_view(0.2)
    tl = Timeline("test")
    for target in ("robot_far", "conveyor"):
        h = w.navigate(target)
        while not h.done and w.t < 120:
            w.step(0.5)
            m = w.view_model()
            if m is not None:
                tl.add(m)
            tl.add(Frames(frames=tuple(w.view_frames())))
        assert h.ok, h.result
    t0 = tl.frames[0].t
    start = tl.state_at(t0)[BASE]
    far = max((f.t for f in tl.frames), key=lambda t: math.dist(tl.state_at(t)[BASE][:2], start[:2]))
    assert math.dist(tl.state_at(far)[BASE][:2], start[:2]) > 1.0  # the check below needs a real move
    return tl, t0, far


def _get(url: str):
    with urllib.request.urlopen(url, timeout=10) as r:
        return json.loads(r.read())


def _robot_grey(rgb) -> bool:
    """The robot's links (#9aa3ad, shaded): grey and darker than the pale floor and zones; not a table's brown."""
    r, g, b = rgb[:3]
    return max(r, g, b) - min(r, g, b) < 45 and (r + g + b) / 3 < 185


def test_the_json_endpoints(drive):
    tl, _, _ = drive
    server = PageServer(view3d_app(tl, live=False))
    url = server.start()
    try:
        model = _get(url + "model")
        assert model["lab"] == "kitting" and {b["name"] for b in model["bodies"]} >= {BASE, TORSO}
        assert {s["kind"] for s in model["shapes"]} <= {"box", "capsule", "cylinder", "sphere"}
        everything = _get(url + "frames?since=0")
        assert everything["count"] == len(tl.frames) == len(everything["frames"]) and not everything["live"]
        assert everything["frames"][0][0] == tl.frames[0].t and everything["frames"][0][6] is True  # a keyframe
        tail = _get(url + f"frames?since={len(tl.frames) - 3}")
        assert [f[0] for f in tail["frames"]] == [f.t for f in tl.frames[-3:]]
        assert _get(url + f"frames?since={len(tl.frames)}")["frames"] == []
        with urllib.request.urlopen(url, timeout=10) as r:
            assert b"view3d.js" in r.read()
    finally:
        server.stop()


def test_no_model_until_the_world_publishes_one():
    server = PageServer(view3d_app(Timeline("x"), live=True))
    url = server.start()
    try:
        assert _get(url + "model") is None
        assert _get(url + "frames?since=0") == {"frames": [], "count": 0, "ended": False, "live": True}
    finally:
        server.stop()


def test_the_live_view_hears_the_world_on_zenoh(page):
    endpoint = free_endpoint()
    keys = TeamKeys("t3d")
    model = ViewModel(lab="kitting", bodies=(ViewBody(name="cube", pose=(0, 0, 0.1, 1, 0, 0, 0)),),
                      shapes=(ViewShape(body="cube", kind="box", size=(0.1, 0.1, 0.1), pose=(0, 0, 0, 1, 0, 0, 0),
                                        color="#ff0000"),))
    frames = ViewFrames(frames=(ViewFrame(t=0.2, poses=(BodyPose(name="cube", pose=(1, 2, 0.1, 1, 0, 0, 0)),),
                                          key=True),
                                ViewFrame(t=0.4)))
    with open_session(ZenohSettings(listen=(endpoint,))) as viewer_side, \
            open_session(ZenohSettings(connect=(endpoint,))) as world_side:
        view = View3D(viewer_side, "t3d")
        url = view.start()
        try:
            time.sleep(0.5)  # the subscriptions reach the world's side
            for seq, (key, body) in enumerate(((keys.view_model, model), (keys.view_frames, frames))):
                world_side.put(key, codec.encode(Envelope(v=1, team="t3d", sender="world", seq=seq, time=0.4,
                                                          body=body)))
            end = time.monotonic() + 10
            while len(view.timeline.frames) < 2 and time.monotonic() < end:
                time.sleep(0.05)
            got = _get(url + "frames?since=0")
            assert got["live"] and got["count"] == 2 and not got["ended"]
            assert got["frames"][0][1] == [["cube", [1, 2, 0.1, 1, 0, 0, 0]]]
            assert _get(url + "model")["shapes"][0]["color"] == "#ff0000"
            _open(page, url)  # the page follows live: it shows the latest frame, and the next one when it comes
            page.wait_for_function("() => window.view3d.t === 0.4", timeout=10_000)
            later = ViewFrames(frames=(ViewFrame(t=0.6, poses=(BodyPose(name="cube", pose=(2, 2, 0.1, 1, 0, 0, 0)),)),))
            world_side.put(keys.view_frames, codec.encode(Envelope(v=1, team="t3d", sender="world", seq=2, time=0.6,
                                                                   body=later)))
            page.wait_for_function("() => window.view3d.t === 0.6", timeout=10_000)
            assert page.is_checked("#follow")
        finally:
            view.stop()


def _pixel(png: bytes, xy):
    import io

    from PIL import Image

    return Image.open(io.BytesIO(png)).convert("RGB").getpixel((round(xy[0]), round(xy[1])))


def _open(page, url):
    page.goto(url)
    page.wait_for_function("() => window.view3d && window.view3d.ready", timeout=30_000)


def _seek(page, t):
    page.evaluate(f"() => window.view3d.seek({t})")
    assert page.evaluate("() => window.view3d.t") == pytest.approx(t)
    return page.evaluate(f"() => window.view3d.project('{TORSO}')")


def test_the_page_draws_the_robot_where_the_frames_put_it(drive, page, tmp_path):
    tl, t0, far = drive
    server = PageServer(view3d_app(tl, live=False))
    try:
        _open(page, server.start())
        assert page.evaluate("() => window.view3d.bodies") == len({s.body for s in tl.model.shapes})
        here = _seek(page, t0)
        shot0 = tmp_path / "start.png"
        png0 = page.screenshot(path=str(shot0))
        assert _robot_grey(_pixel(png0, here)), f"no robot at {here} at t={t0}: see {shot0}"
        there = _seek(page, far)
        shot1 = tmp_path / "far.png"
        png1 = page.screenshot(path=str(shot1))
        assert math.dist(here, there) > 40, f"the robot did not move on screen ({here} -> {there}): see {shot1}"
        assert _robot_grey(_pixel(png1, there)), f"no robot at {there} at t={far}: see {shot1}"
        assert not _robot_grey(_pixel(png1, here)), f"the robot is still at its start at t={far}: see {shot1}"
        page.mouse.move(500, 300)  # the orbit camera: a drag turns the view, the wheel zooms in
        page.mouse.down()
        page.mouse.move(600, 320, steps=5)
        page.mouse.up()
        turned = page.evaluate(f"() => window.view3d.project('{TORSO}')")
        assert math.dist(turned, there) > 20
        page.mouse.wheel(0, -400)
        page.wait_for_timeout(100)
        assert page.evaluate(f"() => window.view3d.project('{TORSO}')") != turned
        _seek(page, t0)  # and play goes on in time
        page.click("#play")
        page.wait_for_function(f"() => window.view3d.t > {t0 + 0.3}", timeout=10_000)
    finally:
        server.stop()


def test_the_self_contained_page_opens_from_a_file(drive, page, tmp_path):
    tl, t0, far = drive
    path = write_static_page(tl, tmp_path / "view3d.html")
    _open(page, path.as_uri())
    there = _seek(page, far)
    png = page.screenshot(path=str(tmp_path / "file.png"))
    assert _robot_grey(_pixel(png, there)), f"no robot at {there}: see {tmp_path / 'file.png'}"


def test_the_live_3d_view_needs_the_wall_clock(write_team, tmp_path):
    from deploy.run.launcher import LaunchError
    from tests.conftest import DEMO, run_team

    with pytest.raises(LaunchError, match="wall clock"):
        run_team(write_team(DEMO), tmp_path / "run", view3d="127.0.0.1:0")
