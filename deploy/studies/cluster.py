"""A study's sessions on a Dask cluster (``mixteam study FILE --cluster ADDRESS``).

Each session is one Dask task. The task hands the session to the worker's session process (a child
of the worker, ``python -m deploy.studies.sessions``, kept from one session to the next), which runs it in a
folder of the worker's own, with all of the session's peers on the worker's host on loopback, exactly
as a worker of the local pool runs it (``sessions.run_session``, in a main thread that can take
SIGTERM). The session process asks Linux for SIGTERM when its worker dies (PR_SET_PDEATHSIG), so a
worker killed with SIGKILL takes its session's peers down with it instead of leaving them waiting
for ticks. The task sends back the session's folder as one gzip'd tar
(summary.json, session.sqlite, the logs), which the study unpacks into ``DIR/sessions/<name>/``.

A try fails when its worker is lost (Dask's KilledWorker), the task raises, or the child ends without
a summary; the session is then submitted again, up to ``TRIES`` tries in all, after which it is
reported failed with its log (``DIR/sessions/<name>/cluster.log``) and the study goes on. A session
that ran to its end with an outcome other than "completed" is a result, as with the local pool, and
is not retried. ``--cluster local`` starts a LocalCluster here, one worker process per core (or
``--jobs``), one thread each, whose scheduler gives a task up on the first death of its worker
(``allowed-failures`` 0), so that the study counts every lost try itself; a scheduler of your own
keeps its setting (Dask's default: 3 lost workers before it gives a task up, each submission)."""
from __future__ import annotations

import contextlib
import io
import json
import logging
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import threading
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rich.console import Console

from deploy.team.paths import REPO, data_path

LOCAL = "local"
# the local cluster: count every lost try here (see above); and keep Dask's own upkeep off the cores
# the sessions use (its statistical profiler samples every 10 ms, its event-loop and system monitors
# tick every 20 and 500 ms; an idle cluster of 2 workers took 0.07 of a core, 0.017 with these)
LOCAL_CONFIG = {
    "distributed.scheduler.allowed-failures": 0,
    "distributed.scheduler.work-stealing": False,  # one session a worker: nothing to steal
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "500ms",
    "distributed.admin.system-monitor.interval": "2s",
}
TRIES = 3  # tries of one session before it is reported failed


# --- on the worker --------------------------------------------------------------------------------
def session_task(spec: dict) -> dict:
    """Run one session on this worker; returns its packed folder (or why it could not run)."""
    folder = Path(tempfile.mkdtemp(prefix=f"mixteam-{spec['name']}-", dir=_scratch_dir()))
    run = folder / "session"
    try:
        with _server_lock:
            reply = _server().run(spec, run)
        return {**reply, "packed": pack(run) if run.exists() else b"", "host": os.uname().nodename}
    finally:
        shutil.rmtree(folder, ignore_errors=True)


class SessionProcess:
    """The worker's session process (``python -m deploy.studies.sessions WORKER REPLY_FD``), kept from one session
    to the next as a pool worker is, so that a session does not pay for a fresh interpreter and its
    imports. It is started from a thread of its own that lives as long as the process (the parent-death
    signal follows the thread that started a process, and Dask's threads are not ours)."""

    def __init__(self) -> None:
        self.log = Path(_scratch_dir() or tempfile.gettempdir()) / f"mixteam-sessions-{os.getpid()}.log"
        started = threading.Event()

        def spawn() -> None:
            r, w = os.pipe()
            with open(self.log, "ab") as log:
                self.proc = subprocess.Popen([sys.executable, "-m", "deploy.studies.sessions", str(os.getpid()), str(w)],
                                             stdin=subprocess.PIPE, stdout=log, stderr=subprocess.STDOUT,
                                             pass_fds=(w,), cwd=REPO)
            os.close(w)
            self.replies = os.fdopen(r, "r")
            started.set()
            self.proc.wait()

        threading.Thread(target=spawn, name="mixteam-session-process", daemon=True).start()
        started.wait()

    def alive(self) -> bool:
        return self.proc.poll() is None

    def run(self, spec: dict, folder: Path) -> dict:
        try:
            self.proc.stdin.write((json.dumps({"spec": spec, "folder": str(folder)}) + "\n").encode())
            self.proc.stdin.flush()
            line = self.replies.readline()
        except (BrokenPipeError, OSError):
            line = ""
        if not line:  # it died during the session
            self.proc.wait()
            tail = self.log.read_text(errors="replace").strip().splitlines()[-20:] if self.log.exists() else []
            return {"returncode": self.proc.returncode, "output": "\n".join(tail)}
        return json.loads(line)


