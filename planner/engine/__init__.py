"""Scheduling engine: a Tercio-class solver for the problem class of 001 eqs. 3-13 and 003 eqs. 1-12;
see the module docstrings for the equations. These exports are the entry point for callers outside
the engine."""
from .checker import check
from .model import (Authority, Compiled, Deadline, Duration, Precedence, Preferences, Problem,
                    ProblemError, Subtask, Window, compile_problem)
from .readers import parse_fjs, problem_from_dict, read_fjs, read_problem, validate
from .stn import Dispatcher, flexible_windows
from .tercio import (EXACT_NODES_PER_ITERATION, GUARD_SECONDS, LOCKSTEP_ITERATIONS, LOCKSTEP_RESCHEDULE_ITERATIONS,
                     RESCHEDULE_NODES_PER_ITERATION, RESCHEDULE_TERCIO_ITERATIONS, Assignment, EngineResult, solve)
from .replan import remaining_problem, reschedule
from ..status import SolveStatus
from .authority import (PREFERENCE_SETTINGS, select_schedules, with_authority, with_preference_setting)

__all__ = ["check", "Authority", "Compiled", "Deadline", "Duration", "Precedence", "Preferences", "Problem",
           "ProblemError", "Subtask", "Window", "compile_problem", "parse_fjs", "problem_from_dict",
           "read_fjs", "read_problem", "validate", "Dispatcher", "flexible_windows", "reschedule",
           "remaining_problem", "Assignment", "EngineResult", "EXACT_NODES_PER_ITERATION", "GUARD_SECONDS", "LOCKSTEP_ITERATIONS",
           "LOCKSTEP_RESCHEDULE_ITERATIONS", "RESCHEDULE_NODES_PER_ITERATION", "RESCHEDULE_TERCIO_ITERATIONS",
           "SolveStatus",
           "solve", "PREFERENCE_SETTINGS", "select_schedules", "with_authority", "with_preference_setting"]
