"""Seeded random instances of the problem class (001 eqs. 3-13 / 003 eqs. 1-12), from two generators
of different structure:

``fetchbuild_instance``: the fetch/build class scaled up: kits of a fetch then a build, fetch stations
as unary resources, a fetch-to-build window, some build-before-fetch precedences with lags,
heterogeneous members (robots fetch only; speeds within 0.8-1.25).

``contrast_instance``: long chains of subtasks (5-15 each) with minimum lags, a few stations shared by
many subtasks, members that differ a lot in speed (0.5-2.5) and in what they can do, windows along the
chains, and deadlines on the chains' last subtasks, some tight and some loose. The windows and
deadlines are set from a schedule the generator builds itself (a serial list schedule), so every
instance has a schedule: tight ones 10-30% beyond that schedule's times, loose ones 50-100%
beyond them.
"""
from __future__ import annotations

import math
import random

from .model import Deadline, Duration, Precedence, Problem, Subtask, Window


def fetchbuild_instance(members: int, subtasks: int, seed: int = 0, stations: int | None = None,
                        window_factor: float = 3.0, link_prob: float = 0.15) -> Problem:
    rng = random.Random(seed)
    kits = max(1, subtasks // 2)
    nrob = max(1, members // 3)
    names = [f"robot{k + 1}" for k in range(nrob)] + [f"human{k + 1}" for k in range(members - nrob)]
    speed = {a: rng.uniform(0.8, 1.25) for a in names}
    S = stations or max(2, members // 3)
    subs, prec, wins = [], [], []
    for k in range(kits):
        f_base = rng.randint(40, 90)
        b_base = rng.randint(100, 240)
        fd, bd = {}, {}
        for a in names:
            if a.startswith("robot"):
                c = round(f_base * 1.6 * speed[a])
                fd[a] = Duration(c, c, c)
            else:
                c = round(f_base * speed[a])
                fd[a] = Duration(round(0.75 * c), c, c)
                c = round(b_base * speed[a] * rng.uniform(0.9, 1.1))
                bd[a] = Duration(round(0.75 * c), c, c)
        subs.append(Subtask(f"f{k}", fd, f"station{rng.randrange(S) + 1}", "fetch"))
        subs.append(Subtask(f"b{k}", bd, None, "build"))
        prec.append(Precedence(f"f{k}", f"b{k}", 0.0))
        D = round(window_factor * (f_base * 1.6 * 1.25 + b_base * 1.25 * 1.1))
        wins.append(Window(f"f{k}", f"b{k}", float(D)))
    for k in range(1, kits):
        if rng.random() < link_prob:
            j = rng.randrange(k)
            prec.append(Precedence(f"b{j}", f"f{k}", float(rng.choice([0, 0, 5, 10, 20]))))
    return Problem(members=names, subtasks=subs, precedence=prec, windows=wins,
                   deadlines=[], name=f"fb_{members}x{2 * kits}_s{seed}")


def contrast_instance(members: int, subtasks: int, seed: int = 0, stations: int | None = None,
                      station_share: float = 0.4, tight_share: float = 0.5) -> Problem:
    rng = random.Random(10_000 + seed)
    names = [f"m{k + 1}" for k in range(members)]
    speed = {a: 0.5 * 5.0 ** rng.random() for a in names}  # log-uniform in [0.5, 2.5]
    S = stations or max(1, members // 4)
    # chains of 5-15 subtasks
    chains: list[list[int]] = []
    i = 0
    while i < subtasks:
        k = min(subtasks - i, rng.randint(5, 15))
        chains.append(list(range(i, i + k)))
        i += k
    base = [rng.randint(10, 60) for _ in range(subtasks)]
    cap: list[list[str]] = []
    for _ in range(subtasks):
        who = [a for a in names if rng.random() < 0.6] or [rng.choice(names)]
        cap.append(who)
    dur = [{a: max(1, round(base[j] * speed[a] * rng.uniform(0.8, 1.25))) for a in cap[j]} for j in range(subtasks)]
    res = [f"station{rng.randrange(S) + 1}" if rng.random() < station_share else None for _ in range(subtasks)]
    lags: dict[int, int] = {}
    for ch in chains:
        for j in ch[1:]:
            lags[j] = rng.choice([0, 0, 0, 2, 5, 10, 20])
    # a schedule of our own: the chains' next subtasks, one at a time, each on the member where it ends first
    free = {a: 0.0 for a in names}
    rfree: dict[str, float] = {}
    start, finish = [0.0] * subtasks, [0.0] * subtasks
    nxt = [0] * len(chains)
    ready = [0.0] * len(chains)
    for _ in range(subtasks):
        best = None
        for c, ch in enumerate(chains):
            if nxt[c] >= len(ch):
                continue
            j = ch[nxt[c]]
            for a in cap[j]:
                st = max(ready[c], free[a], rfree.get(res[j], 0.0) if res[j] else 0.0)
                key = (st + dur[j][a], st, j, a)
                if best is None or key < best[0]:
                    best = (key, c, j, a, st)
        _key, c, j, a, st = best
        start[j], finish[j] = st, st + dur[j][a]
        free[a] = finish[j]
        if res[j]:
            rfree[res[j]] = finish[j]
        nxt[c] += 1
        if nxt[c] < len(chains[c]):
            ready[c] = finish[j] + lags[chains[c][nxt[c]]]
    subs = [Subtask(f"t{j}", {a: Duration(d, d, d) for a, d in dur[j].items()}, res[j], None) for j in range(subtasks)]
    prec, wins, dls = [], [], []
    for ch in chains:
        for u, v in zip(ch, ch[1:]):
            prec.append(Precedence(f"t{u}", f"t{v}", float(lags[v])))
            if rng.random() < 0.2:
                wins.append(Window(f"t{u}", f"t{v}", float(round((finish[v] - start[u]) * rng.uniform(2.0, 4.0)))))
        last = ch[-1]
        f = finish[last]
        factor = rng.uniform(1.1, 1.3) if rng.random() < tight_share else rng.uniform(1.5, 2.0)
        dls.append(Deadline(f"t{last}", float(math.ceil(f * factor))))
    return Problem(members=names, subtasks=subs, precedence=prec, windows=wins, deadlines=dls,
                   name=f"contrast_{members}x{subtasks}_s{seed}")


__all__ = ["fetchbuild_instance", "contrast_instance", "Deadline"]
