"""The session's end: the figures of 003 IV.I and V.F (assembly, rescheduling and idle time, FIWA of
Definition 1, utilization of 001 section 3.3.1) from the executed record, the checks of the record against
the team's problem, and the SA score of the SAGAT probe (001 eqs. 1-2)."""
from __future__ import annotations

from typing import Any

import msgspec

from planner.engine import check
from protocols.messages import SessionEnd

from . import measures as M
from .allocation import Allocation
from .dispatch import Execution
from .probe import SagatProbe
from .settings import Session


RESCHEDULING_NOTE = ("003 IV.I's rescheduling time in simulated seconds: from the start of allocation to the first "
                     "schedule in force (the participant's decisions; the robot's computing takes no simulated time, "
                     "its wall-clock seconds are planner_seconds); replanning during execution is apart (replanning)")


def session_end(s: Session, alloc: Allocation, exe: Execution, probe: SagatProbe, world_events: dict[str, int],
                zone_violations: int, began_at: float = 0.0, reason: str = "every kit fetched and built") -> SessionEnd:
    """``details`` (summary.json's top level) and the scalar ``figures``; ``began_at``: when the allocation
    phase started (simulated seconds)."""
    p = s.settings
    record = exe.record(finished_only=True)
    members = s.members
    idle = M.idle_time(record, members)
    util = M.utilization(record, members)
    fiwa = M.fiwa(record, s.base.precedence, members)
    resched = M.rescheduling_time(began_at, exe.schedules[0]["at"] if exe.schedules else began_at)
    n_re = len(exe.reschedules)  # the engine's solves: the allocation's first, the reschedules' last
    planning = s.planner_seconds[:len(s.planner_seconds) - n_re]
    replan = M.replanning(exe.reschedules, s.planner_seconds[len(s.planner_seconds) - n_re:] if n_re else ())
    res_of = {t.id: t.resource for t in s.base.subtasks}
    overlaps = M.station_overlaps(record, res_of)
    late = M.window_violations(record, s.base.windows)
    errors = check(msgspec.structs.replace(exe.problem, deadlines=[]), record)
    details: dict[str, Any] = {
        "assembly_time": M.assembly_time(record), "rescheduling_time": resched, "idle_time": idle,
        "fiwa": fiwa[p.participant], "fiwa_by_member": fiwa, "utilization": util,
        "authority": alloc.mode, "preference": alloc.setting, "prefers": alloc.prefers,
        "preference_applied": alloc.setting_applied if alloc.mode == "autonomous" else "not applicable",
        "rescheduling_time_note": RESCHEDULING_NOTE, "replanning": replan,
        "participant_decision_seconds": alloc.decision_seconds, "planner_seconds": sum(s.planner_seconds),
        "planner_seconds_allocation": sum(planning),
        "allocation": alloc.allocation, "allocation_attempts": alloc.attempt + 1,
        "allocation_fallback": alloc.fallback, "planned_makespan": exe.schedules[0]["makespan"] - exe.plan_t0,
        # which objective (003 eq. 12's max_workload or the makespan) and which method produced the first schedule
        "objective": exe.schedules[0].get("objective", p.objective), "planner_method": exe.schedules[0].get("method", ""),
        "planned_max_workload": exe.schedules[0].get("max_workload"),
        "executed": record, "reschedules": exe.reschedules, "schedules": exe.schedules, "failures": exe.failures,
        "engine_errors": s.engine_errors, "station_overlaps": overlaps, "window_violations": late,
        "check_errors": errors,
        "kits_built": sum(1 for t in s.base.subtasks if t.kind == "build" and t.id in exe.finished),
        "world_events": world_events, "zone_violations": zone_violations,
        "robot_seconds_from": p.robot_seconds_from if p.robot_seconds else "",
    }
    figures = {"assembly_time": details["assembly_time"], "rescheduling_time": resched,
               "fiwa": float(details["fiwa"]), "planned_makespan": float(details["planned_makespan"]),
               "reschedules": float(len(exe.reschedules)),
               "planned_max_workload": float(details["planned_max_workload"] or 0.0), "replanning_moved": float(replan["subtasks_moved"])}
    figures.update({f"idle_time_{m}": v for m, v in idle.items()})
    figures.update({f"utilization_{m}": v for m, v in util.items()})
    sagat = probe.result
    if "score" in sagat:
        # sa_score: eqs. 1-2 over the objective questions; sagat.ratings, the Likert statements' ratings, unscored
        details["sa_score"] = sagat["score"]
        details["sagat"] = sagat
        figures["sa_score"] = float(sagat["score"])
    elif sagat:
        details["sagat"] = {k: v for k, v in sagat.items() if k != "truth"} | {"answered": False}
    return SessionEnd(reason=reason, figures=figures, details=details)


__all__ = ["session_end", "RESCHEDULING_NOTE"]
