"""The fetch/build planner as a team member (kind ``fetchbuild-planner``, ``planner.dispatch.peer``): the problem
it is given; the decisions are ``planner.fetchbuild.loop``'s.

It reads the team's problem file (``params.problem``), drops the kits the scenario says are already fetched
(``params.prefetched``, else ``scenario_params.prefetched``), takes the PR2's fetch times where the launcher
gives them (``params.robot_seconds``, from the lab's motions); a member that dies or comes back is
``planner.fetchbuild.liveness``'s.
"""
from __future__ import annotations

from planner.dispatch.peer import DispatchPlanner

from .loop import FetchBuildLoop
from .problem import fetch_ids, load_problem
from .settings import FetchBuildPlannerSettings


class FetchBuildPlanner(DispatchPlanner):
    kind = "fetchbuild-planner"
    settings_type = FetchBuildPlannerSettings

    def resolved_params(self):
        return self.params.resolved(self.settings.scenario)

    def make_loop(self, p) -> FetchBuildLoop:
        fetched = fetch_ids(p.prefetched)
        base = load_problem(p.problem, p.robot, fetched, p.robot_seconds)
        self.log.info("authority %s, preference %s, %d subtasks%s", p.authority, p.preference, len(base.subtasks),
                      f", prefetched {sorted(fetched)}" if fetched else "")
        return FetchBuildLoop(base, p, seed=self.settings.seed, log=self.log)


__all__ = ["FetchBuildPlanner"]
