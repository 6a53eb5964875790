"""The fetch/build team end to end (issue 7): planner, participant, confederate assistant and PR2,
each its own process over real Zenoh, with nominal bodies and the lockstep clock; every authority
mode with every preference setting, an overrun that forces a reschedule, and the SAGAT probe (the
planner's refusals of invalid or infeasible messages: tests/planner/test_fetchbuild_loop.py)."""
from __future__ import annotations

import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import msgspec
import pytest

from planner.engine import Duration, check, read_problem
from planner.fetchbuild.measures import station_overlaps, window_violations

from .conftest import REPO, pid_alive

NOMINAL = REPO / "deploy" / "fetchbuild-nominal.toml"
PROBLEM = read_problem(REPO / "deploy" / "problems" / "fetchbuild.json")
MODES = ("manual", "semi", "autonomous")
SETTINGS = ("positive", "neutral", "negative")
MEMBERS = ("subject", "robot", "assistant")


def _mixteam_run(team, out, *args) -> dict:
    cmd = [sys.executable, "-m", "deploy.cli", "run", str(team), "--out", str(out), "--quiet", *args]
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, f"{' '.join(cmd)}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return json.loads((out / "summary.json").read_text())


@pytest.fixture(scope="module")
def matrix(tmp_path_factory):
    root = tmp_path_factory.mktemp("fetchbuild")
    combos = [(m, p) for m in MODES for p in SETTINGS]
    with ThreadPoolExecutor(3) as pool:
        futures = {c: pool.submit(_mixteam_run, NOMINAL, root / f"{c[0]}-{c[1]}", "--authority", c[0],
                                  "--preference", c[1]) for c in combos}
        return {c: f.result() for c, f in futures.items()}


@pytest.fixture(scope="module")
def overrun(tmp_path_factory):
    """Kits A and D fetched before the start, the SAGAT probe 200 s into execution, and the assistant's
    second subtask running 1.5 times its upper bound."""
    root = tmp_path_factory.mktemp("fetchbuild-overrun")
    text = NOMINAL.read_text()
    text = text.replace('prefetched = []', 'prefetched = ["fetch1", "fetch5"]')
    text = text.replace('# sagat_at = 200.0', 'sagat_at = 200.0')
    text = text.replace('persona = "confederate"\nbody = "nominal"',
                        'persona = "confederate"\nbody = "nominal"\noverrun_nth = 2\noverrun_factor = 1.5')
    team = root / "team.toml"
    team.write_text(text)
    return _mixteam_run(team, root / "run")


def _rows(summary):
    return summary["executed"]


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("setting", SETTINGS)
def test_every_mode_and_setting_fetches_and_builds_every_kit(matrix, mode, setting):
    s = matrix[(mode, setting)]
    assert s["outcome"] == "completed", s["reason"]
    assert s["authority"] == mode and s["preference"] == setting
    assert s["preference_applied"] == (setting if mode == "autonomous" else "not applicable"), s["allocation_fallback"]
    rows = _rows(s)
    assert sorted(r["subtask"] for r in rows) == sorted(t.id for t in PROBLEM.subtasks)
    assert all(r["finish"] is not None and r["finish"] > r["start"] for r in rows)
    assert s["kits_built"] == 8
    # no two members at one fetch station at once; every build within 10 minutes of its fetch's start
    assert station_overlaps(rows, {t.id: t.resource for t in PROBLEM.subtasks}) == []
    assert window_violations(rows, PROBLEM.windows) == []
    for k in range(1, 9):
        r = {x["subtask"]: x for x in rows}
        assert r[f"build{k}"]["finish"] - r[f"fetch{k}"]["start"] <= 600
        assert r[f"build{k}"]["start"] >= r[f"fetch{k}"]["finish"]
    assert check(PROBLEM, rows) == []  # durations, capabilities, precedence (kit 3 before kit 4), stations
    # the keys in summary.json
    assert s["assembly_time"] == max(r["finish"] for r in rows) - min(r["start"] for r in rows)
    assert set(s["idle_time"]) == set(MEMBERS) and set(s["utilization"]) == set(MEMBERS)
    assert all(0 <= u <= 1 for u in s["utilization"].values())
    assert isinstance(s["fiwa"], int)
    # 003 IV.I in simulated seconds: the participant's decisions (none when the robot allocates alone)
    asked = mode != "autonomous" or setting != "neutral"
    assert (s["rescheduling_time"] > 0) == asked and s["rescheduling_time"] >= s["participant_decision_seconds"]
    assert s["replanning"]["count"] == len(s["reschedules"])
    # every member a separate process, all gone
    pids = [p["pid"] for p in s["peers"]]
    assert {p["name"] for p in s["peers"]} == {"recorder", "planner", *MEMBERS}
    assert len(pids) == len(set(pids)) and not any(pid_alive(p) for p in pids)


@pytest.mark.parametrize("setting", SETTINGS)
def test_authority_is_respected(matrix, setting):
    manual = matrix[("manual", setting)]
    assert {r["subtask"]: r["member"] for r in _rows(manual)} == manual["allocation"]
    semi = matrix[("semi", setting)]
    picked = set(semi["allocation"])
    assert picked and all(m == "subject" for m in semi["allocation"].values())
    assert {r["subtask"] for r in _rows(semi) if r["member"] == "subject"} == picked
    # rescheduling time: the decisions each mode asks of the participant (agents/fetchbuild/deciding.py) make
    # manual the slowest, autonomous the fastest; tests/test_fetchbuild_directions.py turns it
    auto = matrix[("autonomous", setting)]
    assert manual["rescheduling_time"] > semi["rescheduling_time"] > auto["rescheduling_time"]
    assert manual["participant_decision_seconds"] > 0 and semi["participant_decision_seconds"] > 0


