"""`mixteam solve`: schedule a problem file with the Tercio-class engine (planner/engine)."""
from __future__ import annotations

import json
from pathlib import Path

import click


@click.command("solve", context_settings={"help_option_names": ["-h", "--help"]})  # also when called alone
@click.argument("problem", type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--time-limit", "time_limit", type=float, default=10.0, show_default=True,
              help="Seconds of solving (stops earlier once the schedule is proven optimal).")
@click.option("--out", "out", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Write the schedule as JSON here (default: print it).")
@click.option("--gantt", "gantt", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Draw a Gantt chart (PNG) of the schedule here.")
@click.option("--iterations", type=int, default=25, show_default=True,
              help="Tercio iterations over next-best allocations before improvement.")
@click.option("--seed", type=int, default=0, show_default=True, help="Random seed of the improvement phase.")
@click.option("--workers", type=click.IntRange(min=1), default=1, show_default=True,
              help="Processes for the improvement phase (a portfolio of tabu searches; makespan problems).")
@click.option("--objective", type=click.Choice(["makespan", "max_workload", "tercio_workload"]), default=None,
              help="Override the file's objective: makespan (001), max_workload (003 eq. 12: the least "
                   "largest amount of work given to any one member), or tercio_workload (003 IV.E as run: 25 "
                   "allocations in eq. 12's order, the least makespan kept).")
@click.option("--allocation", type=click.Choice(["relaxation", "eq14"]), default="relaxation", show_default=True,
              help="Tercio's allocation MILP (makespan objective): our makespan relaxation, or 001 eq. 14 as "
                   "printed (the min-max workload allocation).")
@click.option("--search-iterations", type=click.IntRange(min=0), default=None,
              help="Stop the improvement search after this many iterations (deterministic on any machine).")
def solve(problem: Path, time_limit: float, out: Path | None, gantt: Path | None, iterations: int, seed: int,
          workers: int, objective: str | None, allocation: str, search_iterations: int | None) -> None:
    """Schedule PROBLEM (a JSON problem file, or a Brandimarte .fjs flexible job-shop file).

    \b
    JSON problem file:
      members      list of member names
      subtasks     list of {"id", "duration": {member: number | [lb, ub] | [lb, ub, expected]},
                   "resource" (optional unary resource, e.g. a fetch station), "kind" (optional)};
                   members absent from "duration" cannot do the subtask
      precedence   list of {"before", "after", "min_lag"}
      windows      list of {"from_start", "to_finish", "max"}: finish of the second at most max
                   after the start of the first
      deadlines    list of {"subtask", "finish_by"}
      authority    optional {"mode": "manual"|"semi"|"autonomous", "participant", "assignments"}
      preferences  optional {"participant", "preferred", "k_pref_ub", "k_nonpref_ub", "alpha", ...}
      objective    optional "makespan" (default) | "max_workload" (003 eq. 12: minimise the largest
                   amount of work, expected durations, given to any one member) | "tercio_workload"
                   (003 IV.E as run: 25 allocations in eq. 12's order, the least makespan kept)
    In a .fjs file (Brandimarte) and a .jsp file (classical job shop: `jobs machines`, then per job
    `machine time` pairs, machines from 0) machines become members m1..mM and each job a precedence
    chain j<J>o<O>.

    \b
    The schedule (JSON) has status (optimal | feasible | unknown), makespan, lower_bound (on the
    objective), objective_name, objective, max_workload and workloads, method (what produced the
    schedule: the exact search, Tercio's loop, the tabu search), search_iterations, solve_seconds, and
    assignments [{subtask, member, start, finish, earliest_start, latest_start, min_duration,
    max_duration}] (start windows of the flexible schedule), plus the member and resource orders.
    Example: mixteam solve deploy/problems/fetchbuild.json --gantt fb.png
    """
    import msgspec

    from planner.engine import ProblemError, read_problem
    from planner.engine import solve as run_solve

    try:
        prob = read_problem(problem)
        if objective is not None:
            prob = msgspec.structs.replace(prob, objective=objective)
        sched = run_solve(prob, time_limit=time_limit, iterations=iterations, seed=seed, workers=workers,
                          allocation=allocation, search_iterations=search_iterations)
    except ProblemError as exc:
        raise click.ClickException(f"{problem}: {exc}") from None
    doc = json.loads(msgspec.json.encode(sched))
    text = json.dumps(doc, indent=1)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text + "\n")
    if sched.makespan is None:
        raise click.ClickException(f"{problem}: {sched.status}: {sched.message}")
    if gantt is not None:
        from planner.engine.gantt import plot_gantt
        gantt.parent.mkdir(parents=True, exist_ok=True)
        plot_gantt(prob, sched, gantt)
    if out is None:
        click.echo(text)
    what = (f"max workload {sched.max_workload:g} (lower bound {sched.lower_bound:g}), makespan {sched.makespan:g}"
            if sched.objective_name == "max_workload" else
            f"makespan {sched.makespan:g}, lower bound {sched.lower_bound:g}")
    rate = (f", {sched.search_iterations / sched.search_seconds:.0f} search iterations/s"
            if sched.search_seconds > 0 else "")
    click.echo(f"{prob.name}: {sched.status}, {what}, {sched.solve_seconds:.3f} s, {len(sched.assignments)} "
               f"subtasks on {len(prob.members)} members" + (f" -> {out}" if out else ""), err=out is None)
    click.echo(f"method: {sched.method}{rate}", err=out is None)
