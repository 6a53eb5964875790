"""The sessions of a study: many team sessions, each its own run folder, run in parallel and resumable.

The study's own module (``studies.kitting``, ``studies.fetchbuild``: their kinds) designs the sessions and
analyses them; ``study`` picks the study a study file names. This module only runs
sessions: each one a full launcher run (its own router and peer processes) in a
worker process, into ``DIR/sessions/<name>/``. A session whose summary.json says it
completed is not run again, so an interrupted study resumes where it stopped. The workers are
this machine's process pool, or (``cluster``) a Dask cluster's workers, each with a session
process of this module's (``python -m deploy.studies.sessions``) that runs its sessions the same way
(deploy/studies/cluster.py)."""
from __future__ import annotations

import json
import os
import shutil
import signal
import time

from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from multiprocessing import active_children, get_context
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from deploy.run.orphans import die_with_parent

DONE = ("completed",)


@dataclass(frozen=True)
class SessionSpec:
    """One session of a study: the team file, its seed, and what differs from the file."""

    name: str  # the folder under DIR/sessions
    team_file: str
    seed: int
    choices: dict[str, Any] = field(default_factory=dict)  # with_choices: persona, pattern, authority...
    params: dict[str, dict[str, Any]] = field(default_factory=dict)  # peer name -> params merged into its own
    clock_mode: str | None = None  # realtime | fast | lockstep; default: the team file's
    faults: tuple[dict[str, Any], ...] = ()  # [[faults]] entries added to the team file's (the fault study)
    restart: tuple[str, ...] = ()  # members started again when they die (restart = "on-failure")


def default_jobs() -> int:
    """Sessions at once: one per core (measured on 2 cores, 6 kitting sessions in physics: 1 at
    once 59 s, 2 at once 34 s, 3 at once 32 s with each session much slower)."""
    return max(1, os.cpu_count() or 1)


def session_dir(out: Path, spec: SessionSpec) -> Path:
    return out / "sessions" / spec.name


def finished_summary(out: Path, spec: SessionSpec) -> dict | None:
    """The summary of a session that ran to its end before, else None."""
    path = session_dir(out, spec) / "summary.json"
    try:
        summary = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return summary if summary.get("outcome") in DONE else None


def run_session(spec: SessionSpec, folder: str) -> dict:
    """Run one session (in a worker process) and return its summary."""
    import msgspec

    if _stopping:  # the pool hands a queued session to a worker that was told to stop: start nothing
        raise KeyboardInterrupt("the study is stopping")

    from deploy.run.launcher import Launcher
    from deploy.team.teamfile import FaultEntry, load_team, with_choices

    team = with_choices(load_team(Path(spec.team_file)), **spec.choices)
    peers = tuple(msgspec.structs.replace(p, params={**p.params, **spec.params[p.name]}) if p.name in spec.params else p
                  for p in team.peers)
    peers = tuple(msgspec.structs.replace(p, restart="on-failure") if p.name in spec.restart else p for p in peers)
    faults = team.faults + tuple(msgspec.convert(f, FaultEntry) for f in spec.faults)
    team = msgspec.structs.replace(team, peers=peers, faults=faults)
    clock = msgspec.structs.replace(team.clock, mode=spec.clock_mode) if spec.clock_mode else team.clock
    signal.signal(signal.SIGTERM, _interrupt)  # the launcher then stops this session's peers
    out = Path(folder)
    if out.exists():
        shutil.rmtree(out)  # an unfinished earlier try of this very session
    out.mkdir(parents=True)
    with open(out / "launcher.log", "w") as log:
        result = Launcher(team, out, seed=spec.seed, clock=clock, progress=False, console=Console(file=log, width=100)).run()
    return result.summary


_stopping = False  # set by SIGTERM in a worker: it finishes its session's shutdown and runs no other
_exit_after: float | None = None  # a Dask worker's session process: end this long after the first SIGTERM


def _interrupt(signum, frame) -> None:
    global _stopping
    if _stopping:  # a second signal (a dying Dask worker's child can get two) must not cut the shutdown short
        return
    _stopping = True
    if _exit_after is not None:  # nobody waits for this session any more: its shutdown must not hang
        import threading

        timer = threading.Timer(_exit_after, os._exit, args=(1,))
        timer.daemon = True
        timer.start()
    raise KeyboardInterrupt(f"signal {signum}")


