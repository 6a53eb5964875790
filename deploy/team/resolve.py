"""What a member needs from the lab and the project's data, resolved by the launcher into its params.

planner/, world/ and agents/ never import each other, and nothing below deploy/ looks data up by its own
location. So the launcher reads, for each member kind:
- the kitting planner: its nominal durations from the world's motions (Ruckig) and walks in the lab
  (``lab`` -> ``timing``);
- the fetch/build planner: the PR2's fetch times from its motions in the lab and the kits fetched before the
  session (``lab`` -> ``robot_seconds``, ``prefetched``);
- the fetch/build members: their duration bounds from the team's problem (``problem`` -> ``bounds``), the PR2
  its fetch times from the lab (``lab`` -> ``robot_seconds``);
- the simulated participants: the presets file of their personas (``personas``);
- the worlds: their lab file (``lab``);
- the pilot team (004): the planner its youBots' times from their motions and the human's fetch times from its walks
  in the lab (``lab`` -> ``robot_seconds``, ``human_fetch_seconds``), the members their nominal times (``seconds``),
  the human its presets file (``personas``).
Paths are taken from the repository root when they do not exist from the working folder."""
from __future__ import annotations

import dataclasses
from functools import lru_cache
from typing import Any, Callable

from . import paths

Params = dict[str, Any]


@lru_cache(maxsize=8)
def _kitting_timing(lab: str) -> dict[str, Any]:
    from world.kitting.durations import kitting_timing  # Ruckig motions and walks, no physics

    return dataclasses.asdict(kitting_timing(lab))


@lru_cache(maxsize=8)
def _fetch_seconds(lab: str) -> dict[str, float]:
    """The PR2's fetch time per subtask ("fetchN" -> s) in the lab, from its motions."""
    from world.fetchbuild.durations import robot_fetch_seconds
    from world.fetchbuild.lab import load_fetchbuild_lab

    raw = robot_fetch_seconds(load_fetchbuild_lab(lab))
    if isinstance(raw, (int, float)):
        return {f"fetch{k}": float(raw) for k in range(1, 9)}
    return {(str(k) if str(k).startswith("fetch") else f"fetch{k}"): float(v) for k, v in dict(raw).items()}


@lru_cache(maxsize=8)
def _prefetched(lab: str) -> tuple[str, ...]:
    from world.fetchbuild.lab import load_fetchbuild_lab

    return tuple(f"fetch{k}" for k in load_fetchbuild_lab(lab).prefetched)


@lru_cache(maxsize=8)
def _problem_bounds(problem: str) -> dict[str, dict[str, tuple[float, float, str]]]:
    """member -> subtask -> (lb, ub, kind), from the problem file."""
    from planner.engine import read_problem

    out: dict[str, dict[str, tuple[float, float, str]]] = {}
    for t in read_problem(problem).subtasks:
        kind = t.kind or t.id.rstrip("0123456789")
        for member, d in t.durations.items():
            out.setdefault(member, {})[t.id] = (d.lb, d.ub, kind)
    return out


def _path(p: Params, key: str, default=None) -> str | None:
    value = p.get(key) or default
    return str(paths.data_path(value)) if value else None


def _world(default_lab):
    def resolve(name: str, p: Params, scenario: Params) -> Params:
        return {**p, "lab": _path(p, "lab", default_lab)}
    return resolve


def _kitting_planner(name: str, p: Params, scenario: Params) -> Params:
    lab = _path(p, "lab")
    p = {k: v for k, v in p.items() if k != "lab"}
    if lab:  # the lab's motions win over nominal timing given beside it
        p["timing"] = _kitting_timing(lab)
    return p


def _kitting_participant(name: str, p: Params, scenario: Params) -> Params:
    return {**p, "personas": _path(p, "personas", paths.KITTING_PERSONAS)}


