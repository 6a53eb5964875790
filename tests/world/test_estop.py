"""The emergency stop in physics (world.estop): engaged mid-motion, the arm's joints stop within one physics step
and stay still, the base brakes within its deceleration limit, the skill waits; released, it goes on from
there and completes."""
from __future__ import annotations

import numpy as np

from world.kitting.world import KittingWorld


STILL = 5e-3  # rad/s: "zero" for a held joint (a braking base shakes a held arm by about 1e-3 rad/s)


def _qvel(w) -> np.ndarray:
    return np.asarray(w.robot.articulation.get_qvel(), dtype=float)


def _base_speed(w, step) -> np.ndarray:
    """The base's joint speeds over one physics step, from its positions: what it does. (PhysX's reported velocity
    of a driven joint lags that by about h times the drive's bandwidth: half of it at 50 Hz.)"""
    before = w.robot.qpos()[w.robot.BASE]
    step()
    return np.abs(w.robot.qpos()[w.robot.BASE] - before) / w.h


def _run_until_phase(w, h, moving, limit=60.0):
    while w.t < limit and not h.done:
        w.step(w.h)
        if moving(h) and np.abs(_qvel(w)).max() > 0.05:
            return
    raise AssertionError(f"the skill never reached a moving phase (phase {h.phase})")


def test_estop_mid_placement_holds_the_arm_and_resumes(kitting_lab):
    w = KittingWorld(kitting_lab, seed=11)
    h = w.robot_pick_and_place("blue", 7)
    arm = w.robot.ARM
    _run_until_phase(w, h, lambda h: "block" in h.detail and w._held is not None)  # carrying it, arm moving
    assert np.abs(_qvel(w)[arm]).max() > 0.05  # the arm is moving when the stop comes
    phase = h.phase
    w.emergency_stop(True)
    w.step(w.h)  # one physics step
    assert np.abs(_qvel(w)[arm]).max() < STILL
    q_held = w.robot.qpos()
    for _ in range(int(2.0 / w.h)):  # two seconds engaged: nothing of the arm moves, the skill waits
        w.step(w.h)
        assert np.abs(_qvel(w)[arm]).max() < STILL
    assert np.allclose(w.robot.qpos()[arm], q_held[arm], atol=1e-3)
    assert not h.done and h.phase == phase
    w.emergency_stop(False)
    assert w.run_until(h, timeout=120.0), h.phase
    assert h.ok, h.result
    assert w.spot_contents()[7] == "blue"


def test_estop_brakes_a_moving_base_within_its_limit(kitting_lab):
    w = KittingWorld(kitting_lab, seed=12)
    h = w.robot_pick_and_place("green", 3)
    base = w.robot.BASE
    v0 = _base_speed(w, lambda: w.step(w.h))
    while w.t < 30 and np.hypot(*v0[:2]) < 0.2:
        v0 = _base_speed(w, lambda: w.step(w.h))
    assert v0[:2].max() > 0.1, "the base never drove"
    w.emergency_stop(True)
    decel = w.robot.spec.limits()[3][base]
    stop_s = float(np.max(v0 / decel))
    speeds = np.array([_base_speed(w, lambda: w.step(w.h)) for _ in range(int((stop_s + 1.0) / w.h))])
    # it brakes, not stops dead: it comes to rest in about the time its deceleration limit needs from that speed
    rest = int(np.argmax(speeds.max(axis=1) < 0.01)) * w.h
    assert speeds[-1].max() < 0.01 and 0.8 * stop_s <= rest <= stop_s + 0.5, (rest, stop_s)
    assert not h.done
    w.emergency_stop(False)
    assert w.run_until(h, timeout=120.0) and h.ok, h.result
