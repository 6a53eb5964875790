"""A study's sessions on a Dask cluster (deploy/studies/cluster.py, issue 19): the same sessions as the local
pool, a worker killed with SIGKILL mid-study costs only its session, and a stopped cluster run resumes.
Real sessions (each a launcher with its own peer processes) on a real LocalCluster."""
from __future__ import annotations

import io
import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from rich.console import Console

from deploy.studies.study import run_study

from .conftest import REPO
from .test_study import _processes_mentioning

# what depends on the wall clock or the machine, not on the seed: wall times, ports, pids, the planner's
# decision latency; sim_duration too (the launcher sees the session's end within a tick of it, which
# differs between two runs on the local pool alike)
WALL_KEYS = {"wall_duration", "run_wall_duration", "real_time_factor", "realtime_factor", "router", "peers",
             "sim_duration", "lag", "pace_warnings"}  # lags: from arrival order, which the wall decides


def comparable(summary: dict) -> dict:
    out = {k: v for k, v in summary.items() if k not in WALL_KEYS}
    out["figures"] = {k: v for k, v in summary.get("figures", {}).items() if not k.endswith("_ms")}
    return out


def session_summaries(out: Path) -> dict[str, dict]:
    return {d.name: comparable(json.loads((d / "summary.json").read_text())) for d in (out / "sessions").iterdir()}


def session_ends(folder: Path) -> int:
    con = sqlite3.connect(f"file:{folder / 'session.sqlite'}?mode=ro", uri=True)
    try:
        return con.execute("SELECT count(*) FROM messages WHERE kind = 'session_end'").fetchone()[0]
    finally:
        con.close()


def quiet() -> Console:
    return Console(file=io.StringIO(), width=160)


@pytest.fixture(scope="module")
def study_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cluster") / "study.toml"  # 3 participants x 2 tasks: 6 lockstep sessions
    path.write_text(f'study = "kitting"\nteam = "{REPO / "deploy" / "demo.toml"}"\nparticipants = 3\nseed = 3\n'
                    'patterns = ["B", "D"]\n[groups]\nlead = 1\ncollaborative-lead = 1\nfollow = 1\n')
    return path


