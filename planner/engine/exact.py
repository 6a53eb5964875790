"""Exact check for small problems: the full MILP of eqs. (3)-(13) of 001 in HiGHS, with big-M set to
the incumbent makespan and the objective cut off just below it, so that "infeasible" proves the
incumbent optimal and any solution found is a better schedule. Used by the Tercio loop only on small
instances (the monolithic MILP does not scale, see DESIGN.md)."""
from __future__ import annotations

import math
import time

import highspy
import numpy as np

from .model import INF, Compiled


def exact_improve(cp: Compiled, ub: float, time_limit: float, integral: bool):
    """Returns (status, assign, starts): status "proven" (no schedule below ub), "improved" (assign and
    starts of a better schedule), or "unknown"."""
    n, m = cp.n, cp.m
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    M = float(ub)
    col = {}
    na = 0
    for i in range(n):
        for a in cp.cap[i]:
            col[(i, a)] = na
            na += 1
    s0, f0, zc = na, na + n, na + 2 * n
    pairs = []
    for i in range(n):
        for j in range(i + 1, n):
            share = [a for a in cp.cap[i] if a in cp.cap[j]]
            same_r = cp.res[i] >= 0 and cp.res[i] == cp.res[j]
            if share or same_r:
                pairs.append((i, j, share, same_r))
    j0 = zc + 1
    ncol = j0 + len(pairs)
    lb = np.zeros(ncol)
    ubv = np.full(ncol, M)
    ubv[:na] = 1.0
    ubv[j0:] = 1.0
    for i in range(n):
        lb[s0 + i] = cp.release[i]
    cost = np.zeros(ncol)
    cost[zc] = 1.0
    h.addVars(ncol, lb, ubv)
    ints = np.concatenate([np.arange(na), np.arange(j0, ncol)]).astype(np.int32)
    h.changeColsIntegrality(len(ints), ints, np.full(len(ints), highspy.HighsVarType.kInteger))
    h.changeColsCost(ncol, np.arange(ncol, dtype=np.int32), cost)
    R_lo, R_hi, st, ix, vx = [], [], [], [], []
    INFH = highspy.kHighsInf

    def row(lo, hi, ind, vals):
        st.append(len(ix)); R_lo.append(lo); R_hi.append(hi); ix.extend(ind); vx.extend(vals)

    for i in range(n):
        cs = [col[(i, a)] for a in cp.cap[i]]
        row(1.0, 1.0, cs, [1.0] * len(cs))                                          # (4)
        row(0.0, 0.0, [f0 + i, s0 + i] + cs, [1.0, -1.0] + [-cp.dur[i][a] for a in cp.cap[i]])  # (5)-(6)
        row(0.0, INFH, [zc, f0 + i], [1.0, -1.0])                                   # z >= f_i
        if cp.deadline[i] < INF:
            row(-INFH, cp.deadline[i], [f0 + i], [1.0])                             # (9)
    for u, v, c in cp.prec:
        row(c, INFH, [s0 + v, f0 + u], [1.0, -1.0])                                 # (7)
    for i, j, D in cp.win:
        row(-INFH, D, [f0 + j, s0 + i], [1.0, -1.0])                                # (8)
    for a in range(m):
        cs = [(col[(i, a)], cp.dur[i][a]) for i in range(n) if (i, a) in col]
        if cs:
            row(-INFH, 0.0, [c for c, _ in cs] + [zc], [d for _, d in cs] + [-1.0])  # (14) load <= z
    for k, (i, j, share, same_r) in enumerate(pairs):
        J = j0 + k
        for a in share:                                                              # (10)-(11)
            ai, aj = col[(i, a)], col[(j, a)]
            # s_j - f_i >= -M(2 - A_i - A_j) - M(1 - J)
            row(-3 * M, INFH, [s0 + j, f0 + i, ai, aj, J], [1.0, -1.0, -M, -M, -M])
            # s_i - f_j >= -M(2 - A_i - A_j) - M J
            row(-2 * M, INFH, [s0 + i, f0 + j, ai, aj, J], [1.0, -1.0, -M, -M, M])
        if same_r:                                                                   # (12)-(13)
            row(-M, INFH, [s0 + j, f0 + i, J], [1.0, -1.0, -M])
            row(0.0, INFH, [s0 + i, f0 + j, J], [1.0, -1.0, M])
    h.addRows(len(R_lo), np.array(R_lo), np.array(R_hi), len(ix), np.array(st, dtype=np.int32),
              np.array(ix, dtype=np.int32), np.array(vx, dtype=float))
    cutoff = ub - 1.0 + 1e-6 if integral else ub - 1e-6
    h.changeColBounds(zc, 0.0, cutoff)
    h.setOptionValue("time_limit", float(max(time_limit, 0.01)))
    h.setOptionValue("mip_rel_gap", 0.0)
    h.run()
    status = h.getModelStatus()
    if status == highspy.HighsModelStatus.kInfeasible:
        return "proven", None, None
    info = h.getInfo()
    if info.primal_solution_status == 2:
        x = h.getSolution().col_value
        assign = [-1] * n
        for (i, a), c in col.items():
            if x[c] > 0.5:
                assign[i] = a
        return "improved", assign, [x[s0 + i] for i in range(n)]
    return "unknown", None, None