def _fetchbuild_planner(name: str, p: Params, scenario: Params) -> Params:
    given, lab = p.get("lab"), _path(p, "lab")
    p = {k: v for k, v in p.items() if k != "lab"}
    p["problem"] = _path(p, "problem", paths.FETCHBUILD_PROBLEM)
    if lab:
        p.setdefault("robot_seconds", _fetch_seconds(lab))
        p.setdefault("robot_seconds_from", str(given))  # the lab as the team file names it, for the summary
        if p.get("prefetched") is None and scenario.get("prefetched") is None:
            p["prefetched"] = list(_prefetched(lab))
    return p


def _fetchbuild_member(name: str, p: Params, scenario: Params) -> Params:
    problem = _path(p, "problem", paths.FETCHBUILD_PROBLEM)
    lab = _path(p, "lab")
    p = {k: v for k, v in p.items() if k not in ("problem", "lab")}
    p.setdefault("bounds", _problem_bounds(problem).get(name, {}))
    if lab:
        p.setdefault("robot_seconds", _fetch_seconds(lab))
    return p


@lru_cache(maxsize=8)
def _pilot_seconds(lab: str) -> tuple[dict, dict]:
    """(youBot -> subtask -> s from its motions, subtask -> a human's least fetch s from its walks) in the pilot lab."""
    from world.pilot.durations import human_fetch_seconds, robot_seconds
    from world.pilot.lab import load_pilot_lab

    lab_ = load_pilot_lab(lab)
    return robot_seconds(lab_), human_fetch_seconds(lab_)


def _pilot_planner(name: str, p: Params, scenario: Params) -> Params:
    lab = _path(p, "lab", paths.PILOT_LAB)
    robots, human = _pilot_seconds(lab)
    p = {k: v for k, v in p.items() if k != "lab"}
    p.setdefault("robot_seconds", robots)
    p.setdefault("human_fetch_seconds", human)
    return p


def _pilot_member(name: str, p: Params, scenario: Params) -> Params:
    """A youBot's (or the human's) nominal times from the lab; the human also gets its presets file."""
    lab = _path(p, "lab", paths.PILOT_LAB)
    robots, human = _pilot_seconds(lab)
    p = {k: v for k, v in p.items() if k != "lab"}
    p.setdefault("seconds", robots.get(name, human))
    return p


def _pilot_human(name: str, p: Params, scenario: Params) -> Params:
    return {**_pilot_member(name, p, scenario), "personas": _path(p, "personas", paths.PILOT_PERSONAS)}


def _fetchbuild_human(name: str, p: Params, scenario: Params) -> Params:
    return {**_fetchbuild_member(name, p, scenario), "personas": _path(p, "personas", paths.FETCHBUILD_PERSONAS)}


def _tablet(name: str, p: Params, scenario: Params) -> Params:
    """A tablet in a fetch/build team (its team has an authority mode) gets its duration bounds."""
    if "authority" in scenario or p.get("problem") or p.get("scenario") == "fetchbuild":
        problem = _path(p, "problem", paths.FETCHBUILD_PROBLEM)
        p = {k: v for k, v in p.items() if k != "problem"}
        p.setdefault("bounds", _problem_bounds(problem).get(name, {}))
    return p


RESOLVERS: dict[str, Callable[[str, Params, Params], Params]] = {
    "world": _world(paths.KITTING_LAB),
    "fetchbuild-world": _world(paths.FETCHBUILD_LAB),
    "planner": _kitting_planner,
    "human": _kitting_participant,
    "fetchbuild-planner": _fetchbuild_planner,
    "pr2": _fetchbuild_member,
    "fb-human": _fetchbuild_human,
    "tablet": _tablet,
    "pilot-world": _world(paths.PILOT_LAB),
    "pilot-planner": _pilot_planner,
    "youbot": _pilot_member,
    "pilot-human": _pilot_human,
}


def member_params(kind: str, name: str, params: Params, scenario: Params) -> Params:
    """The params a member of ``kind`` is started with: the team file's, with what it needs resolved."""
    resolve = RESOLVERS.get(kind)
    return resolve(name, dict(params), scenario) if resolve else dict(params)


__all__ = ["member_params", "RESOLVERS"]
