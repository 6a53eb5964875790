"""Scheduling engine: a Tercio-class solver for the problem class of eqs. 3-13 of Gombolay et al.
(IJRR 2017) and eqs. 1-12 of the fetch/build team; see the module docstrings for the equations."""
from .checker import check
from .model import (Authority, Compiled, Deadline, Duration, Precedence, Preferences, Problem,
                    ProblemError, Subtask, Window, compile_problem)
from .readers import parse_fjs, problem_from_dict, read_fjs, read_problem, validate
from .stn import Dispatcher, flexible_windows, reschedule
from .tercio import Assignment, Schedule, solve
from .authority import (PREFERENCE_SETTINGS, select_schedules, with_authority, with_preference_setting)

__all__ = ["check", "Authority", "Compiled", "Deadline", "Duration", "Precedence", "Preferences", "Problem",
           "ProblemError", "Subtask", "Window", "compile_problem", "parse_fjs", "problem_from_dict",
           "read_fjs", "read_problem", "validate", "Dispatcher", "flexible_windows", "reschedule",
           "Assignment", "Schedule", "solve", "PREFERENCE_SETTINGS", "select_schedules", "with_authority",
           "with_preference_setting"]
