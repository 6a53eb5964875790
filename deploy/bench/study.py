"""Benchmark of a study's session throughput: the local process pool against ``--cluster local``
(a Dask LocalCluster), the same sessions in the same run (issue 19: the cluster's overhead per
session should stay under 5%).

The study is the kitting study on the demo team (deploy/demo.toml: no physics, lockstep, a few
seconds a session), so the figure is the worst case: the overhead is about constant per session (a
fresh session process on the worker, packing and unpacking the folder), and physics sessions of a
minute dilute it. Wall time on a shared machine swings by 20% from run to run, so the bench also
counts the CPU seconds every process of each way used (the Dask scheduler, nannies and workers
included). The cluster's start-up (scheduler and workers, once per study) is reported apart. A full run
measures both ways twice, in the orders pool-cluster and cluster-pool; ``--quick`` once.

    mixteam bench study [--quick]
"""
from __future__ import annotations

import io
import resource
import shutil
import tempfile
import time
from pathlib import Path
from typing import Callable

from rich.console import Console

from deploy.studies.kitting import KittingStudy, design, sessions
from deploy.team.paths import REPO
from deploy.studies.sessions import default_jobs, run_sessions

TARGET_OVERHEAD = 0.05  # the cluster's extra time per session, as a share of the pool's time per session


def run(progress: Callable[[str], None] = print, quick: bool = False) -> dict:
    from deploy.studies import cluster as dask_cluster

    participants = 3 if quick else 6
    study = KittingStudy(team=str(REPO / "deploy" / "demo.toml"), participants=participants, patterns=("B", "D"),
                         groups={"lead": 1, "follow": 1}, other=("collaborative-lead",))
    specs = sessions(study, design(study, participants, seed=5), seed=5)
    jobs = default_jobs()
    console = Console(file=io.StringIO())
    root = Path(tempfile.mkdtemp(prefix="mixteam-bench-study-"))
    # pool then cluster, and (full run) cluster then pool: the machine's drift in load falls on both
    orders = [("pool", "cluster")] if quick else [("pool", "cluster"), ("cluster", "pool")]
    times = {"pool": 0.0, "cluster": 0.0}
    cpu = {"pool": 0.0, "cluster": 0.0}
    starts: list[float] = []
    done = {"pool": 0, "cluster": 0}
    try:
        for r, order in enumerate(orders):
            for way in order:
                where = "local pool" if way == "pool" else "local Dask cluster"
                progress(f"round {r + 1}: {len(specs)} sessions on the {where} ({jobs} at once)")
                out = root / f"{way}-{r}"
                c0 = _cpu()
                if way == "pool":
                    t0 = time.perf_counter()
                    got = run_sessions(specs, out, jobs, console=console)
                    times["pool"] += time.perf_counter() - t0
                else:
                    t0 = time.perf_counter()
                    with dask_cluster.connect(dask_cluster.LOCAL, jobs, console) as (client, _):
                        starts.append(time.perf_counter() - t0)
                        got = {}
                        t1 = time.perf_counter()
                        dask_cluster.run_on_cluster(client, specs, lambda s, out=out: out / "sessions" / s.name,
                                                    _as_dict, lambda s, sm, got=got: got.__setitem__(s.name, sm),
                                                    console)
                        times["cluster"] += time.perf_counter() - t1
                cpu[way] += _cpu() - c0  # every process of it has been reaped by now
                done[way] += sum(sm.get("outcome") == "completed" for sm in got.values())
    finally:
        shutil.rmtree(root, ignore_errors=True)
    t_pool, t_dask, t_start = times["pool"], times["cluster"], sum(starts)
    n = len(specs) * len(orders)
    completed = (done["pool"], done["cluster"])
    per_session_pool = t_pool / n
    overhead = (t_dask - t_pool) / n
    return {
        "sessions": len(specs), "rounds": len(orders), "workers": jobs,
        "completed_pool": completed[0], "completed_cluster": completed[1],
        "pool_sessions_per_min": round(60 * n / t_pool, 2),
        "cluster_sessions_per_min": round(60 * n / t_dask, 2),
        "cluster_startup_s": round(t_start / len(orders), 2),
        "overhead_per_session_s": round(overhead, 3),
        "overhead_share": round(overhead / per_session_pool, 4),
        "overhead_share_with_startup": round((t_dask + t_start - t_pool) / t_pool, 4),
        "sessions_each_way": n,
        "pool_cpu_s_per_session": round(cpu["pool"] / n, 3),
        "cluster_cpu_s_per_session": round(cpu["cluster"] / n, 3),
        "cpu_overhead_share": round((cpu["cluster"] - cpu["pool"]) / cpu["pool"], 4),
        "targets": {"overhead_share": f"< {TARGET_OVERHEAD}", "cpu_overhead_share": f"< {TARGET_OVERHEAD}"},
    }


def _cpu() -> float:
    """CPU seconds of this process and of every descendant reaped so far (a session's peers are reaped
    by its launcher, the launchers by their pool or Dask worker, those by this process or its nannies):
    less at the mercy of other users of the machine than wall time."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _as_dict(spec) -> dict:
    from dataclasses import asdict

    return asdict(spec)
