"""A parallel portfolio of the tabu search (critical_tabu.py): `workers` copies run from the
same schedule with different random seeds, each in its own process (forked, so nothing is sent
but the result), and the best schedule wins. CP-SAT's workers are a portfolio of the same kind;
the benchmark gives both the same number of cores. A fork copies only the calling thread, so the
peers, which run Zenoh threads, keep the default of one worker."""
from __future__ import annotations

import multiprocessing as mp
import random
import time

from .graph import EPS
from .critical_tabu import critical_tabu, warm_up
from .improve import Solution, make_solution
from .model import Compiled


def portfolio_tabu(cp: Compiled, sol: Solution, deadline: float, lower_bound: float, rng: random.Random,
                   workers: int = 1, max_iters: int | None = None, info: dict | None = None) -> Solution:
    """critical_tabu in `workers` processes (this one included) until `deadline` (or ``max_iters``
    iterations each); the best result. One worker, or no fork on this platform: critical_tabu here
    alone. ``info`` gets this process's iterations and seconds."""
    if workers <= 1 or "fork" not in mp.get_all_start_methods():
        return critical_tabu(cp, sol, deadline, lower_bound=lower_bound, rng=rng, max_iters=max_iters, info=info)
    # the compiled kernels loaded here first: the forked workers inherit them instead of each loading them
    # (which would eat into their time)
    deadline += warm_up()
    ctx = mp.get_context("fork")
    others = []
    for _ in range(workers - 1):
        recv, send = ctx.Pipe(duplex=False)
        # the others stop a little earlier, so that their result waits in the pipe at the deadline
        proc = ctx.Process(target=_worker, args=(cp, sol, deadline - 0.02, lower_bound, rng.getrandbits(32),
                                                 send, max_iters), daemon=True)
        proc.start()
        send.close()
        others.append((proc, recv))
    best = critical_tabu(cp, sol, deadline, lower_bound=lower_bound, rng=rng, max_iters=max_iters, info=info)
    for proc, recv in others:
        try:
            # a result not there by the deadline is dropped: the time limit holds
            if recv.poll(max(0.0, deadline - time.perf_counter()) + 0.005):
                obj, assign, seqs = recv.recv()
                if obj < best.obj - EPS:
                    found = make_solution(cp, assign, seqs)  # checked here, not trusted
                    if found is not None and found.obj < best.obj - EPS:
                        best = found
        except (EOFError, OSError):
            pass  # a worker that died leaves the others' result
        finally:
            recv.close()
            proc.join(0.005)
            if proc.is_alive():
                proc.terminate()
                proc.join(1.0)
    return best


def _worker(cp, sol, deadline, lower_bound, seed, send, max_iters=None) -> None:
    found = critical_tabu(cp, sol, deadline, lower_bound=lower_bound, rng=random.Random(seed), max_iters=max_iters)
    send.send((found.obj, found.assign, found.seqs))
    send.close()
