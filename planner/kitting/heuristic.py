"""The kitting scheduler's heuristic (the upper bound and warm start of 000 eqs. 15-23): serial list
schedules under many priority rules, a search in priority space, then local search on the member
sequences."""
from __future__ import annotations

import random
from typing import Sequence

from .instance import EPS, Instance


def _list_schedule(inst: Instance, priority: Sequence[float], earliest_first: bool) -> list[list[int]]:
    """Serial schedule generation. ``earliest_first``: pick the eligible node that can start first (ties by
    priority); otherwise pick the highest-priority eligible node."""
    n, d, mem = inst.n, inst.d, inst.member
    missing = [len(p) for p in inst.preds]
    ready_at = [0.0] * n
    free = [0.0, 0.0]
    started = [False, False]
    eligible = {i for i in range(n) if missing[i] == 0}
    seqs: list[list[int]] = [[], []]
    vset, z0set = set(inst.V), set(inst.Z0)
    while eligible:
        cand = eligible
        if vset and not started[1]:  # eqs. 21-22: a V node first on the robot, the zero-time Z0 ones before it
            cand = {i for i in eligible if mem[i] == 0 or i in vset or i in z0set}
        if earliest_first:
            i = min(cand, key=lambda k: (max(ready_at[k], free[mem[k]]), -priority[k], k))
        else:
            i = max(cand, key=lambda k: (priority[k], -k))
        m = mem[i]
        s = max(ready_at[i], free[m])
        free[m] = s + d[i]
        started[m] = started[m] or i not in z0set
        seqs[m].append(i)
        eligible.discard(i)
        for j in inst.succs[i]:
            ready_at[j] = max(ready_at[j], s + d[i])
            missing[j] -= 1
            if missing[j] == 0:
                eligible.add(j)
    return seqs


def _local_search(inst: Instance, seqs: list[list[int]], value: float, passes: int) -> tuple[float, list[list[int]]]:
    """First-improvement adjacent swaps and one-step insertions within each member's sequence."""
    best = value
    for _ in range(passes):
        improved = False
        for m in (0, 1):
            seq = seqs[m]
            for k in range(len(seq) - 1):
                a, b = seq[k], seq[k + 1]
                if inst.comparable(a, b):
                    continue
                seq[k], seq[k + 1] = b, a
                ev = inst.evaluate(seqs)
                if ev is not None and ev[0] < best - EPS:
                    best = ev[0]
                    improved = True
                else:
                    seq[k], seq[k + 1] = a, b
        if not improved:
            break
    return best, seqs


def heuristic(inst: Instance, previous: Sequence[Sequence[int]] | None, *, restarts: int, perturbation_iters: int,
              local_search_passes: int, seed: int) -> tuple[float, list[list[int]] | None]:
    """Best of many list schedules, then local search. Priorities are weighted sums of node features: the
    critical-path tail, the work of the bottleneck member (the one with more load) that the node unlocks, the
    other member's work it unlocks, and an early head; a few fixed weightings, then seeded random ones. Stops
    as soon as a schedule meets the lower bound."""
    n, d = inst.n, inst.d
    load = [sum(d[i] for i in range(n) if inst.member[i] == m) for m in (0, 1)]
    bott = 0 if load[0] > load[1] else 1
    feats = []
    for i in range(n):
        desc_b = desc_o = 0.0
        for j in range(n):
            if (inst.desc[i] >> j) & 1:
                if inst.member[j] == bott:
                    desc_b += d[j]
                else:
                    desc_o += d[j]
        feats.append((inst.tail[i] + d[i], desc_b, desc_o, -inst.head[i]))
    weights: list[tuple[float, ...]] = [(1, 0, 0, 0), (0, 1, 0, 0), (1, 1, 0, 0), (0.1, 1, 0, 0), (1, 0.5, 0, 0.2)]
    rng = random.Random(seed)
    weights += [tuple(rng.random() for _ in range(4)) for _ in range(restarts)]
    best_val, best_seqs = float("inf"), None
    best_prio: list[float] | None = None

    def consider(seqs, prio=None) -> bool:
        nonlocal best_val, best_seqs, best_prio
        ev = inst.evaluate(seqs)
        if ev is not None and ev[0] < best_val - EPS:
            best_val, best_seqs = ev[0], [list(x) for x in seqs]
            if prio is not None:
                best_prio = list(prio)
        return best_val <= inst.lb + EPS

    if previous is not None:
        rank = {i: r for seq in previous for r, i in enumerate(seq)}
        if consider(_list_schedule(inst, [-rank.get(i, 1e9) for i in range(n)], earliest_first=False)):
            return best_val, best_seqs
    for w in weights:
        prio = [w[0] * f[0] + w[1] * f[1] + w[2] * f[2] + w[3] * f[3] for f in feats]
        if consider(_list_schedule(inst, prio, earliest_first=True), prio):
            return best_val, best_seqs
        if consider(_list_schedule(inst, prio, earliest_first=False)):
            return best_val, best_seqs
    # search in priority space around the best earliest-first priorities: a change of one priority moves
    # nodes of both members at once, which single-sequence swaps cannot do
    if best_prio is not None:
        sigma = 0.6 * (sum(d) / max(n, 1))
        cur = best_prio
        cur_val = inst.evaluate(_list_schedule(inst, cur, earliest_first=True))[0]
        for _ in range(perturbation_iters):
            cand = [x + rng.gauss(0.0, sigma) for x in cur]
            seqs = _list_schedule(inst, cand, earliest_first=True)
            ev = inst.evaluate(seqs)
            if ev is not None and ev[0] <= cur_val + EPS:
                if ev[0] < cur_val - EPS or rng.random() < 0.5:  # accept sideways moves half the time
                    cur = cand
                cur_val = min(cur_val, ev[0])
                if consider(seqs):
                    return best_val, best_seqs
    if best_seqs is not None:
        best_val, best_seqs = _local_search(inst, best_seqs, best_val, local_search_passes)
    return best_val, best_seqs
