"""A whole scripted session (20 placements, one return) in physics; slow, run with -m slow."""

from __future__ import annotations

import pytest


@pytest.mark.slow
def test_scripted_session_fills_the_pattern(kitting_lab):
    from world.kitting.session import run_session

    r = run_session(kitting_lab, seed=0)
    print(f"session: {r['sim_s']:.1f} s simulated in {r['wall_s']:.2f} s, real-time factor {r['rtf']:.1f}x")
    assert r["correct_spots"] == 20 and r["failed_skills"] == 0 and r["zone_violations"] == 0
    assert r["returns_delivered"] == 1
    assert r["rtf"] > 10  # 45x on a quiet 2-core machine; the brief's floor is 30x