_server_lock = threading.Lock()
_session_process: SessionProcess | None = None


def _server() -> SessionProcess:
    global _session_process
    if _session_process is None or not _session_process.alive():
        _session_process = SessionProcess()
    return _session_process


def stop_session_process() -> None:
    """At the worker's close: end its session process (at once, or, mid-session, after the session's
    own shutdown), and reap it."""
    sp = _session_process
    if sp is None or not sp.alive():
        return
    with contextlib.suppress(OSError):
        sp.proc.stdin.close()  # the end of its requests
    if _server_lock.locked():
        sp.proc.terminate()  # a session is running: it stops its peers first
    try:
        sp.proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        sp.proc.kill()
        sp.proc.wait()


try:
    from distributed import WorkerPlugin
except ImportError:  # mixteam without Dask: --cluster says what to install
    WorkerPlugin = object


class SessionProcessPlugin(WorkerPlugin):
    """Registered with the workers so that a worker that closes takes its session process with it."""

    name = "mixteam-session-process"

    def teardown(self, worker) -> None:
        stop_session_process()


def _scratch_dir() -> str | None:
    """The worker's own local directory (Dask purges those of dead workers), else the system's temp."""
    try:
        from distributed import get_worker

        return get_worker().local_directory
    except (ImportError, ValueError):
        return None


def pack(folder: Path) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz", compresslevel=1) as tar:
        for path in sorted(folder.rglob("*")):
            tar.add(path, arcname=str(path.relative_to(folder)), recursive=False)
    return buf.getvalue()


def unpack(packed: bytes, folder: Path) -> None:
    if folder.exists():
        shutil.rmtree(folder)  # an unfinished earlier try of this very session
    folder.mkdir(parents=True)
    with tarfile.open(fileobj=io.BytesIO(packed), mode="r:gz") as tar:
        tar.extractall(folder, filter="data")  # refuses absolute paths, links out of the folder


# --- on the client --------------------------------------------------------------------------------
@contextlib.contextmanager
def connect(address: str, jobs: int, console: Console) -> Iterator[tuple[object, str]]:
    """A Dask client of the scheduler at ``address`` (``local``: a LocalCluster started here), and a
    line that says what it is."""
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError as e:
        raise ValueError(f"--cluster needs Dask's distributed ({e}): pip install distributed") from None
    if address == LOCAL:
        n = jobs
        with dask.config.set(LOCAL_CONFIG):
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, memory_limit=0,
                                   dashboard_address=":0", silence_logs=logging.CRITICAL)
        try:
            with Client(cluster) as client:
                client.register_plugin(SessionProcessPlugin())
                yield client, f"a local Dask cluster of {n} workers ({cluster.scheduler_address})"
        finally:
            cluster.close()
        return
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as e:
        raise ValueError(f"cannot reach the Dask scheduler at {address!r} ({e}): start one with "
                         f"`dask scheduler`, and workers with `dask worker {address} --nthreads 1`") from None
    with client:
        workers = client.nthreads()  # address -> threads, every worker
        if not workers:
            console.print(f"[yellow]the scheduler at {address} has no workers yet: sessions wait for one[/]")
        many = [a for a, n in workers.items() if n > 1]
        if many:
            console.print(f"[yellow]{len(many)} workers run several threads (e.g. {many[0]}), so several sessions "
                          f"at once each: start workers with --nthreads 1[/]")
        client.register_plugin(SessionProcessPlugin())
        yield client, f"the Dask cluster at {address} ({len(workers)} workers)"