@pytest.fixture(scope="module")
def local_run(study_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "out"
    _, summary = run_study(study_file, participants=None, seed=None, out=out, jobs=2, console=quiet())
    assert summary["completed"] == 6
    return out, summary


def test_a_study_on_a_local_cluster_gives_the_same_sessions(study_file, local_run, tmp_path):
    local_out, local_summary = local_run
    console = quiet()
    out, summary = run_study(study_file, participants=None, seed=None, out=tmp_path / "out", jobs=2,
                             console=console, cluster="local")
    assert "sessions on a local Dask cluster of 2 workers" in console.file.getvalue()
    assert summary["sessions"] == 6 and summary["completed"] == 6
    assert session_summaries(out) == session_summaries(local_out)
    assert summary["findings"] == local_summary["findings"]  # the analyses do not know how the sessions ran
    for folder in (out / "sessions").iterdir():  # the worker's folder came back whole
        assert (folder / "launcher.log").exists() and (folder / "logs").is_dir() and session_ends(folder) == 1
    assert (out / "figures").is_dir()


def test_a_worker_killed_mid_study_costs_only_its_session(study_file, local_run, tmp_path):
    local_out, _ = local_run
    victim = "P02-T1-D"  # the third session: two workers, so it starts once one of the first two ends
    killed: list[int] = []

    def kill_its_worker() -> None:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            peers = _processes_mentioning(f"mixteam-{victim}-")  # its peers: their specs lie in its folder
            if len(peers) >= 3:  # the session is under way: kill -9 the worker whose session process runs it
                session = _parent(peers[0])
                worker = _parent(session)
                assert worker > 1 and _worker_of(session) == worker, "not the session's own worker"
                os.kill(worker, signal.SIGKILL)
                killed.append(worker)
            time.sleep(0.05)

    watcher = threading.Thread(target=kill_its_worker, daemon=True)
    watcher.start()
    console = quiet()
    out, summary = run_study(study_file, participants=None, seed=None, out=tmp_path / "out", jobs=2,
                             console=console, cluster="local")
    watcher.join(timeout=5)
    log = console.file.getvalue()
    assert killed, "the session to kill was never seen running"
    assert f"{victim}: its worker was lost" in log and "submitted again (try 2 of 3)" in log
    outcomes = {d.name: json.loads((d / "summary.json").read_text()).get("outcome") if (d / "summary.json").exists()
                else None for d in (out / "sessions").iterdir()}
    assert summary["sessions"] == 6 and summary["completed"] == 6, f"{outcomes}\n{log}"
    assert sorted(d.name for d in (out / "sessions").iterdir()) == sorted(session_summaries(local_out))
    assert all(len(p["sessions"]) == 2 for p in summary["participant_records"])  # nothing counted twice
    assert session_ends(out / "sessions" / victim) == 1  # one run of it recorded, not two
    assert session_summaries(out) == session_summaries(local_out)
    time.sleep(0.5)
    assert _processes_mentioning(f"mixteam-{victim}-") == []  # the lost try's peers went with their worker,
    deadline = time.monotonic() + 30  # and so did its session process (at once; at worst after its 20 s)
    while _processes_mentioning(f"deploy.studies.sessions {killed[0]} ") and time.monotonic() < deadline:
        time.sleep(0.2)
    assert _processes_mentioning(f"deploy.studies.sessions {killed[0]} ") == []


def _worker_of(pid: int) -> int:
    """The worker a session process names on its command line (python -m deploy.studies.sessions WORKER FD)."""
    return int(Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")[3])


def _parent(pid: int, gone: int | None = None) -> int:
    """Its parent's pid (``gone`` if it has ended meanwhile, when given)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("PPid:"):
                return int(line.split()[1])
    except OSError:
        if gone is not None:
            return gone
        raise
    raise AssertionError(f"no parent of {pid}")


def test_a_cluster_run_stopped_halfway_resumes(study_file, local_run, tmp_path):
    local_out, _ = local_run
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "deploy.cli", "study", str(study_file), "--out", str(out), "--cluster", "local",
           "--jobs", "2"]
    study = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        while len(list(out.glob("sessions/*/summary.json"))) < 3:  # bounded by the suite's per-test timeout
            assert study.poll() is None, "the study ended before it got halfway"
            time.sleep(0.1)
        study.send_signal(signal.SIGTERM)
        output, _ = study.communicate(timeout=60)
    finally:
        if study.poll() is None:
            study.kill()
    assert study.returncode != 0 and "run the same command again to resume" in output
    finished = {f.parent: f.stat().st_mtime_ns for f in out.glob("sessions/*/summary.json")}
    assert 3 <= len(finished) < 6
    time.sleep(1.0)
    assert _processes_mentioning("mixteam-P0") == []  # no session of the stopped run still going
    orphans = [p for p in _processes_mentioning("-m deploy.studies.sessions ") if _parent(p, gone=0) == 1]
    assert orphans == []  # nor a session process of its workers
    console = quiet()
    _, summary = run_study(study_file, participants=None, seed=None, out=out, jobs=2, console=console,
                           cluster="local")
    assert f"resuming: {len(finished)} of 6" in console.file.getvalue()
    assert summary["completed"] == 6
    assert all(f.stat().st_mtime_ns == stamp for f, stamp in
               ((folder / "summary.json", stamp) for folder, stamp in finished.items()))  # not run again
    assert session_summaries(out) == session_summaries(local_out)


def test_an_unreachable_scheduler_is_a_clear_error(study_file, tmp_path):
    with pytest.raises(ValueError, match="cannot reach the Dask scheduler at .*start one with `dask scheduler`"):
        run_study(study_file, participants=None, seed=None, out=tmp_path / "out", jobs=2, console=quiet(),
                  cluster="tcp://127.0.0.1:9")


def test_a_sweep_runs_the_design_at_every_point_and_reports_each(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(f'study = "kitting"\nteam = "{REPO / "deploy" / "demo.toml"}"\nparticipants = 2\nseed = 3\n'
                    'patterns = ["B"]\n[groups]\nlead = 1\nfollow = 1\n'
                    '[sweep]\nmode = "random"\npoints = 2\nseed = 4\n'
                    '[sweep.persona]\nrecall = {low = 0.5, high = 0.9}\n'
                    '[sweep.params.planner]\nlockstep_nodes = [40, 300]\n')
    out, summary = run_study(path, participants=None, seed=None, out=tmp_path / "out", jobs=2, console=quiet())
    rows = summary["points"]
    assert len(rows) == 2 and summary["sessions"] == 4 and summary["completed"] == 4
    assert rows[0]["persona"]["recall"] != rows[1]["persona"]["recall"]  # drawn from the range, seeded
    for r in rows:
        assert 0.5 <= r["persona"]["recall"] <= 0.9 and r["params"]["planner"]["lockstep_nodes"] in (40, 300)
        assert r["sessions"] == 2 and {f["finding"] for f in r["findings"]} >= {"Fig. 10: op rises from lead to follow"}
        for folder in out.glob(f"sessions/x{r['point']:03d}-*"):  # the point's values reached its peers
            peers = {p.stem: json.loads(p.read_text()) for p in (folder / "peers").glob("*.json")}
            assert _find(peers["participant"], "recall") == r["persona"]["recall"]
            assert _find(peers["planner"], "lockstep_nodes") == r["params"]["planner"]["lockstep_nodes"]
    seeds = {d.name[5:]: json.loads((d / "summary.json").read_text())["seed"] for d in out.glob("sessions/x000-*")}
    assert seeds == {d.name[5:]: json.loads((d / "summary.json").read_text())["seed"]
                     for d in out.glob("sessions/x001-*")}  # the same participants and seeds at every point


def _find(tree, key):
    """The value of ``key`` anywhere in a peer's spec (its params, overrides...)."""
    if isinstance(tree, dict):
        if key in tree:
            return tree[key]
        for v in tree.values():
            if (found := _find(v, key)) is not None:
                return found
    return None


def test_a_sweep_that_names_what_does_not_exist_is_refused(tmp_path):
    path = tmp_path / "sweep.toml"
    base = f'study = "kitting"\nteam = "{REPO / "deploy" / "demo.toml"}"\nparticipants = 1\n[groups]\nlead = 1\n'
    for sweep, message in (('[sweep.persona]\nreccall = [0.5]\n', "persona parameter 'reccall'"),
                           ('[sweep.params.nosuch]\nx = [1]\n', "peer 'nosuch'"),
                           ('[sweep.params.planner]\nnodes = [1]\n', "planner's parameter 'nodes'"),
                           ('[sweep]\nmode = "grid"\n[sweep.persona]\nrecall = {low = 0.1, high = 0.2}\n',
                            "only in a random sweep"),
                           ('[sweep]\nmode = "random"\n[sweep.persona]\nrecall = [0.5]\n', "points >= 1")):
        path.write_text(base + sweep)
        with pytest.raises(ValueError, match=message):
            run_study(path, participants=None, seed=None, out=tmp_path / "out", jobs=1, console=quiet())


def test_a_study_on_a_scheduler_and_workers_of_ones_own(study_file, local_run, tmp_path):
    """`dask scheduler` and `dask worker ADDRESS` as the manual (docs/studies/cluster.md) starts them on several
    hosts, here on loopback: the study's first participant (its two sessions) gives the same sessions as the
    local pool."""
    import socket

    local_out, _ = local_run
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).parent / "dask")
    logs = open(tmp_path / "dask.log", "w")
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
                              stdout=logs, stderr=subprocess.STDOUT, cwd=tmp_path)]
    try:
        procs.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers", "2",
                                       "--memory-limit", "0", "--no-dashboard"], stdout=logs,
                                      stderr=subprocess.STDOUT, cwd=tmp_path))
        one = tmp_path / "one.toml"  # participant 1 of the study (same persona, parameters and seeds)
        one.write_text(study_file.read_text().replace("participants = 3", "participants = 1")
                       .replace("collaborative-lead = 1\nfollow = 1\n", ""))
        console = quiet()
        out, summary = run_study(one, participants=None, seed=None, out=tmp_path / "out", jobs=None,
                                 console=console, cluster=address)
        assert f"sessions on the Dask cluster at {address}" in console.file.getvalue()
        assert summary["completed"] == 2
        mine = session_summaries(out)
        assert mine == {k: v for k, v in session_summaries(local_out).items() if k in mine}
        assert sorted(mine) == ["P01-T1-B", "P01-T2-D"]
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        logs.close()


def test_a_fetchbuild_sweep_reports_each_point(tmp_path):
    path = tmp_path / "fb.toml"
    path.write_text(f'study = "fetchbuild"\nteam = "{REPO / "deploy" / "fetchbuild-nominal.toml"}"\n'
                    'participants = 1\npersonas = ["average"]\n'
                    '[sweep]\n[sweep.persona]\nweigh_s = [0.5, 5.0]\n')
    out, summary = run_study(path, participants=None, seed=None, out=tmp_path / "out", jobs=2, console=quiet(),
                             cluster=None)
    rows = summary["points"]
    assert [r["persona"]["weigh_s"] for r in rows] == [0.5, 5.0]
    assert all(r["completed"] == 3 for r in rows)
    quick, slow = (r["rescheduling_time"]["means"] for r in rows)
    assert slow["manual"] > quick["manual"]  # weighing each option slower shows where decisions are made
    assembly = [r["assembly_time"]["means"]["autonomous"] for r in rows]
    assert assembly[0] == assembly[1]  # and not where nobody decides by hand
    assert len(list(out.glob("sessions/x001-*"))) == 3
