"""The kitting study: its design, its analyses, and a small study run end to end
(real sessions, each its own processes), resumed without redoing finished sessions."""
from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console

from deploy.studies import kitting_analysis as KA
from deploy.studies.kitting import KittingStudy, design, group_sizes
from deploy.studies.study import run_study

from .conftest import REPO


def test_the_paper_design_has_its_groups_and_balanced_orders():
    study = KittingStudy()
    assert group_sizes(study, 48) == {"lead": 17, "collaborative-lead": 20, "collaborative-follow": 4, "follow": 3,
                                      "other": 4}
    people = design(study, 48, seed=1)
    orders = Counter(tuple(p["order"]) for p in people)
    assert len(orders) == 6 and set(orders.values()) == {8}  # six orders of B, C, D, eight each
    assert Counter(p["persona"] for p in people if p["group"] == "other") == {"error-prone": 2, "late-drop": 2}
    assert design(study, 48, seed=1) == people  # seeded
    assert len({tuple(sorted(p["params"].items())) for p in people}) > 40  # every participant its own


def test_a_small_study_keeps_every_group():
    sizes = group_sizes(KittingStudy(), 6)
    assert sum(sizes.values()) == 6 and set(sizes) == {"lead", "collaborative-lead", "collaborative-follow",
                                                      "follow", "other"}


def test_overall_preference_is_the_area_from_t0():
    # a constant estimate c gives op = c (1 - t0); one that steps from 0.2 to 0.8 at mid-time lies between
    assert KA.overall_preference([(0.0, 0.6, 0.1)], 100.0, t0=0.2) == pytest.approx(0.48, abs=1e-6)
    step = KA.overall_preference([(0.0, 0.2, 0.1), (50.0, 0.8, 0.1)], 100.0, t0=0.2)
    assert 0.2 * 0.8 < step < 0.8 * 0.8
    assert step == pytest.approx(0.2 * 0.3 + 0.8 * 0.5, abs=0.03)  # the fit smooths the step, not its area


def test_kruskal_and_dunn_find_the_group_that_differs():
    rng = np.random.default_rng(0)
    groups = {"B": list(rng.normal(5, 1, 20)), "C": list(rng.normal(2, 1, 20)), "D": list(rng.normal(2, 1, 20))}
    kw = KA.kruskal(groups)
    assert kw["df"] == 2 and kw["p"] < 0.001
    assert kw["dunn"]["B-C"] < 0.01 and kw["dunn"]["B-D"] < 0.01 and kw["dunn"]["C-D"] > 0.05
    assert KA.kruskal({"B": [1.0, 1.0], "C": [1.0, 1.0]})["p"] == 1.0  # nothing to tell apart