def dashboard(client) -> str | None:
    """The dashboard's address, when the scheduler has one (it needs bokeh)."""
    try:
        if "dashboard" not in client.scheduler_info().get("services", {}):
            return None
        return client.dashboard_link
    except Exception:  # noqa: BLE001 - only a hint for the user
        return None


def portable_team_file(path: str) -> str:
    """A team file as a worker finds it: one in the repository by its path from the root, so a worker's
    own checkout serves it; any other as an absolute path (to be the same on every host)."""
    team = data_path(path).resolve()
    try:
        return str(team.relative_to(REPO))
    except ValueError:
        return str(team)


def run_on_cluster(client, todo: list[Any], folder_of: Callable[[Any], Path], as_dict: Callable[[Any], dict],
                   finish: Callable[[Any, dict], None], console: Console) -> dict[str, int]:
    """Run every session of ``todo`` (SessionSpecs: ``as_dict`` gives what a worker gets, ``folder_of``
    its folder under DIR/sessions) on the cluster, calling ``finish(spec, summary)`` once for each;
    returns the tries each session took."""
    from distributed import as_completed

    tries: dict[str, int] = {}
    futures = {}

    def submit(spec) -> None:
        tries[spec.name] = tries.get(spec.name, 0) + 1
        key = f"{spec.name}-try{tries[spec.name]}-{uuid.uuid4().hex[:8]}"
        raw = as_dict(spec)
        fut = client.submit(session_task, {**raw, "team_file": portable_team_file(raw["team_file"])}, key=key,
                            pure=False, retries=0)
        futures[fut] = spec
        pending.add(fut)

    pending = as_completed()
    try:
        for spec in todo:
            submit(spec)
        for fut in pending:
            spec = futures.pop(fut, None)
            if spec is None:
                continue  # a try collected before, yielded again
            summary, why = _collect(fut, folder_of(spec))
            # let the result go: a collected session's data left on a worker that then dies would be computed
            # again (the whole session run once more) for as long as this client held the future
            fut.release()
            if summary is None:  # this try was lost
                if tries[spec.name] < TRIES:
                    console.print(f"[yellow]{spec.name}[/]: {why}; submitted again (try {tries[spec.name] + 1} "
                                  f"of {TRIES})")
                    submit(spec)
                    continue
                log = folder_of(spec) / "cluster.log"
                log.parent.mkdir(parents=True, exist_ok=True)
                with open(log, "a") as f:
                    f.write(f"try {tries[spec.name]}: {why}\n")
                summary = {"outcome": "failed", "reason": f"{TRIES} tries failed, the last: {why}", "log": str(log)}
            finish(spec, summary)
    except BaseException:
        for fut in list(futures):
            fut.cancel()  # a running session of a remote worker still runs to its end there
        raise
    return tries


def _collect(fut, folder: Path) -> tuple[dict | None, str]:
    """The summary of a finished try (unpacked into DIR/sessions/<name>/), or None and why it was lost."""
    from distributed import KilledWorker

    try:
        result = fut.result()
    except KilledWorker as e:
        return None, f"its worker was lost ({e.last_worker.address if e.last_worker else 'unknown'})"
    except Exception as e:  # noqa: BLE001 - the task raised on the worker: say so, try again
        return None, f"the task failed on the worker: {type(e).__name__}: {e}"
    packed = result.get("packed") or b""
    if packed:
        unpack(packed, folder)
    summary_file = folder / "summary.json"
    if not summary_file.exists():
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "cluster.log").write_text(result.get("output", ""))
        tail = result.get("output", "").strip().splitlines()[-3:]
        return None, f"the session ended without a summary (exit code {result.get('returncode')}): {' | '.join(tail)}"
    summary = json.loads(summary_file.read_text())
    if summary.get("outcome") != "completed" and summary.get("reason") == "interrupted by the user":
        return None, f"the session was stopped on {result.get('host')}"  # its worker was told to stop
    return summary, ""

