"""The pilot planner as a team member (kind ``pilot-planner``, ``planner.dispatch.peer``): the problem it is given;
the decisions are ``planner.pilot.loop``'s.

It builds the problem of ``planner.pilot.problem`` from the durations the launcher resolved from the lab
(``robot_seconds``, ``human_fetch_seconds``); Kooka's going (its liveliness token) is its failure."""
from __future__ import annotations

import msgspec

from planner.dispatch.peer import DispatchPlanner

from .loop import PilotLoop, PilotPlannerSettings
from .problem import pilot_problem


class PilotPlanner(DispatchPlanner):
    kind = "pilot-planner"
    settings_type = PilotPlannerSettings

    def resolved_params(self):
        p = self.params
        return msgspec.structs.replace(p, authority=p.authority or self.settings.scenario.get("authority", "autonomous"))

    def make_loop(self, p) -> PilotLoop:
        if not p.robot_seconds or not p.human_fetch_seconds:
            raise ValueError("no durations: give params.lab (the launcher reads robot_seconds and human_fetch_seconds "
                             "from the lab's motions and walks)")
        members = (p.human, p.burra, p.kooka)
        problem = pilot_problem(members, p.robot_seconds, p.human_fetch_seconds, tuple(p.human_build))
        self.log.info("authority %s, %d subtasks", p.authority, len(problem.subtasks))
        return PilotLoop(problem, p, seed=self.settings.seed, log=self.log)


__all__ = ["PilotPlanner"]
