"""How the simulated participant allocates work and how long that takes (003 III.A, IV.F-G).

The participant makes the decisions its authority mode asks of it, and no others:

- manual: a member for every subtask. By ``weigh``: each subtask in turn, every capable member weighed
  (its running load plus its time for the subtask), or, by chance ``couple``, a kit's build given without
  weighing to whoever it had fetch the kit; by ``rotate``: each subtask to the next capable member in turn,
  nothing weighed. It first reads the whole table of expected times (``weigh``);
- semi-autonomous: its own subtasks only. It reads its own column, goes through the subtasks it can do
  (its preferred kind first) and takes each until it has its share of the work, then decides it has enough;
- autonomous: nothing (a preference setting asks only which kind it prefers: one decision of two options).

Each decision takes: the keystroke-level model's mental preparation M (Card, Moran & Newell 1980), the
Hick-Hyman choice time b log2(n + 1) in its n options (Hick 1952, Hyman 1953), the time to weigh each
option it weighs, and the time to write the answer down; reading the problem takes a time per table cell.
Every operation's time is drawn lognormal around the persona's mean (``decision_cv``). The decision time
is the sum: manual > semi > autonomous is what comes out of the counts, not a parameter. Pure functions:
the caller passes the RNGs (one for the choices, one for the times, so that timing a persona differently
changes no allocation).
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, field

from .persona import FetchBuildPersona


@dataclass(frozen=True)
class Decision:
    """One decision: mental preparation or not, the options chosen among, those weighed, written or not."""

    prepare: bool
    options: int
    weighed: int
    written: bool


@dataclass
class Deciding:
    """The operations one answer to an ``AllocationRequest`` took."""

    cells_read: int = 0
    decisions: list[Decision] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        d = self.decisions
        return {"cells_read": self.cells_read, "decisions": sum(x.prepare for x in d),
                "options_weighed": sum(x.weighed for x in d), "written": sum(x.written for x in d)}


def _draw(mean: float, cv: float, rng: random.Random) -> float:
    """One operation's time: lognormal with that mean and coefficient of variation."""
    if mean <= 0:
        return 0.0
    if cv <= 0:
        return mean
    s2 = math.log(1 + cv * cv)
    return float(math.exp(rng.gauss(math.log(mean) - s2 / 2, math.sqrt(s2))))


def decision_seconds(ops: Deciding, p: FetchBuildPersona, rng: random.Random) -> float:
    """The time the operations take: reading, then each decision's M + b log2(n + 1) + weighing + writing."""
    t = sum(_draw(p.read_s, p.decision_cv, rng) for _ in range(ops.cells_read))
    for d in ops.decisions:
        if d.prepare:
            t += _draw(p.prepare_s, p.decision_cv, rng)
        if d.options > 0:
            t += _draw(p.choice_bit_s * math.log2(d.options + 1), p.decision_cv, rng)
        t += sum(_draw(p.weigh_s, p.decision_cv, rng) for _ in range(d.weighed))
        if d.written:
            t += _draw(p.write_s, p.decision_cv, rng)
    return t


Item = tuple[str, str, dict[str, float]]  # subtask, kind, member -> expected seconds


def preference(p: FetchBuildPersona) -> Deciding:
    """Saying whether it prefers to fetch or to build: one decision of two options."""
    return Deciding(0, [Decision(True, 2, 0, False)])


def semi(items: list[Item], me: str, p: FetchBuildPersona, rng: random.Random,
         calm: float = 1.0) -> tuple[dict[str, str], Deciding]:
    """Its own subtasks until it has ``semi_share`` of the team's work (each at the fastest member's time)."""
    ops = Deciding()
    total = sum(min(durs.values()) for _, _, durs in items)
    target = p.semi_share * total * (1 + 0.2 * rng.uniform(-1, 1))
    mine = [it for it in items if me in it[2]]
    ops.cells_read = len(mine)
    rng.shuffle(mine)
    mine.sort(key=lambda it: (it[1] != p.prefers) + rng.random() * p.allocation_noise * calm)
    picks, load = {}, 0.0
    for sid, _, durs in mine:
        if load >= target:
            break
        picks[sid] = me
        load += durs[me]
        ops.decisions.append(Decision(True, 2, 1, True))  # take it: its own time weighed, written down
    ops.decisions.append(Decision(True, 2, 0, False))  # it has enough (or nothing is left)
    return picks, ops


def manual(items: list[Item], members: list[str], me: str, p: FetchBuildPersona, rng: random.Random,
           calm: float = 1.0) -> tuple[dict[str, str], Deciding]:
    """A member for every subtask, by the persona's strategy."""
    ops = Deciding()
    assign: dict[str, str] = {}
    if p.manual_strategy == "rotate":
        ops.decisions.append(Decision(True, 0, 0, False))  # settle on the rule
        for k, (sid, _, durs) in enumerate(items):  # the k-th subtask to the k-th member, or the next who can
            m = next((members[(k + j) % len(members)] for j in range(len(members))
                      if members[(k + j) % len(members)] in durs), None)
            if m is not None:
                assign[sid] = m
            ops.decisions.append(Decision(False, 0, 0, True))  # written down, nothing chosen
        return assign, ops
    load = {m: 0.0 for m in members}
    mean = sum(sum(d.values()) / len(d) for _, _, d in items) / max(1, len(items))
    ops.cells_read = sum(len(d) for _, _, d in items)
    for sid, kind, durs in items:
        fetch_of = "fetch" + sid[len("build"):] if kind == "build" else None
        fetcher = assign.get(fetch_of) if fetch_of else None
        if fetcher is not None and fetcher in durs and rng.random() < p.couple * calm:
            m = fetcher
            ops.decisions.append(Decision(True, 1, 0, True))  # the kit's fetcher builds it: nothing weighed
        else:
            def score(m):
                bias = 0.0
                if m == me:
                    bias = -0.3 * mean if kind == p.prefers else 0.3 * mean
                return load[m] + durs[m] + bias * p.allocation_noise + \
                    rng.uniform(0, 2 * mean) * p.allocation_noise * calm
            m = min(durs, key=score)
            ops.decisions.append(Decision(True, len(durs), len(durs), True))
        assign[sid] = m
        load[m] += durs[m]
    return assign, ops


__all__ = ["Decision", "Deciding", "decision_seconds", "preference", "semi", "manual"]
