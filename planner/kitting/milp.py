"""The scheduling MILP of tau_new (000 eqs. 15-23), strengthened as the scheduler's docstring says: time
windows from heads, tails and the upper bound, order binaries only for unordered same-member pairs (000
eqs. 17-20) with window big-Ms, monotonicity along chains, eqs. 21-22, symmetry breaking between
identical workspaces, and the heuristic's schedule as the warm start."""
from __future__ import annotations

import numpy as np

from ..highs_milp import MilpResult, RowBuilder, solve_milp
from .instance import EPS, Instance


def _component_classes(inst: Instance) -> list[list[list[int]]]:
    """Groups of identical connected components (workspaces), each component as its node list."""
    n = inst.n
    parent = list(range(n))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for j, nd in enumerate(inst.nodes):
        for i in nd.preds:  # original precedence only, not the in-progress edges
            parent[find(i)] = find(j)
    comps: dict[int, list[int]] = {}
    for i in range(n):
        comps.setdefault(find(i), []).append(i)
    by_sig: dict[tuple, list[list[int]]] = {}
    for comp in comps.values():
        if any(inst.in_progress[i] for i in comp):
            continue
        loc = {g: k for k, g in enumerate(comp)}
        sig = tuple(
            (inst.nodes[g].kind, inst.member[g], round(inst.d[g], 9), tuple(sorted(loc[p] for p in inst.nodes[g].preds)))
            for g in comp
        )
        by_sig.setdefault(sig, []).append(comp)
    return [cl for cl in by_sig.values() if len(cl) > 1]


def _relabel_for_symmetry(classes, seqs, start) -> list[list[int]]:
    """Permute identical components of a schedule so that their first nodes start in component order."""
    mapping = {}
    for cl in classes:
        order = sorted(range(len(cl)), key=lambda c: (start[cl[c][0]], c))
        for target, src in zip(cl, (cl[c] for c in order)):
            for g_t, g_s in zip(target, src):
                mapping[g_s] = g_t
    if not mapping:
        return seqs
    return [[mapping.get(i, i) for i in seq] for seq in seqs]