def run_sessions(specs: list[SessionSpec], out: Path, jobs: int | None = None, *, console: Console | None = None,
                 label: str = "sessions", cluster: str | None = None) -> dict[str, dict]:
    """Run every session not finished before; return name -> summary for all of them. ``cluster``: the
    address of a Dask scheduler (``local``: a LocalCluster here) to run them on instead of this
    machine's process pool (deploy/studies/cluster.py)."""
    console = console or Console(stderr=True)
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise ValueError("two sessions of the study share a name")
    summaries = {s.name: sm for s in specs if (sm := finished_summary(out, s)) is not None}
    todo = [s for s in specs if s.name not in summaries]
    if summaries:
        console.print(f"resuming: {len(summaries)} of {len(specs)} sessions finished before, {len(todo)} to run")
    jobs = jobs or default_jobs()
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
               TextColumn("eta"), TimeRemainingColumn())
    t0, finished_before = time.monotonic(), len(summaries)

    def finish(spec: SessionSpec, summary: dict) -> None:
        if summary.get("outcome") not in DONE:
            console.print(f"[red]{spec.name}[/]: {summary.get('outcome')}: {summary.get('reason', '')} "
                          f"(see {session_dir(out, spec)})")
        summaries[spec.name] = summary
        bar.advance(task)
        if not console.is_terminal:  # a log file gets a line now and then instead of the bar
            _log_progress(console, len(summaries), len(specs), len(summaries) - finished_before, t0)

    previous = signal.signal(signal.SIGTERM, _interrupt)  # a terminated study stops its sessions too
    try:
        with Progress(*columns, console=console, transient=False) as bar:
            if cluster:
                from . import cluster as dask_cluster

                with dask_cluster.connect(cluster, jobs, console) as (client, what):
                    link = dask_cluster.dashboard(client)
                    console.print(f"sessions on {what}" + (f", dashboard {link}" if link else ""))
                    task = bar.add_task(f"{label} (Dask)", total=len(specs), completed=len(summaries))
                    try:
                        dask_cluster.run_on_cluster(client, todo, lambda s: session_dir(out, s), asdict, finish,
                                                    console)
                    except KeyboardInterrupt:
                        console.print("interrupted: run the same command again to resume")
                        raise
            else:
                jobs = max(1, min(jobs, len(todo) or 1))
                task = bar.add_task(f"{label} ({jobs} at once)", total=len(specs), completed=len(summaries))
                _run_pool(todo, out, jobs, finish, console)
    finally:
        signal.signal(signal.SIGTERM, previous)
    return summaries


def _run_pool(todo: list[SessionSpec], out: Path, jobs: int, finish, console: Console) -> None:
    """The sessions on this machine's cores, one worker process each."""
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        running = {pool.submit(run_session, s, str(session_dir(out, s))): s for s in todo}
        try:
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in done:
                    spec = running.pop(fut)
                    try:
                        summary = fut.result()
                    except Exception as e:  # a session that could not even start: say which, go on
                        summary = {"outcome": "failed", "reason": f"{type(e).__name__}: {e}"}
                    finish(spec, summary)
        except KeyboardInterrupt:
            for fut in running:
                fut.cancel()
            for worker in active_children():  # each stops its session's peers, then exits
                worker.terminate()
            console.print("interrupted: run the same command again to resume")
            raise


def _log_progress(console: Console, done: int, total: int, ran: int, t0: float) -> None:
    if ran % max(1, total // 20) and done != total:
        return
    elapsed = time.monotonic() - t0
    eta = elapsed / ran * (total - done) if ran else 0.0
    console.print(f"{done}/{total} sessions, {elapsed:.0f} s, eta {eta:.0f} s")


def _serve_sessions(parent: int, reply_fd: int) -> int:
    """``python -m deploy.studies.sessions PARENT REPLY_FD``: a Dask worker's session process (deploy/studies/cluster.py).
    Reads one request a line on stdin ({"spec", "folder"}), runs that session in this main thread as a
    pool worker does, answers a line on REPLY_FD; ends at the end of stdin or on SIGTERM."""
    import sys

    global _exit_after
    from deploy.run.launcher import GRACE_SECONDS  # per group of peers, the recorder's last

    # the last resort if a session's shutdown hangs once nobody waits for it: twice the launcher's grace
    _exit_after = 4 * GRACE_SECONDS
    # only SIGTERM stops it (from its dying worker, or a worker told to stop), and once: a Ctrl-C on the
    # terminal reaches the whole process group, and the study stops its workers itself
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _interrupt)
    if not die_with_parent(parent):
        return 1
    with open(reply_fd, "w") as replies:
        try:
            for line in sys.stdin:
                request = json.loads(line)
                try:
                    run_session(SessionSpec(**request["spec"]), request["folder"])
                    reply = {"returncode": 0, "output": ""}
                except KeyboardInterrupt:
                    raise
                except Exception as e:  # noqa: BLE001 - the session could not run: say why, serve the next
                    reply = {"returncode": 1, "output": f"{type(e).__name__}: {e}"}
                if _stopping:  # its worker is gone or going: nobody reads the reply
                    return 0
                replies.write(json.dumps(reply) + "\n")
                replies.flush()
        except (KeyboardInterrupt, BrokenPipeError):
            return 0
    return 0


if __name__ == "__main__":
    import sys

    code = 1
    try:
        code = _serve_sessions(int(sys.argv[1]), int(sys.argv[2]))
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        # as a pool worker ends (multiprocessing's os._exit): the Zenoh runtime's threads of its sessions
        # can hold an ordinary exit forever (seen: a session process of a lost worker, never ending)
        os._exit(code)