def test_bad_study_files_are_refused(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('study = "kitting"\nparticipants = 2\n[groups]\nlead = 5\n')
    with pytest.raises(ValueError, match="groups hold 5"):
        run_study(bad, participants=None, seed=None, out=tmp_path / "o", jobs=1)
    bad.write_text('study = "kitting"\ngroups = {nosuch = 1}\nparticipants = 1\n')
    with pytest.raises(ValueError, match="persona 'nosuch'"):
        run_study(bad, participants=None, seed=None, out=tmp_path / "o2", jobs=1)
    bad.write_text('participants = 1\n')
    with pytest.raises(ValueError, match="say which study"):
        run_study(bad, participants=None, seed=None, out=tmp_path / "o3", jobs=1)


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    path = root / "study.toml"
    path.write_text(f'study = "kitting"\nteam = "{REPO / "deploy" / "demo.toml"}"\nparticipants = 2\nseed = 3\n'
                    'patterns = ["B", "D"]\njobs = 2\n[groups]\nlead = 1\nfollow = 1\n')
    out = root / "out"
    console = Console(file=io.StringIO(), width=120)
    _, summary = run_study(path, participants=None, seed=None, out=out, jobs=None, console=console)
    return path, out, summary


def test_the_study_runs_every_session_and_writes_its_analyses(small_study):
    _, out, summary = small_study
    assert summary["sessions"] == 4 and summary["completed"] == 4
    people = {p["persona"]: p for p in summary["participant_records"]}
    assert set(people) == {"lead", "follow"}
    for p in people.values():
        assert sorted(s["pattern"] for s in p["sessions"]) == ["B", "D"]
        assert [s["pattern"] for s in p["sessions"]] == p["order"]
        assert all(s["trace"] and s["op"] is not None for s in p["sessions"])
        for s in p["sessions"]:
            assert (out / "sessions" / f"{p['id']}-T{s['task']}-{s['pattern']}" / "session.sqlite").exists()
    assert people["lead"]["op"] < people["follow"]["op"]  # Fig. 10's direction on the two extremes
    saved = json.loads((out / "summary.json").read_text())
    for key in ("fig10_op_by_group", "fig11_op_by_pattern", "fig12_assigned_by_robot_by_pattern", "fig13_colors",
                "fig14_correlations", "fig15_traces", "mistakes_by_pattern", "findings", "wall_seconds",
                "mean_realtime_factor"):
        assert key in saved
    by_group = saved["fig12_assigned_by_robot_by_pattern"]["by_group"]
    assert by_group["follow"]["B"]["values"] == [s["figures"]["assigned_to_human"] for s in people["follow"]["sessions"]
                                                 if s["pattern"] == "B"]
    assert sum(saved["mistakes_by_pattern"]["patterns"][pt]["n"] for pt in "BD") == 4
    done = saved["fig13_colors"]["total"]
    assert sum(done["done_by_participant"].values()) + sum(done["done_by_robot"].values()) == 4 * 20
    for f in saved["figure_files"]:
        assert (out / f).stat().st_size > 1000


def test_a_study_resumes_without_redoing_finished_sessions(small_study):
    path, out, summary = small_study
    first = sorted(out.glob("sessions/*/session.sqlite"))
    stamps = {f: f.stat().st_mtime_ns for f in first}
    redo = first[0].parent
    (redo / "summary.json").unlink()  # as if interrupted during this session
    console = Console(file=io.StringIO(), width=120)
    _, again = run_study(path, participants=None, seed=None, out=out, jobs=1, console=console)
    assert "resuming: 3 of 4" in console.file.getvalue()
    assert again["completed"] == 4
    assert again["wall_seconds"] > summary["wall_seconds"]  # the earlier run's time is kept, this one's added
    assert all(f.stat().st_mtime_ns == stamps[f] for f in first if f.parent != redo)
    assert (redo / "summary.json").exists()
    with pytest.raises(ValueError, match="another study"):
        run_study(path, participants=None, seed=99, out=out, jobs=1, console=console)


def test_the_fetchbuild_study_runs_each_authority_condition(tmp_path):
    path = tmp_path / "fb.toml"
    path.write_text(f'study = "fetchbuild"\nteam = "{REPO / "deploy" / "fetchbuild-nominal.toml"}"\n'
                    'participants = 2\npersonas = ["average"]\n')
    console = Console(file=io.StringIO(), width=120)
    out, summary = run_study(path, participants=None, seed=None, out=tmp_path / "out", jobs=2, console=console)
    assert not summary["failed"]
    rows = summary["sessions"]
    assert len(rows) == 6 and {r["condition"] for r in rows} == {"manual", "semi", "autonomous"}
    assert [r["order"] for r in rows if r["trial"] == 1][0] != [r["order"] for r in rows if r["trial"] == 1][1]
    for r in rows:
        assert r["assembly_time"] > 0 and (out / "sessions" / r["name"] / "session.sqlite").exists()
    a = summary["analysis"]["rescheduling_time"]["conditions"]
    assert a["autonomous"]["mean"] < a["manual"]["mean"]  # the participant's decisions take time (003 V.B)
    assert (out / "figures" / "authority.png").stat().st_size > 1000
    _, again = run_study(path, participants=None, seed=None, out=out, jobs=1, console=console)
    assert "resuming: 6 of 6" in console.file.getvalue() and again["analysis"] == summary["analysis"]


def _processes_mentioning(text: str) -> list[int]:
    """Processes whose command line names ``text`` (the study's folder: its peers are started with it)."""
    found = []
    for proc in Path("/proc").iterdir():
        if proc.name.isdigit() and int(proc.name) != os.getpid():
            try:
                if text in (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace"):
                    found.append(int(proc.name))
            except OSError:
                pass  # ended while we looked
    return found


def test_a_terminated_study_stops_its_sessions_and_starts_no_other(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(f'study = "kitting"\nteam = "{REPO / "deploy" / "demo.toml"}"\nparticipants = 2\nseed = 3\n'
                    'patterns = ["B", "C", "D"]\n[groups]\nlead = 1\nfollow = 1\n')
    out = tmp_path / "out"
    study = subprocess.Popen([sys.executable, "-m", "deploy.cli", "study", str(path), "--out", str(out), "--jobs", "1"],
                             cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        while not list(out.glob("sessions/*/summary.json")) or len(list(out.glob("sessions/*"))) < 2:
            assert study.poll() is None, "the study ended before its 2nd session"  # the per-test timeout bounds it
            time.sleep(0.2)
        study.send_signal(signal.SIGTERM)  # during the second session, with four more queued
        output, _ = study.communicate(timeout=60)
    finally:
        if study.poll() is None:
            study.kill()
    assert study.returncode != 0 and "run the same command again to resume" in output
    assert len(list(out.glob("sessions/*"))) == 2  # no queued session was started after the signal
    time.sleep(1.0)
    assert _processes_mentioning(str(out)) == []  # every peer of the interrupted session has ended
