"""Decision authority (001 section 3.1 / 5.1; 003 III.A), the preference settings of 001 section
5.2 / 5.3, and schedule selection across conditions (eq. 20)."""
from __future__ import annotations

import itertools
from typing import Sequence

import msgspec

from .model import Authority, Preferences, Problem

# (k_pref_lb, k_pref_ub, k_nonpref_lb, k_nonpref_ub) for eqs. 16-17; None = infinity.
# positive: at most one non-preferred subtask; negative: at most one preferred (5.2).
# neutral: the allocation runs unaltered (tau_preferred empty). high / low: 5.3.
PREFERENCE_SETTINGS: dict[str, tuple[float, float | None, float, float | None]] = {
    "positive": (0, None, 0, 1),
    "neutral": (0, None, 0, None),
    "negative": (0, 1, 0, None),
    "high": (0, None, 0, 0),
    "low": (0, 0, 0, None),
}


def with_authority(problem: Problem, mode: str, participant: str | None = None,
                   assignments: dict[str, str] | None = None) -> Problem:
    """manual: `assignments` gives every subtask's member; semi: the participant's own picks (a list
    of subtask ids or a dict to the participant); autonomous: the planner allocates everything."""
    if mode == "semi" and assignments is not None and not isinstance(assignments, dict):
        assignments = {t: participant for t in assignments}
    auth = Authority(mode=mode, participant=participant, assignments=dict(assignments or {}))
    p = msgspec.structs.replace(problem, authority=auth)
    from .readers import validate
    validate(p)
    return p


def with_preference_setting(problem: Problem, participant: str, preferred: Sequence[str], setting: str,
                            utilization_target: float | None = None, alpha: float | None = None,
                            utilization_weight: float = 1.0) -> Problem:
    if setting not in PREFERENCE_SETTINGS:
        raise ValueError(f"setting must be one of {sorted(PREFERENCE_SETTINGS)}")
    a, b, c, d = PREFERENCE_SETTINGS[setting]
    pref = [] if setting == "neutral" else list(preferred)
    prefs = Preferences(participant=participant, preferred=pref, k_pref_lb=a, k_pref_ub=b, k_nonpref_lb=c,
                        k_nonpref_ub=d, alpha=alpha, utilization_target=utilization_target,
                        utilization_weight=utilization_weight)
    return msgspec.structs.replace(problem, preferences=prefs)


def utilization(problem: Problem, schedule, participant: str) -> float:
    """Participant utilization as in eqs. 18-19: sum of lower-bound durations of their subtasks."""
    subs = {t.id: t for t in problem.subtasks}
    return sum(subs[a.subtask].durations[a.member].lb for a in schedule.assignments if a.member == participant)


def select_schedules(candidates: Sequence[Sequence[tuple[float, float, float]]],
                     alphas: tuple[float, float, float] = (1.0, 1.0, 2.0),
                     top: int = 20) -> tuple[list[int], float] | None:
    """Eq. 20: pick one schedule per condition minimising
        a1 * max_ij (m_i - m_j) + a2 * max_i m_i + a3 * max_i (U_i^target - U_i).
    `candidates[c]` lists (makespan, U_target, U) per schedule of condition c (U_target = U = 0 when
    utilization is not controlled). Returns (indices, z_tuning). Searches the `top` shortest
    schedules of each condition exhaustively."""
    a1, a2, a3 = alphas
    pools = []
    for cand in candidates:
        idx = sorted(range(len(cand)), key=lambda k: cand[k][0])[:top]
        pools.append(idx)
    best = None
    for combo in itertools.product(*pools):
        ms = [candidates[c][k][0] for c, k in enumerate(combo)]
        ud = [candidates[c][k][1] - candidates[c][k][2] for c, k in enumerate(combo)]
        z = a1 * (max(ms) - min(ms)) + a2 * max(ms) + a3 * max(ud)
        if best is None or z < best[1]:
            best = (list(combo), z)
    return best