def test_preference_settings_bound_the_participants_work_under_autonomy(matrix):
    prefers = matrix[("autonomous", "positive")]["prefers"]
    assert prefers in ("fetch", "build")

    def counts(setting):
        rows = _rows(matrix[("autonomous", setting)])
        kinds = [r["subtask"].rstrip("0123456789") for r in rows if r["member"] == "subject"]
        return sum(k == prefers for k in kinds), sum(k != prefers for k in kinds)

    assert counts("positive")[1] <= 1  # at most one non-preferred subtask (001 5.2)
    assert counts("negative")[0] <= 1  # at most one preferred subtask
    assert matrix[("autonomous", "neutral")]["participant_decision_seconds"] == 0  # nobody asked


def test_an_overrun_triggers_a_reschedule_that_stays_feasible(overrun):
    s = overrun
    assert s["outcome"] == "completed", s["reason"]
    assert s["reschedules"], "running past the upper bound must reschedule"
    first = s["reschedules"][0]
    assert "ran past the upper bound" in first["reason"]
    over = {r["subtask"] for r in s["reschedules"]}
    assert all(r["check_errors"] == [] and r["makespan"] is not None for r in s["reschedules"])
    # each schedule the planner adopted, checked independently against the team's problem (kits A and D
    # fetched before the start; the overrun subtasks allowed their actual length)
    rows = {r["subtask"]: r for r in _rows(s)}
    base = msgspec.structs.replace(
        PROBLEM, subtasks=[t for t in PROBLEM.subtasks if t.id not in ("fetch1", "fetch5")],
        precedence=[e for e in PROBLEM.precedence if e.before not in ("fetch1", "fetch5")],
        windows=[w for w in PROBLEM.windows if w.from_start not in ("fetch1", "fetch5")])

    def relaxed(extra: float):
        return msgspec.structs.replace(base, subtasks=[msgspec.structs.replace(t, durations={
            m: Duration(d.lb, d.ub + (extra if t.id in over else 3.0), d.expected) for m, d in t.durations.items()})
            for t in base.subtasks])

    longest = max(rows[x]["finish"] - rows[x]["start"] for x in over)
    for sched in s["schedules"]:
        assert check(relaxed(longest), sched["assignments"]) == [], sched["at"]
    assert check(relaxed(longest), list(rows.values())) == []
    assert sorted(rows) == sorted(t.id for t in base.subtasks)
    assert window_violations(list(rows.values()), PROBLEM.windows) == []
    assert station_overlaps(list(rows.values()), {t.id: t.resource for t in PROBLEM.subtasks}) == []


def test_sagat_probe_scores_the_participants_answers(overrun):
    sg = overrun["sagat"]
    assert sg["at"] >= 200.0 and set(sg["truth"]) == {"1", "5", "9", "13", "17"}
    assert overrun["sa_score"] == sg["score"] == sum(sg["per_question"].values()) >= 0
    assert overrun["figures"]["sa_score"] == sg["score"]
    # the truth holds the prefetched kits' builds but never their fetches
    every = {t for q in sg["truth"].values() for ts in q.values() for t in ts}
    assert "Fetch A" not in every and "Fetch D" not in every


# The planner's refusals of invalid or infeasible messages, in-process: tests/planner/test_fetchbuild_loop.py
# drives its pure loop (planner.fetchbuild.loop) with scripted messages.


@pytest.fixture(scope="module")
def world_runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("fetchbuild-world")
    with ThreadPoolExecutor(2) as pool:
        futures = {m: pool.submit(_mixteam_run, REPO / "deploy" / "fetchbuild.toml", root / m, "--authority", m)
                   for m in MODES}
        return {m: f.result() for m, f in futures.items()}


@pytest.mark.parametrize("mode", MODES)
def test_world_bodies_fetch_and_build_every_kit_in_the_lab(world_runs, mode):
    """deploy/fetchbuild.toml: the members' bodies are the world's (SkillRequest on skill/<member>)."""
    s = world_runs[mode]
    assert s["outcome"] == "completed", s["reason"]
    assert s["authority"] == mode
    assert s["world_events"].get("kit_fetched") == 8 and s["world_events"].get("kit_built") == 8
    assert s["world_events"].get("skill_done") == 16 and s["zone_violations"] == 0 and s["failures"] == []
    rows = _rows(s)
    assert station_overlaps(rows, {t.id: t.resource for t in PROBLEM.subtasks}) == []
    assert window_violations(rows, PROBLEM.windows) == []
    assert s["robot_seconds_from"].endswith("fetchbuild-lab.toml")
    assert len({p["pid"] for p in s["peers"]}) == 6


def test_an_overrun_from_the_fault_plan_reschedules(tmp_path):
    """The launcher's fault plan makes the assistant run its next subtask past its upper bound."""
    team = tmp_path / "team.toml"
    team.write_text(NOMINAL.read_text() + '\n[[faults]]\nat = 100.0\nmember = "assistant"\nfault = "overrun"\n')
    s = _mixteam_run(team, tmp_path / "run")
    assert s["outcome"] == "completed", s["reason"]
    late = [r for r in s["reschedules"] if "ran past the upper bound" in r["reason"]]
    assert late and all(r["check_errors"] == [] for r in s["reschedules"])
    assert late[0]["at"] > 100.0
