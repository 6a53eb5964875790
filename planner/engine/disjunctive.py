"""A necessary condition for a schedule within a makespan with a given allocation: propagation of
earliest starts and latest finishes over precedence (001 eq. 7), windows (eq. 8) and edge finding on
every member and unary resource (eqs. 10-13), in both time directions."""
from __future__ import annotations

from .graph import EPS
from .model import INF, Compiled


def edge_finding(M, est, lct, p) -> bool | None:
    """One sweep of edge finding on a unary machine doing subtasks M (earliest starts `est`, latest
    finishes `lct`, durations p): for every set Om of M's subtasks due by some L, if a subtask i due
    later cannot be done inside [min est over Om and i, L] together with Om, i ends last, so it starts
    after Om can be done: est_i >= ECT(Om) = max over Om' in Om of min est(Om') + p(Om'). None on
    overload (Om itself does not fit), else whether an est moved."""
    byl = sorted(M, key=lambda j: lct[j])
    moved = False
    om: list[int] = []
    for k, j in enumerate(byl):
        om.append(j)
        L = lct[j]
        if k + 1 < len(byl) and lct[byl[k + 1]] <= L:
            continue
        ect = -INF
        work = 0.0
        e_min = INF
        for x in sorted(om, key=lambda x: -est[x]):
            work += p[x]
            if est[x] + work > ect:
                ect = est[x] + work
            e_min = est[x]
        if ect > L + EPS:
            return None
        for i in byl[k + 1:]:
            if (e_min if e_min < est[i] else est[i]) + work + p[i] > L + EPS and est[i] < ect - EPS:
                est[i] = ect
                moved = True
    return moved


def disjunctive_feasible(cp: Compiled, assign: list[int], T: float, order: list[int]) -> bool:
    """Necessary condition for a schedule of makespan <= T with this allocation: earliest starts and
    latest finishes (release, deadlines, T) propagated to a fixpoint over precedence (eq. 7),
    windows (eq. 8) and edge finding on every member and unary resource (eqs. 10-13), in both time
    directions. False proves that no such schedule exists."""
    n = cp.n
    p = [cp.dur[i][assign[i]] for i in range(n)]
    est = list(cp.release)
    lct = [min(T, d) for d in cp.deadline]
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(assign[i], []).append(i)
        if cp.res[i] >= 0:
            groups.setdefault(cp.res[i], []).append(i)
    machines = [M for M in groups.values() if len(M) > 1]
    for _round in range(4 * n):
        moved = False
        for u in order:
            for v, c in cp.psucc[u]:
                if est[u] + p[u] + c > est[v] + EPS:
                    est[v] = est[u] + p[u] + c
                    moved = True
        for u in reversed(order):
            for v, c in cp.psucc[u]:
                if lct[v] - p[v] - c < lct[u] - EPS:
                    lct[u] = lct[v] - p[v] - c
                    moved = True
        for i, j, D in cp.win:  # f_j - s_i <= D
            if est[j] + p[j] - D > est[i] + EPS:
                est[i] = est[j] + p[j] - D
                moved = True
            if lct[i] - p[i] + D < lct[j] - EPS:
                lct[j] = lct[i] - p[i] + D
                moved = True
        if any(est[i] + p[i] > lct[i] + EPS for i in range(n)):
            return False
        for M in machines:
            a = edge_finding(M, est, lct, p)
            mirror_e = [-x for x in lct]  # the same rule backwards in time: latest finishes
            mirror_l = [-x for x in est]
            b = edge_finding(M, mirror_e, mirror_l, p)
            if a is None or b is None:
                return False
            if b:
                for i in M:
                    lct[i] = -mirror_e[i]
            moved = moved or a or b
        if not moved:
            return True
    return True
