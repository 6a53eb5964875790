"""Why the fetch/build study's assembly direction comes out as it does (#30): the planner's loop alone, under each
objective and authority condition, against members that take their planned time or a persona's pace.

No physics, no Zenoh: the fetch/build planner's decision loop (``planner.fetchbuild.loop``) with a scripted team
around it. Each member starts what it is dispatched at the first tick of its window and finishes after its expected
(planned) time times its pace; the participant allocates as its persona does (``agents.fetchbuild.deciding``:
the manual and semi-autonomous allocations of the study's simulated people), with no decision time, so that
assembly time is the allocation's and the dispatch's alone. The engine works on lockstep budgets, so each figure
is the same on any machine.

    python -m deploy.studies.fetchbuild_causes [--seeds 6] [--out runs/fetchbuild-causes.json]

prints mean assembly time per objective, pace and condition over the personas of deploy/fetchbuild-personas.toml.
"""
from __future__ import annotations

import argparse
import json
import random
import statistics
from pathlib import Path

from agents.fetchbuild import deciding
from agents.fetchbuild.persona import FetchBuildPersona, load_fetchbuild_personas
from planner.engine import LOCKSTEP_ITERATIONS, LOCKSTEP_RESCHEDULE_ITERATIONS
from planner.fetchbuild.loop import FetchBuildLoop
from planner.fetchbuild.problem import fetch_ids, load_problem
from planner.fetchbuild.settings import FetchBuildPlannerSettings
from protocols.messages import (AckFinish, AckStart, AllocationChoice, AllocationRequest, Dispatch, Envelope,
                                SessionEnd, Tick)

from deploy.team.paths import data_path

PROBLEM = "deploy/problems/fetchbuild.json"
PERSONAS = "deploy/fetchbuild-personas.toml"
CONDITIONS = ("manual", "semi", "autonomous")
OBJECTIVES = ("max_workload", "tercio_workload", "makespan")
# a participant planned at its training time with the lower bound 25% below (003 IV.E) takes, at the personas'
# default pace of 0.5, 0.875 of its plan; the assistant (lower bound 10% below) 0.95; the robot its own time
PERSONA_PACE = {"subject": 0.875, "assistant": 0.95}
MAX_TIME = 4000.0


def run_loop(condition: str, objective: str, persona: FetchBuildPersona, seed: int,
             pace: dict[str, float] | None = None) -> dict:
    """One session of the loop: its end's figures (assembly_time, planned_makespan, ...)."""
    settings = FetchBuildPlannerSettings(problem=str(data_path(PROBLEM)), authority=condition, objective=objective,
                                         search_iterations=LOCKSTEP_ITERATIONS,
                                         reschedule_iterations=LOCKSTEP_RESCHEDULE_ITERATIONS).resolved({})
    base = load_problem(settings.problem, settings.robot, fetch_ids(settings.prefetched))
    planned = {(t.id, m): d.expected for t in base.subtasks for m, d in t.durations.items()}
    loop = FetchBuildLoop(base, settings, seed=seed)
    rng, pace, seq = random.Random(seed), pace or {}, [0]
    todo: dict[str, Dispatch] = {}
    doing: dict[str, tuple[str, float]] = {}

    def send(sender: str, body, t: float) -> list:
        seq[0] += 1
        return take(loop.on_action(Envelope(v=1, team="fb", sender=sender, seq=seq[0], time=t, body=body), t), t)

    def take(out: list, t: float) -> list:
        for s in out:
            if isinstance(s.body, Dispatch) and s.member not in doing:
                todo[s.member] = s.body
            elif isinstance(s.body, AllocationRequest) and s.member == settings.participant:
                req = s.body
                items = [(str(i.subtask), i.kind, {d.member: d.expected for d in i.durations}) for i in req.items]
                calm = 0.5 ** req.attempt
                picks, _ = (deciding.semi(items, s.member, persona, rng, calm) if req.mode == "semi" else
                            deciding.manual(items, list(req.members), s.member, persona, rng, calm))
                out = out + send(s.member, AllocationChoice(member=s.member, mode=req.mode, assignments=picks,
                                                            attempt=req.attempt), t)
            elif isinstance(s.body, SessionEnd):
                raise _Ended(s.body)
        return out

    t = 0.0
    try:
        while t < MAX_TIME:
            for m, (sid, end) in list(doing.items()):
                if t >= end:
                    del doing[m]
                    send(m, AckFinish(member=m, subtask=sid), t)
            for m, d in list(todo.items()):
                if m not in doing and t >= d.earliest_start:
                    del todo[m]
                    doing[m] = (d.subtask, t + round(planned[(d.subtask, m)] * pace.get(m, 1.0)))
                    send(m, AckStart(member=m, subtask=d.subtask), t)
            take(loop.on_tick(Tick(tick=int(t), time=t, dt=1.0, mode="lockstep"), t), t)
            t += 1.0
    except _Ended as end:
        return dict(end.body.figures)
    raise RuntimeError(f"{condition}/{objective}/{persona.name}/seed {seed}: no session end by {MAX_TIME:g} s")


class _Ended(Exception):
    def __init__(self, body: SessionEnd) -> None:
        self.body = body


def causes(seeds: int = 6, personas: dict[str, FetchBuildPersona] | None = None, progress=print) -> dict:
    """Mean assembly time per (objective, pace, condition) over ``personas`` x ``seeds``, with every session."""
    personas = personas or {k: v for k, v in load_fetchbuild_personas(data_path(PERSONAS)).items()
                            if v.role == "participant"}
    paces = {"planned time": {}, "persona pace": PERSONA_PACE}
    rows = []
    for objective in OBJECTIVES:
        for pace_name, pace in paces.items():
            for name, persona in personas.items():
                for seed in range(1, seeds + 1):
                    for condition in CONDITIONS:
                        f = run_loop(condition, objective, persona, seed, pace)
                        rows.append({"objective": objective, "pace": pace_name, "persona": name, "seed": seed,
                                     "condition": condition, **{k: f.get(k) for k in (
                                         "assembly_time", "planned_makespan", "planned_max_workload",
                                         "utilization_subject")}})
            progress(f"{objective}: done")
    table = {}
    for r in rows:
        table.setdefault(f"{r['objective']} / {r['pace']}", {}).setdefault(r["condition"], []).append(r["assembly_time"])
    means = {k: {c: round(statistics.mean(v[c]), 1) for c in CONDITIONS} for k, v in table.items()}
    return {"means": means, "sessions": rows, "personas": sorted(personas), "seeds": seeds, "pace": PERSONA_PACE}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    result = causes(a.seeds)
    print(f"{'objective / members take':40s}" + "".join(f"{c:>12s}" for c in CONDITIONS))
    for k, m in result["means"].items():
        print(f"{k:40s}" + "".join(f"{m[c]:12.1f}" for c in CONDITIONS))
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()

__all__ = ["run_loop", "causes", "PERSONA_PACE"]