def solve_milp_schedule(inst: Instance, ub: float, seqs: list[list[int]], node_limit: int | None,
                        t_left: float) -> tuple[MilpResult, int] | None:
    n, d, head, tail, mem = inst.n, inst.d, inst.head, inst.tail, inst.member
    lst = [ub - tail[i] - d[i] for i in range(n)]
    # pairs of the same member with no precedence order; fix those the windows decide
    extra_prec: list[tuple[int, int]] = []
    pairs: list[tuple[int, int]] = []
    for m in (0, 1):
        nm = [i for i in range(n) if mem[i] == m]
        for x in range(len(nm)):
            for y in range(x + 1, len(nm)):
                i, j = nm[x], nm[y]
                if inst.comparable(i, j):
                    continue
                i_first_ok = head[i] + d[i] <= lst[j] + EPS  # i can precede j
                j_first_ok = head[j] + d[j] <= lst[i] + EPS
                if i_first_ok and not j_first_ok:
                    extra_prec.append((i, j))
                elif j_first_ok and not i_first_ok:
                    extra_prec.append((j, i))
                elif i_first_ok and j_first_ok:
                    pairs.append((i, j))
                else:
                    return None  # no schedule within UB keeps them apart: cannot happen with a valid UB
    classes = _component_classes(inst)
    ev = inst.evaluate(seqs)
    seqs = _relabel_for_symmetry(classes, seqs, ev[1])
    ev = inst.evaluate(seqs)
    warm_start_vals = ev[1] if ev is not None else None
    pos = {i: r for seq in seqs for r, i in enumerate(seq)}

    n_o = len(pairs)
    use_v = len(inst.V) > 1
    n_b = len(inst.V) if use_v else 0
    zi = n
    oi0 = n + 1
    bi0 = oi0 + n_o
    ncol = bi0 + n_b
    cost = np.zeros(ncol)
    cost[zi] = 1.0
    lo = np.zeros(ncol)
    hi = np.ones(ncol)
    lo[:n] = head
    hi[:n] = lst
    for i in range(n):
        if inst.in_progress[i]:
            lo[i] = hi[i] = 0.0
    if len(inst.V) == 1:
        hi[inst.V[0]] = 0.0  # eqs. 21-22 with |V| = 1
    lo[zi], hi[zi] = inst.lb, ub
    integer = np.zeros(ncol, dtype=bool)
    integer[oi0:] = True
    rows = RowBuilder()
    # eq. 16 precedence (and fixed orders): s_j - s_i >= d_i
    edges = [(i, j) for j in range(n) for i in inst.preds[j]] + extra_prec
    if edges:
        e = np.array(edges)
        rows.add_block(np.stack([e[:, 1], e[:, 0]], 1), np.tile([1.0, -1.0], (len(e), 1)),
                       np.array([d[i] for i, _ in edges]), np.full(len(e), np.inf))
    # eq. 23 with tails: z - s_i >= d_i + q_i
    idx = np.stack([np.full(n, zi), np.arange(n)], 1)
    rows.add_block(idx, np.tile([1.0, -1.0], (n, 1)), np.array([d[i] + tail[i] for i in range(n)]), np.full(n, np.inf))
    # eqs. 17-20 disjunctions with window big-Ms; o = 1 means i before j
    if pairs:
        p = np.array(pairs)
        pi, pj = p[:, 0], p[:, 1]
        oc = oi0 + np.arange(n_o)
        dd = np.array(d)
        hh = np.array(head)
        ll = np.array(lst)
        m_ij = ll[pi] + dd[pi] - hh[pj]  # i before j relaxed when o = 0
        m_ji = ll[pj] + dd[pj] - hh[pi]
        # s_j - s_i - M_ij o >= d_i - M_ij
        rows.add_block(np.stack([pj, pi, oc], 1), np.stack([np.ones(n_o), -np.ones(n_o), -m_ij], 1),
                       dd[pi] - m_ij, np.full(n_o, np.inf))
        # s_i - s_j + M_ji o >= d_j
        rows.add_block(np.stack([pi, pj, oc], 1), np.stack([np.ones(n_o), -np.ones(n_o), m_ji], 1),
                       dd[pj], np.full(n_o, np.inf))
        # monotonicity along same-member precedence: o(i' before j) <= o(i before j) when i -> i'
        pair_col = {}
        for k, (i, j) in enumerate(pairs):
            pair_col[(i, j)] = (oc[k], 1)  # literal "i before j" is o
            pair_col[(j, i)] = (oc[k], -1)  # literal "j before i" is 1 - o
        same_succ = _nearest_same_member_successors(inst)
        for (i, j) in pairs:
            for a, b in ((i, j), (j, i)):
                # a before b  =>  every same-member ancestor of a is before b ; expressed via nearest successors
                for a2 in same_succ[a]:
                    if (a2, b) in pair_col:
                        _add_implication(rows, pair_col[(a2, b)], pair_col[(a, b)])
                for b2 in same_succ[b]:
                    if (a, b2) in pair_col:
                        _add_implication(rows, pair_col[(a, b)], pair_col[(a, b2)])
    # eqs. 21-22
    if use_v:
        for k, i in enumerate(inst.V):
            rows.add([i, bi0 + k], [1.0, -max(lst[i], 0.0)], hi=0.0)
        rows.add(list(range(bi0, bi0 + n_b)), np.ones(n_b), hi=n_b - 1)
    # symmetry breaking between identical workspaces
    for cl in classes:
        for a, b in zip(cl, cl[1:]):
            rows.add([a[0], b[0]], [1.0, -1.0], hi=0.0)
    warm = None
    if warm_start_vals is not None:
        warm = np.zeros(ncol)
        warm[:n] = warm_start_vals
        warm[zi] = max(ev[0], inst.lb)
        for k, (i, j) in enumerate(pairs):
            warm[oi0 + k] = 1.0 if pos[i] < pos[j] else 0.0
        for k, i in enumerate(inst.V if use_v else []):
            warm[bi0 + k] = 0.0 if warm_start_vals[i] <= EPS else 1.0
    res = solve_milp(cost, lo, hi, integer, *rows.arrays(), time_limit_s=t_left, warm_start=warm,
                     node_limit=node_limit)
    return res, n_o


def _nearest_same_member_successors(inst: Instance) -> list[list[int]]:
    """For each node, its same-member descendants with no same-member node between (transitivity does the rest)."""
    n, mem = inst.n, inst.member
    out: list[list[int]] = []
    for i in range(n):
        ds = [j for j in range(n) if mem[j] == mem[i] and (inst.desc[i] >> j) & 1]
        out.append([j for j in ds if not any((inst.desc[c] >> j) & 1 for c in ds if c != j)])
    return out


def _add_implication(rows: RowBuilder, lit_a, lit_b) -> None:
    """lit_a <= lit_b for literals (col, sign): sign 1 -> x, sign -1 -> 1 - x."""
    (ca, sa), (cb, sb) = lit_a, lit_b
    # value(lit) = x if s = 1 else 1 - x ;  lit_a - lit_b <= 0
    const = (0 if sa == 1 else 1) - (0 if sb == 1 else 1)
    if ca == cb:
        return
    rows.add([ca, cb], [float(sa), float(-sb)], hi=-const)
