"""The pilot team of 004 IV.A in SAPIEN physics (issue 17): world, planner, the human builder, Burra and Kooka, each
its own process, lockstep. Kooka is killed after its third bin; in both of 004's conditions the team completes both
kits, ``mixteam audit`` passes, the failure is followed by a new schedule, and the manual participant's decision
takes time and picks one of 004's two options. Also the pieces: the youBot's 65 cm and 31.4 kg, the lab's routes
clear of the benches, the problem's separation (every fetch on the shelf) and 004's options as allocations."""
from __future__ import annotations

import json
from concurrent.futures import ThreadPoolExecutor

import pytest

from deploy.record.audit import audit
from planner.pilot.problem import classify, option_assignments

from .conftest import REPO, messages, run_team

TEAM = REPO / "deploy" / "pilot.toml"


def _mk(path):
    path.mkdir(parents=True)
    return path


def _run(root, authority, text=None):
    team = root / f"{authority}.toml"
    team.write_text((text or TEAM.read_text()).replace('authority = "autonomous"', f'authority = "{authority}"'))
    out = root / authority
    return run_team(team, out), out


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    root = tmp_path_factory.mktemp("pilot")
    with ThreadPoolExecutor(2) as pool:
        futs = {a: pool.submit(_run, root, a) for a in ("autonomous", "manual")}
        return {a: f.result() for a, f in futs.items()}


def _end(out) -> dict:
    return json.loads(messages(out, "kind = 'session_end'")[0][4])


@pytest.mark.parametrize("authority", ["autonomous", "manual"])
def test_both_conditions_complete_in_physics_and_pass_the_audit(both, authority):
    res, out = both[authority]
    assert res.outcome == "completed", res.reason
    rep = audit(out)
    assert rep.ok, rep.as_dict()
    assert rep.lost == [] and rep.duplicated == []
    end = _end(out)
    f = end["figures"]
    assert f["bins_before_failure"] == 3  # Kooka failed after delivering three bins, as in 004
    assert f["failure_to_schedule_sim"] >= 0 and "failure_to_schedule_wall" in f
    built = {json.loads(m[4])["kit"] for m in messages(out, "kind = 'kit_built'")}
    assert built == {10 * k + s for k in (1, 2) for s in range(1, 8)}
    assert f["completion_time"] >= max(m[0] for m in messages(out, "kind = 'kit_built'")) - 1.0
    # nothing went to Kooka after it failed
    t_fail = f["failure_at"]
    assert not [m for m in messages(out, "kind = 'dispatch'") if json.loads(m[4])["member"] == "kooka" and m[0] > t_fail]


def test_the_manual_participant_decides_between_004s_options(both):
    _, out = both["manual"]
    end = _end(out)
    assert end["details"]["option"] in ("independent", "burra_fetches")
    assert end["figures"]["decision_time"] > 0
    asked = messages(out, "kind = 'allocation_request'")
    chose = messages(out, "kind = 'allocation_choice'")
    assert len(asked) == 1 and len(chose) == 1
    assert chose[0][0] - asked[0][0] == pytest.approx(end["figures"]["decision_time"], abs=1.0)
    # no new work is dispatched while the participant decides
    assert not [m for m in messages(out, "kind = 'dispatch'") if asked[0][0] < m[0] < chose[0][0]]


def test_autonomous_replans_at_once(both):
    _, out = both["autonomous"]
    f = _end(out)["figures"]
    assert f["decision_time"] == 0 and f["failure_to_schedule_sim"] <= 2.0


def test_the_fetches_keep_the_shelf_one_at_a_time(both):
    """004 eqs. 6-7: no two members at the shelf's front at once, by the world's FCL monitor."""
    for _, out in both.values():
        shelf = [json.loads(m[4]) for m in messages(out, "kind = 'zone_violation'")]
        assert not [v for v in shelf if v["zone"] == "shelf"]


