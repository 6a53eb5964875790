"""Tercio's allocation subroutine in HiGHS, in two models (``AllocationMILP(model=...)``):

"workload": 001 eq. (14) as printed, which is also the objective of 003 eq. (12): the allocation that
minimises the largest amount of work given to any one agent,

    min z   s.t.  z >= sum_i A_i^a C_i^a  for all a,  sum_a A_i^a = 1  (4),  the preference rows (16)-(17),
                  and with ``temporal=True`` the relaxation of (7)-(9) below (rows every schedulable
                  allocation meets; the max-workload objective uses them, Tercio as printed does not);

"relaxation" (the default for the makespan objective; ours, not the paper's): a makespan relaxation,
made aware of what the sequencer needs. Its objective bounds every finish time and each member's
first head + load + last tail, so its optimum is a lower bound on the makespan, not the min-max
workload of eq. (14):

    min z
    s.t. sum_a A_i^a = 1                                     (4)
         relaxation of (5)-(9) with the member/resource disjunctions (10)-(13) dropped:
         s_v >= s_u + sum_a C_u^a A_u^a + W_uv               (7)   precedence with min lag
         s_j + sum_a C_j^a A_j^a - s_i <= D_rel_ij           (8)   windows
         s_i + sum_a C_i^a A_i^a <= D_abs_i                  (9)   deadlines
         z >= s_i + sum_a C_i^a A_i^a                        makespan >= every finish
         z >= head_R + sum_{i in R} sum_a C_i^a A_i^a + tail_R   unary resource load (12)-(13)
         k_lb^pref  <= sum_{i in pref}  A_i^participant <= k_ub^pref     (16)
         k_lb^prefc <= sum_{i in prefc} A_i^participant <= k_ub^prefc    (17)
         z_u >= +-(U_target - sum_i A_i^participant lb_i)    (18), (19)
    objective: alpha z - (1 - alpha) sum_pref A (15), + w z_u, + a tiny tie-break on total work.

Every feasible schedule satisfies these rows, so the MILP dual bound is a lower bound on the
makespan (with the "workload" model: on the largest workload, which bounds the makespan too).
`exclude` adds a no-good cut on the previous allocation and re-solves (the iteration over next-best
allocations of section 5).
"""
from __future__ import annotations

import math

import highspy
import numpy as np

from ..bounds import heads_tails
from ..highs_milp import new_highs  # one silenced HiGHS factory for the project
from .model import INF, Compiled, precedence_order

TIE = 1e-4  # weight of the total-work tie-break, per unit of work / (n * max duration)


def static_heads_tails(cp: Compiled, mind: list[float] | None = None) -> tuple[list[float], list[float]]:
    """Earliest start / tail (incl. own duration) along precedence with shortest capable durations
    (``mind``: each subtask's shortest duration, by default over all its capable members)."""
    return heads_tails(precedence_order(cp), cp.psucc, cp.mind if mind is None else mind, cp.release)


MODELS = ("relaxation", "workload")


