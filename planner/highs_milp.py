"""A thin, quiet wrapper around highspy: pass a whole MILP in row-wise CSR form in one call and solve it.

Facts (from the design notes) that shape it: HiGHS prints a banner on the first ``Highs()`` of a process
even when silenced (we swallow it at file-descriptor level once); bulk model passing is hundreds of times
faster than ``addConstr``; the ``threads`` option is left alone (it cannot change after the first solve).
"""

from __future__ import annotations

import os
import sys
import threading
import time
from dataclasses import dataclass

import highspy
import numpy as np

from .status import SolveStatus

_first_lock = threading.Lock()
_banner_swallowed = False


def new_highs() -> highspy.Highs:
    """A silenced Highs instance (the process-wide banner of the first one goes to /dev/null)."""
    global _banner_swallowed
    if not _banner_swallowed:
        with _first_lock:
            if not _banner_swallowed:
                try:
                    sys.stdout.flush()
                    saved = os.dup(1)
                    devnull = os.open(os.devnull, os.O_WRONLY)
                    os.dup2(devnull, 1)
                    try:
                        h = highspy.Highs()
                        h.setOptionValue("output_flag", False)
                    finally:
                        os.dup2(saved, 1)
                        os.close(saved)
                        os.close(devnull)
                except OSError:  # no usable fd 1: accept the banner
                    h = highspy.Highs()
                    h.setOptionValue("output_flag", False)
                _banner_swallowed = True
                return h
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    return h


@dataclass(frozen=True)
class MilpResult:
    status: SolveStatus  # OPTIMAL, INFEASIBLE, TIME_LIMIT or OTHER
    x: np.ndarray | None  # best solution found (None if none)
    objective: float  # math.inf if no solution
    bound: float  # dual bound
    proven_optimal: bool
    solve_s: float
    nodes: int


def solve_milp(
    cost: np.ndarray,
    col_lo: np.ndarray,
    col_hi: np.ndarray,
    integer: np.ndarray,
    row_lo: np.ndarray,
    row_hi: np.ndarray,
    starts: np.ndarray,
    index: np.ndarray,
    value: np.ndarray,
    *,
    time_limit_s: float,
    warm_start: np.ndarray | None = None,
    mip_rel_gap: float = 1e-6,
    mip_abs_gap: float = 1e-6,
    objective_bound: float | None = None,
    node_limit: int | None = None,
) -> MilpResult:
    """Minimise cost @ x subject to row_lo <= A x <= row_hi, col_lo <= x <= col_hi, x[integer] integral.

    A is row-wise CSR (``starts`` has one entry per row, without the final nnz). ``warm_start`` is a full
    primal vector handed to ``setSolution``. ``objective_bound`` prunes nodes above a known upper bound.
    """
    t0 = time.perf_counter()
    n = int(cost.shape[0])
    m = int(row_lo.shape[0])
    nnz = int(index.shape[0])
    h = new_highs()
    inf = highspy.kHighsInf
    integrality = np.where(integer, 1, 0).astype(np.int32)
    status = h.passModel(
        n,
        m,
        nnz,
        2,  # MatrixFormat::kRowwise
        1,  # ObjSense::kMinimize
        0.0,
        np.asarray(cost, dtype=np.float64),
        np.asarray(col_lo, dtype=np.float64),
        np.asarray(np.minimum(col_hi, inf), dtype=np.float64),
        np.asarray(np.maximum(row_lo, -inf), dtype=np.float64),
        np.asarray(np.minimum(row_hi, inf), dtype=np.float64),
        np.asarray(starts, dtype=np.int32),
        np.asarray(index, dtype=np.int32),
        np.asarray(value, dtype=np.float64),
        integrality,
    )
    if status != highspy.HighsStatus.kOk:
        raise RuntimeError(f"HiGHS rejected the model: {status}")
    h.setOptionValue("time_limit", float(max(time_limit_s, 1e-3)))
    if node_limit is not None:  # a work limit, not a time limit: the same answer on any machine
        h.setOptionValue("mip_max_nodes", int(node_limit))
    h.setOptionValue("mip_rel_gap", float(mip_rel_gap))
    h.setOptionValue("mip_abs_gap", float(mip_abs_gap))
    if objective_bound is not None:
        h.setOptionValue("objective_bound", float(objective_bound))
    if warm_start is not None:
        h.setSolution(n, np.arange(n, dtype=np.int32), np.asarray(warm_start, dtype=np.float64))
    h.run()
    ms = h.getModelStatus()
    info = h.getInfo()
    has_sol = info.primal_solution_status == 2  # kSolutionStatusFeasible
    x = np.array(h.getSolution().col_value) if has_sol else None
    if ms == highspy.HighsModelStatus.kOptimal:
        st = SolveStatus.OPTIMAL
    elif ms == highspy.HighsModelStatus.kInfeasible:
        st = SolveStatus.INFEASIBLE
    elif ms == highspy.HighsModelStatus.kTimeLimit:
        st = SolveStatus.TIME_LIMIT
    else:
        st = SolveStatus.OTHER
    obj = float(info.objective_function_value) if has_sol else float("inf")
    bound = float(info.mip_dual_bound) if np.isfinite(info.mip_dual_bound) else -float("inf")
    return MilpResult(
        status=st,
        x=x,
        objective=obj,
        bound=bound,
        proven_optimal=(st is SolveStatus.OPTIMAL and has_sol),
        solve_s=time.perf_counter() - t0,
        nodes=int(info.mip_node_count),
    )


class RowBuilder:
    """Collects sparse rows lo <= sum(v * x[i]) <= hi and emits CSR arrays for ``solve_milp``."""

    def __init__(self) -> None:
        self.lo: list[float] = []
        self.hi: list[float] = []
        self.starts: list[int] = []
        self.index: list[int] = []
        self.value: list[float] = []

    def add(self, idx, val, lo: float = -np.inf, hi: float = np.inf) -> None:
        self.starts.append(len(self.index))
        self.index.extend(int(i) for i in idx)
        self.value.extend(float(v) for v in val)
        self.lo.append(float(lo))
        self.hi.append(float(hi))

    def add_block(self, idx: np.ndarray, val: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
        """Add len(lo) rows with the same number of entries each: idx and val have shape (rows, k)."""
        rows, k = idx.shape
        base = len(self.index)
        self.starts.extend((base + k * np.arange(rows)).tolist())
        self.index.extend(idx.reshape(-1).tolist())
        self.value.extend(val.reshape(-1).tolist())
        self.lo.extend(np.asarray(lo, dtype=float).tolist())
        self.hi.extend(np.asarray(hi, dtype=float).tolist())

    def arrays(self) -> tuple[np.ndarray, ...]:
        return (
            np.asarray(self.lo, dtype=np.float64),
            np.asarray(self.hi, dtype=np.float64),
            np.asarray(self.starts, dtype=np.int32),
            np.asarray(self.index, dtype=np.int32),
            np.asarray(self.value, dtype=np.float64),
        )