def test_a_fail_task_of_kooka_goes_by_the_world(tmp_path):
    """``fault = "fail_task"``: Kooka reports its task failed while its body finished it; the planner goes by the
    world (the bin is at its bench: done), records the disagreement, and counts Kooka out."""
    text = TEAM.read_text().replace('fault = "kill"', 'fault = "fail_task"')
    res, out = _run(tmp_path, "autonomous", text)
    assert res.outcome == "completed", res.reason
    assert audit(out).ok
    end = _end(out)
    assert end["figures"]["bins_before_failure"] >= 3
    assert any("done by the world's word" in d for d in end["details"]["disagreements"])
    failed = [json.loads(m[4]) for m in messages(out, "kind = 'ack_finish'") if not json.loads(m[4])["ok"]]
    assert [f["member"] for f in failed] == ["kooka"]
    t = end["figures"]["failure_at"]
    assert not [m for m in messages(out, "kind = 'dispatch'") if json.loads(m[4])["member"] == "kooka" and m[0] > t]


def test_youbot_is_004s_size():
    from world.robots.youbot import YouBot

    assert YouBot.height() == pytest.approx(0.65, abs=1e-6)
    assert YouBot.mass() == pytest.approx(31.4, abs=1e-6)


def test_routes_keep_clear_of_the_benches():
    from world.pilot.lab import load_pilot_lab

    lab = load_pilot_lab(REPO / "deploy" / "scenarios" / "pilot-lab.toml")
    points = [lab.human_build_stand(1), lab.human_build_stand(2), lab.human_drop_stand(1), (0.0, -0.2),
              (lab.robot_shelf_stand(11).x, lab.robot_shelf_stand(11).y), (lab.robot_shelf_stand(27).x, 1.9)]
    for a in points:
        for b in points:
            path = [a, *lab.route(a, b)]
            for p, q in zip(path, path[1:]):
                for k in range(51):
                    x, y = p[0] + (q[0] - p[0]) * k / 50, p[1] + (q[1] - p[1]) * k / 50
                    for be in lab.benches:
                        dx = max(abs(x - be.center[0]) - be.size[0] / 2, 0.0)
                        dy = max(abs(y - be.center[1]) - be.size[1] / 2, 0.0)
                        assert (dx * dx + dy * dy) ** 0.5 >= lab.human.radius - 1e-9, (a, b, (x, y))


def test_004s_options_as_allocations():
    m = ("human", "burra", "kooka")
    rest = ["fetch13", "build13", "fetch23", "build23"]
    ind = option_assignments(rest, "independent", m)
    assert ind == {"fetch13": "human", "build13": "human", "fetch23": "burra", "build23": "burra"}
    bf = option_assignments(rest, "burra_fetches", m)
    assert bf == {"fetch13": "burra", "build13": "human", "fetch23": "burra", "build23": "human"}
    assert classify(ind, m) == "independent" and classify(bf, m) == "burra_fetches"
    assert classify({**ind, "fetch13": "burra"}, m) == "other"
    with pytest.raises(ValueError, match="option"):
        option_assignments(rest, "both", m)


def test_a_lockstep_session_is_the_same_twice(tmp_path):
    """In lockstep the pilot planner's engine runs on a budget of iterations (planner.engine.LOCKSTEP_ITERATIONS),
    not on seconds, and every member hears of Kooka's death from the tick that says so (Tick.alive), not from its
    own liveliness subscription: two runs of one seed, side by side on a busy machine, dispatch the same work at
    the same times (a CI run had the replan after Kooka's kill at 109 s in one run and 110 s in the other)."""
    with ThreadPoolExecutor(2) as pool:
        runs = list(pool.map(lambda k: _run(_mk(tmp_path / f"r{k}"), "autonomous"), (0, 1)))
    rows = []
    for res, out in runs:
        assert res.outcome == "completed", res.reason
        rows.append([(m[0], {k: v for k, v in json.loads(m[4]).items() if k != "solve_ms"})  # (the wall clock's)
                     for m in messages(out, "kind IN ('dispatch', 'schedule') AND sender = 'planner'")])
    assert rows[0] == rows[1]
