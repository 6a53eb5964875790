"""The pilot team's problem (004 eqs. 1-9) for the engine: two kits of seven steps, each step a fetch of its part bin
from the shelf to the kit's bench and a build.

- durations (eqs. 4-5): the youBots' fetches and Burra's builds from their motions in the lab (the launcher gives
  them: ``robot_seconds``), the human's fetches from its walks (``human_fetch_seconds``), the human's builds from the
  planner's estimate of a person's pace (``human_build``: lb, ub, expected); Kooka only fetches; Burra builds kit 2
  (004: "Burra ... is responsible for completing the second Lego kit") and fetches; the human builds either kit;
- precedence (eq. 3): a step's bin before its build, the steps of a kit in order, and a bin only once the bin two
  steps before it is emptied (a bench's drop holds two bins);
- separation (eqs. 6-7): every fetch works at the shelf's front, one member at a time: the fetches share the unary
  resource ``shelf``, so the engine never lets two overlap in time (the schedule's shelf order is then kept by
  dispatch);
- each member one task at a time (eqs. 8-9): the engine's own.
"""
from __future__ import annotations

from planner.engine import Duration, Precedence, Problem, Subtask

KITS = (1, 2)
STEPS = tuple(range(1, 8))


def sid(kind: str, kit: int, step: int) -> str:
    return f"{kind}{kit}{step}"


def kit_of(subtask: str) -> int:
    return int(subtask[-2])


def pilot_problem(members: tuple[str, str, str], robot_seconds: dict[str, dict[str, float]],
                  human_fetch_seconds: dict[str, float], human_build: tuple[float, float, float],
                  robot_slack: float = 0.15, burra_builds: tuple[int, ...] = (2,)) -> Problem:
    """``members``: (human, burra, kooka)."""
    human, burra, kooka = members
    for m in (burra, kooka):
        if m not in robot_seconds:
            raise ValueError(f"no motion times for {m!r} (robot_seconds has {sorted(robot_seconds)})")
    lb, ub, ex = human_build

    def robot(m, s) -> Duration:
        t = robot_seconds[m][s]
        return Duration(t, t * (1 + robot_slack) + 2.0, t)

    subs, prec = [], []
    for k in KITS:
        for s in STEPS:
            f, b = sid("fetch", k, s), sid("build", k, s)
            hf = human_fetch_seconds[f]
            subs.append(Subtask(f, {kooka: robot(kooka, f), burra: robot(burra, f),
                                    human: Duration(hf, hf * 1.6 + 4.0, hf * 1.15)}, "shelf", "fetch"))
            bd = {human: Duration(lb, ub, ex)}
            if k in burra_builds:
                bd[burra] = robot(burra, b)
            subs.append(Subtask(b, bd, None, "build"))
            prec.append(Precedence(f, b))
            if s > 1:
                prec.append(Precedence(sid("build", k, s - 1), b))
            if s > 2:
                prec.append(Precedence(sid("build", k, s - 2), f))
    # listed last step first: the order the pilot's recorded sessions were planned with (the engine's
    # tie-breaks follow the order of the subtasks)
    return Problem(members=list(members), subtasks=subs[::-1], precedence=prec, name="pilot",
                   note="004 IV.A: two Lego kits of seven steps; the fetches share the shelf (eqs. 6-7)")


def initial_roles(p: Problem, members: tuple[str, str, str]) -> dict[str, str]:
    """004's roles at the start: the human builds kit 1, Burra kit 2, Kooka fetches every bin."""
    human, burra, kooka = members
    return {t.id: (kooka if t.kind == "fetch" else human if kit_of(t.id) == 1 else burra) for t in p.subtasks}


def option_assignments(remaining: list[str], option: str, members: tuple[str, str, str]) -> dict[str, str]:
    """The two options 004 gives the participant after Kooka's failure, as an allocation of ``remaining``:
    ``independent`` (the human and Burra each fetch their own bins and build their own kit) or ``burra_fetches``
    (Burra fetches every remaining bin, the human builds both kits)."""
    human, burra, _ = members
    out = {}
    for t in remaining:
        k, kind = kit_of(t), t.rstrip("0123456789")
        if option == "independent":
            out[t] = human if k == 1 else burra
        elif option == "burra_fetches":
            out[t] = burra if kind == "fetch" else human
        else:
            raise ValueError(f"option is 'independent' or 'burra_fetches', got {option!r}")
    return out


def classify(assignments: dict[str, str], members: tuple[str, str, str]) -> str:
    """Which of 004's options an allocation is (else "other")."""
    for option in ("independent", "burra_fetches"):
        if option_assignments(list(assignments), option, members) == dict(assignments):
            return option
    return "other"
