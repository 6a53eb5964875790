"""Seeded random instances of the fetch/build class (001 eqs. 3-13 / 003 eqs. 1-12) scaled up:
kits of a fetch then a build, fetch stations as unary resources, a fetch-to-build window, some
build-before-fetch precedences with lags, heterogeneous members (robots fetch only)."""
from __future__ import annotations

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


__all__ = ["fetchbuild_instance", "Deadline"]
