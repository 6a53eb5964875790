"""What the simulated participant remembers of its team, for the SAGAT probe (001 section 3.1.3).

Facts are (what, subtask, member): ``start`` and ``finish`` (someone was seen starting or finishing a
subtask) and ``plan`` (a subtask is some member's: from a schedule on the display, or from an allocation
the participant made). Each fact has the times it was presented; what the participant decided or did itself
it knows. Everything else fades as ACT-R's base-level activation (Anderson & Lebiere 1998):

    B = ln( sum_j (now - t_j) ** -d )          P(recall) = 1 / (1 + exp(-(B - tau) / s))

with d the decay, tau the retrieval threshold and s the noise: a fact seen often and lately is recalled,
one seen once long ago mostly not. Of several plans for one subtask (a reschedule moved it) the most
active one is recalled, each with logistic noise of scale s (ACT-R's retrieval of the most active chunk).
The SAGAT answers (``answers``) follow from what is recalled. Pure: the caller passes the RNG.
"""
from __future__ import annotations

import math
import random
from collections.abc import Iterable, Sequence

Fact = tuple[str, str, str]  # ("start" | "finish" | "plan", subtask, member)
MIN_AGE = 1.0  # s: a presentation is at least this old (B stays finite at the moment it happens)


class Memory:
    def __init__(self, decay: float, threshold: float, noise: float) -> None:
        self.decay, self.threshold, self.noise = decay, threshold, noise
        self.seen: dict[Fact, list[float]] = {}
        self.known: set[Fact] = set()  # decided or done by the participant itself
        self.at: dict[Fact, float] = {}  # when the fact was true: a start's or finish's time
        self.window: dict[str, tuple[float, float]] = {}  # subtask -> the last displayed (start, finish)

    # --- learning --------------------------------------------------------------------------------
    def present(self, fact: Fact, t: float, when: float | None = None) -> None:
        self.seen.setdefault(fact, []).append(t)
        if when is not None:
            self.at[fact] = when

    def know(self, fact: Fact, when: float | None = None) -> None:
        self.known.add(fact)
        if when is not None:
            self.at[fact] = when

    # --- recalling -------------------------------------------------------------------------------
    def activation(self, fact: Fact, now: float) -> float:
        times = [t for t in self.seen.get(fact, ()) if t <= now]
        if not times:
            return -math.inf
        return math.log(sum(max(MIN_AGE, now - t) ** -self.decay for t in times))

    def p_recall(self, fact: Fact, now: float) -> float:
        if fact in self.known:
            return 1.0
        b = self.activation(fact, now)
        if b == -math.inf:
            return 0.0
        z = (b - self.threshold) / self.noise
        return 1.0 / (1.0 + math.exp(-z)) if z > -700 else 0.0

    def recalled(self, kind: str, now: float, rng: random.Random) -> list[Fact]:
        """The facts of ``kind`` recalled now (each drawn once, in a fixed order)."""
        facts = sorted({f for f in [*self.seen, *self.known] if f[0] == kind})
        return [f for f in facts if f in self.known or rng.random() < self.p_recall(f, now)]

    def recalled_plan(self, now: float, rng: random.Random, exclude: dict[str, set[str]] | None = None) -> dict[str, str]:
        """subtask -> member: a subtask's plan the participant made itself, else the most active of the
        displayed ones above the threshold (logistic noise of scale s on each); ``exclude``: members the
        participant knows a subtask is not given to."""
        out: dict[str, str] = {}
        for f in sorted(self.known):
            if f[0] == "plan":
                out[f[1]] = f[2]
        by: dict[str, list[Fact]] = {}
        for f in sorted(self.seen):
            if f[0] == "plan" and f[1] not in out and f[2] not in (exclude or {}).get(f[1], ()):
                by.setdefault(f[1], []).append(f)
        for sid, facts in by.items():
            best, best_a = None, -math.inf
            for f in facts:
                a = self.activation(f, now)
                u = min(max(rng.random(), 1e-12), 1 - 1e-12)
                a += self.noise * math.log(u / (1 - u))  # logistic noise of scale s
                if a > best_a:
                    best, best_a = f, a
            if best is not None and best_a > self.threshold:
                out[sid] = best[2]
        return out


def answers(memory: Memory, now: float, members: Sequence[str], me: str, robot: str, rng: random.Random,
            not_mine: Iterable[str] = ()) -> dict[int, dict[str, set[str]]]:
    """The participant's answers to SAGAT questions 1, 5, 9, 13 and 17 (001 Table 1) from what it recalls.

    1: per member, its latest recalled start it does not recall finished (nor a later start of it);
    5: the last of what 9 holds (by recalled finish, else by the start that followed it);
    9: recalled finishes, and every recalled start followed by a later recalled start of the same member;
    13: the recalled plan's subtasks not recalled started; 17: the same without the robot, its subtasks
    shared out in turn among the others (a guess: the robot's schedule of the rest is not shown)."""
    starts = memory.recalled("start", now, rng)
    finishes = memory.recalled("finish", now, rng)
    plan = memory.recalled_plan(now, rng, exclude={s: {me} for s in not_mine})
    t: dict[int, dict[str, set[str]]] = {q: {m: set() for m in members} for q in (1, 5, 9, 13, 17)}
    started = {f[1] for f in starts}
    for m in members:
        mine = sorted(((memory.at.get(f, -math.inf), f[1]) for f in starts if f[2] == m))
        done: dict[str, float] = {f[1]: memory.at.get(f, -math.inf) for f in finishes if f[2] == m}
        for (t0, sid), (t1, _) in zip(mine, mine[1:]):  # started before its next start: done by then
            done.setdefault(sid, t1)
        t[9][m] = set(done)
        if done:
            t[5][m].add(max(done, key=lambda s: (done[s], s)))
        running = [sid for _, sid in mine if sid not in done]
        if running:
            t[1][m].add(running[-1])
    for sid, m in plan.items():
        if sid not in started and m in t[13]:
            t[13][m].add(sid)
    others = [m for m in members if m != robot] or list(members)
    k = 0
    for sid, m in sorted(plan.items()):
        if sid in started:
            continue
        if m == robot:
            m = others[k % len(others)]
            k += 1
        if m in t[17]:
            t[17][m].add(sid)
    return t


__all__ = ["Memory", "answers", "Fact", "MIN_AGE"]
