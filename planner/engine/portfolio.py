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
from .critical_tabu import critical_tabu
from .improve import Solution, make_solution
from .model import Compiled


def portfolio_tabu(cp: Compiled, sol: Solution, deadline: float, lower_bound: float, rng: random.Random,
                   workers: int = 1) -> Solution:
    """critical_tabu in `workers` processes (this one included) until `deadline`; the best result.
    One worker, or no fork on this platform: critical_tabu here alone."""
    if workers <= 1 or "fork" not in mp.get_all_start_methods():
        return critical_tabu(cp, sol, deadline, lower_bound=lower_bound, rng=rng)
    ctx = mp.get_context("fork")
    others = []
    for _ in range(workers - 1):
        recv, send = ctx.Pipe(duplex=False)
        # the others stop a little earlier, so that their result waits in the pipe at the deadline
        proc = ctx.Process(target=_worker, args=(cp, sol, deadline - 0.02, lower_bound, rng.getrandbits(32),
                                                 send), daemon=True)
        proc.start()
        send.close()
        others.append((proc, recv))
    best = critical_tabu(cp, sol, deadline, lower_bound=lower_bound, rng=rng)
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


def _worker(cp, sol, deadline, lower_bound, seed, send) -> None:
    found = critical_tabu(cp, sol, deadline, lower_bound=lower_bound, rng=random.Random(seed))
    send.send((found.obj, found.assign, found.seqs))
    send.close()
