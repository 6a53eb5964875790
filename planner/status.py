"""One solve status for every solver of the planner: the kitting scheduler (000 eqs. 15-23), the allocation
MILPs and the engine (001 section 5). A str enum: it compares equal to, and encodes as, its value."""
from __future__ import annotations

from enum import StrEnum


class SolveStatus(StrEnum):
    OPTIMAL = "optimal"  # proven optimal (the search finished, or the solution meets the lower bound)
    BOUND = "bound"  # the kitting heuristic met the lower bound: optimal without a search
    FEASIBLE = "feasible"  # a solution, not proven optimal (the engine's time was up)
    TIME_LIMIT = "time_limit"  # stopped on its time or work budget with a solution not proven optimal
    INFEASIBLE = "infeasible"  # proven to have no solution
    EMPTY = "empty"  # nothing to solve
    UNKNOWN = "unknown"  # no solution found, and none proven not to exist
    OTHER = "other"  # HiGHS stopped for another reason (a node limit, an interrupt)