class AllocationMILP:
    def __init__(self, cp: Compiled, horizon: float | None = None, ht: bool | None = None,
                 start_conflicts: bool = False, model: str = "relaxation", temporal: bool = True):
        if model not in MODELS:
            raise ValueError(f"allocation model must be one of {MODELS}, got {model!r}")
        self.model = model
        workload = model == "workload"
        if workload:
            ht, start_conflicts = False, False
        self.cp = cp
        n, m = cp.n, cp.m
        h = new_highs()
        self.h = h
        cols: list[tuple[int, int]] = []
        self.col = {}
        for i in range(n):
            for a in cp.cap[i]:
                self.col[(i, a)] = len(cols)
                cols.append((i, a))
        self.cols = cols
        na = len(cols)
        s0 = na
        zc = na + n
        ncol = na + n + 1
        pr = cp.problem.preferences
        use_u = pr is not None and pr.utilization_target is not None and cp.pref is not None
        uc = ncol if use_u else -1
        if use_u:
            ncol += 1
        self.ht = ht if ht is not None else n * m <= 400
        head, tail = static_heads_tails(cp)
        self.flcols = []
        nfl = 0
        if self.ht:
            for a in range(m):
                k = sum(1 for i in range(n) if a in cp.cap[i])
                self.flcols.append((ncol + nfl, ncol + nfl + k))
                nfl += 2 * k
            ncol += nfl
        # start conflicts on unary resources (opt-in: a tighter bound, but a much slower MILP; the
        # exact allocation search of allocation_bounds.py applies the same reasoning per allocation): of the members whose first
        # subtask uses resource r, only one (X_r^a = 1) is the first to use r; every other one starts
        # no earlier than r can first be free, free_r = min_{i on r} (head_i + shortest C_i).
        # S_a >= sum_i F_i^a head_i,  S_a >= free_r (sum_{i on r} F_i^a - X_r^a),  sum_a X_r^a <= 1.
        self.scol = -1
        self.xcols: dict[tuple[int, int], int] = {}
        nint_extra = []
        if start_conflicts and self.ht and cp.nmach > m:
            self.scol = ncol
            ncol += m
            for r in range(m, cp.nmach):
                on_r = [i for i in range(n) if cp.res[i] == r]
                users = sorted({a for i in on_r for a in cp.cap[i]})
                if len(on_r) < 2 or len(users) < 2:
                    continue
                for a in users:
                    self.xcols[(r, a)] = ncol
                    nint_extra.append(ncol)
                    ncol += 1
        lbs = np.zeros(ncol)
        ubs = np.full(ncol, highspy.kHighsInf)
        ubs[:na] = 1.0
        for i in range(n):
            lbs[s0 + i] = cp.release[i]
            lbs[s0 + i] = max(lbs[s0 + i], head[i])
        cost = np.zeros(ncol)
        maxd = max(max(d for d in row if d is not None) for row in cp.dur) or 1.0
        tie = TIE / (n * maxd)
        alpha = 1.0 if pr is None or pr.alpha is None else float(pr.alpha)
        cost[zc] = alpha
        for c, (i, a) in enumerate(cols):
            cost[c] = tie * cp.dur[i][a]
        if pr is not None and pr.alpha is not None and cp.pref is not None:
            part, preferred = cp.pref
            for i in preferred:
                if (i, part) in self.col:
                    cost[self.col[(i, part)]] -= (1.0 - alpha)
        if use_u:
            cost[uc] = pr.utilization_weight
        h.addVars(ncol, lbs, ubs)
        fl0 = self.flcols[0][0] if self.flcols else ncol
        fl_idx = np.arange(fl0, fl0 + nfl)
        ints = np.concatenate([np.arange(na), fl_idx, np.array(nint_extra, dtype=np.int64)]).astype(np.int32)
        h.changeColsIntegrality(len(ints), ints, np.full(len(ints), highspy.HighsVarType.kInteger))
        bin_idx = np.concatenate([fl_idx, np.array(nint_extra, dtype=np.int64)]).astype(np.int32)
        if len(bin_idx):
            h.changeColsBounds(len(bin_idx), bin_idx, np.zeros(len(bin_idx)), np.ones(len(bin_idx)))
        h.changeColsCost(ncol, np.arange(ncol, dtype=np.int32), cost)
        rlo, rhi, starts, idx, val = [], [], [], [], []

        def row(lo, hi, ind, vals):
            starts.append(len(idx))
            rlo.append(lo); rhi.append(hi)
            idx.extend(ind); val.extend(vals)

        INFH = highspy.kHighsInf
        byi = [[(self.col[(i, a)], cp.dur[i][a]) for a in cp.cap[i]] for i in range(n)]
        # (4) each subtask to exactly one member
        for i in range(n):
            row(1.0, 1.0, [c for c, _ in byi[i]], [1.0] * len(byi[i]))
        # (14) z >= load of every member: folded into the first/last rows below
        # first start h_a and last tail t_a of every member (valid for any schedule):
        #   z >= h_a + load_a + t_a, where h_a = head of a's first subtask and t_a = tail after a's
        #   last one (tail_i: shortest time from the finish of i to the end along precedence).
        #   Cheap form: h_a, t_a >= the least head / tail over the subtasks a may do. Exact form (small
        #   problems): binaries F_i^a, L_i^a <= A_i^a pick a's first and last subtask.
        for a in range(m):
            pairs = [i for i in range(n) if (i, a) in self.col]
            if not pairs:
                continue
            post = {i: tail[i] - cp.mind[i] for i in pairs}
            h0 = min(head[i] for i in pairs)
            t0 = min(post[i] for i in pairs)
            ind = [self.col[(i, a)] for i in pairs] + [zc]
            vals = [cp.dur[i][a] for i in pairs] + [-1.0]
            if workload:  # (14) / 003 (12): z >= the member's work
                row(-INFH, 0.0, ind, vals)
                continue
            if self.ht:
                fc, lc = self.flcols[a]
                for k, i in enumerate(pairs):
                    row(-INFH, 0.0, [fc + k, self.col[(i, a)]], [1.0, -1.0])  # F <= A
                    row(-INFH, 0.0, [lc + k, self.col[(i, a)]], [1.0, -1.0])  # L <= A
                for base in (fc, lc):
                    row(1.0, 1.0, [base + k for k in range(len(pairs))], [1.0] * len(pairs))
                if self.scol >= 0:
                    sa = self.scol + a
                    # S_a >= sum F head
                    row(0.0, INFH, [sa] + [fc + k for k in range(len(pairs))], [1.0] + [-head[i] for i in pairs])
                    for r in range(m, cp.nmach):
                        if (r, a) not in self.xcols:
                            continue
                        ks = [k for k, i in enumerate(pairs) if cp.res[i] == r]
                        free_r = min(head[i] + cp.mind[i] for i in range(n) if cp.res[i] == r)
                        xc = self.xcols[(r, a)]
                        row(0.0, INFH, [sa, xc] + [fc + k for k in ks], [1.0, free_r] + [-free_r] * len(ks))
                        row(-INFH, 0.0, [xc] + [fc + k for k in ks], [1.0] + [-1.0] * len(ks))
                    ind += [sa] + [lc + k for k in range(len(pairs))]
                    vals += [1.0] + [post[i] for i in pairs]
                else:
                    ind += [fc + k for k in range(len(pairs))] + [lc + k for k in range(len(pairs))]
                    vals += [head[i] for i in pairs] + [post[i] for i in pairs]
                row(-INFH, 0.0, ind, vals)
            else:
                row(-INFH, -(h0 + t0), ind, vals)
        for r in range(m, cp.nmach):
            xs = [c for (rr, _a), c in self.xcols.items() if rr == r]
            if xs:
                row(-INFH, 1.0, xs, [1.0] * len(xs))
        # (7) precedence relaxation
        for u, v, c in (cp.prec if temporal else ()):
            row(c, INFH, [s0 + v, s0 + u] + [x for x, _ in byi[u]], [1.0, -1.0] + [-d for _, d in byi[u]])
        # (8) windows
        for i, j, D in (cp.win if temporal else ()):
            row(-INFH, D, [s0 + j, s0 + i] + [x for x, _ in byi[j]], [1.0, -1.0] + [d for _, d in byi[j]])
        # (9) deadlines and makespan
        for i in range(n):
            dl = cp.deadline[i]
            if dl < INF and temporal:
                row(-INFH, dl, [s0 + i] + [x for x, _ in byi[i]], [1.0] + [d for _, d in byi[i]])
            if not workload:
                row(0.0, INFH, [zc, s0 + i] + [x for x, _ in byi[i]], [1.0, -1.0] + [-d for _, d in byi[i]])
        # (12)-(13) unary resources: total load on each resource
        for r in (range(cp.m, cp.nmach) if not workload else ()):
            mem = [i for i in range(n) if cp.res[i] == r]
            if len(mem) < 2:
                continue
            h0 = min(head[i] for i in mem)
            t0 = min(tail[i] - cp.mind[i] for i in mem)
            ind, vals = [zc], [1.0]
            for i in mem:
                for x, d in byi[i]:
                    ind.append(x); vals.append(-d)
            row(h0 + t0, INFH, ind, vals)
        # (16)-(17) preference constraints
        if pr is not None and cp.pref is not None:
            part, preferred = cp.pref
            pc = [self.col[(i, part)] for i in range(n) if i in preferred and (i, part) in self.col]
            nc = [self.col[(i, part)] for i in range(n) if i not in preferred and (i, part) in self.col]
            ub1 = INFH if pr.k_pref_ub is None else pr.k_pref_ub
            ub2 = INFH if pr.k_nonpref_ub is None else pr.k_nonpref_ub
            if pc and (pr.k_pref_lb > 0 or ub1 < INFH):
                row(pr.k_pref_lb, ub1, pc, [1.0] * len(pc))
            elif pr.k_pref_lb > 0:
                row(pr.k_pref_lb, INFH, [zc], [0.0])  # infeasible: nothing preferred can be assigned
            if nc and (pr.k_nonpref_lb > 0 or ub2 < INFH):
                row(pr.k_nonpref_lb, ub2, nc, [1.0] * len(nc))
            if use_u:
                uc_cols = [self.col[(i, part)] for i in range(n) if (i, part) in self.col]
                lbv = [cp.lb[i][part] for i in range(n) if (i, part) in self.col]
                U = pr.utilization_target
                row(U, INFH, [uc] + uc_cols, [1.0] + lbv)       # (18) z_u >= U - sum A lb
                row(-U, INFH, [uc] + uc_cols, [1.0] + [-x for x in lbv])  # (19) z_u >= -U + sum A lb
        starts_a = np.array(starts, dtype=np.int32)
        h.addRows(len(rlo), np.array(rlo), np.array(rhi), len(idx), starts_a,
                  np.array(idx, dtype=np.int32), np.array(val, dtype=float))
        self.zc = zc
        self.na = na
        self.tie_max = tie * sum(max(d for d in row if d is not None) for row in cp.dur)
        self.first_bound: float | None = None
        self.last_bound = -math.inf
        self.status = "unsolved"
        self.history: list[list[int]] = []

    def solve(self, time_limit: float = 5.0, gap: float = 1e-4, abs_gap: float | None = None) -> list[int] | None:
        """Solve; returns the allocation (list of member indices) or None if infeasible/none found.
        ``last_bound``: the dual bound of this solve (the cuts so far included), less the tie-break."""
        h = self.h
        h.setOptionValue("time_limit", float(max(time_limit, 0.01)))
        h.setOptionValue("mip_rel_gap", float(gap))
        if abs_gap is not None:
            h.setOptionValue("mip_abs_gap", float(abs_gap))
        h.run()
        st = h.getModelStatus()
        info = h.getInfo()
        self.status = h.modelStatusToString(st)
        self.last_bound = math.inf if st == highspy.HighsModelStatus.kInfeasible else \
            float(info.mip_dual_bound) - self.tie_max
        if st == highspy.HighsModelStatus.kInfeasible:
            if self.first_bound is None:
                self.first_bound = math.inf
            return None
        if info.primal_solution_status != 2:  # no feasible solution
            return None
        if self.first_bound is None:
            self.first_bound = float(info.mip_dual_bound)
        x = h.getSolution().col_value
        assign = [-1] * self.cp.n
        for c, (i, a) in enumerate(self.cols):
            if x[c] > 0.5:
                assign[i] = a
        self.history.append(assign)
        return assign

    def lower_bound(self) -> float:
        """Lower bound on z from the first solve (before any no-good cuts); -inf before a solve gave one."""
        if self.first_bound is None:
            return -math.inf
        return self.first_bound - self.tie_max

    def exclude(self, assign: list[int]) -> None:
        """No-good cut: sum over the chosen (i, a) of A_i^a <= n - 1 (the next-best allocation)."""
        ind = [self.col[(i, a)] for i, a in enumerate(assign)]
        free = [c for c in ind if len(self.cp.cap[self.cols[c][0]]) > 1]
        if not free:
            return
        self.h.addRow(-highspy.kHighsInf, len(free) - 1.0, len(free), np.array(free, dtype=np.int32),
                      np.ones(len(free)))
