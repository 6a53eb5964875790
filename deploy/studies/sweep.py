"""Parameter sweeps of a study file (issue 19): a grid, or a seeded random draw, over persona and peer
parameters. A study runs its whole design at every point, with the same participants and seeds, so
that points differ only in the swept parameters; its summary has one row per point. The studies
(studies.kitting, studies.fetchbuild) use it; the parameters describe how members behave, never what
comes out."""
from __future__ import annotations

import itertools
import random
from pathlib import Path
from typing import Any

import msgspec


class Sweep(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """A sweep over persona and planner parameters (issue 19): the study's design runs at every point.
    A value is a list (grid: every value; random: one of them drawn) or {low, high} (random: uniform)."""

    mode: str = "grid"  # grid: every combination | random: `points` draws
    seed: int = 1  # of the random draw (the sessions' seeds are the study's, the same at every point)
    points: int = 0  # random: how many points
    persona: dict[str, list[float] | dict[str, float]] = msgspec.field(default_factory=dict)  # the participant's
    params: dict[str, dict[str, list[Any] | dict[str, float]]] = msgspec.field(default_factory=dict)  # peer -> params

    def __post_init__(self) -> None:
        if self.mode not in ("grid", "random"):
            raise ValueError(f"sweep mode must be grid or random, not {self.mode!r}")
        if self.mode == "random" and self.points < 1:
            raise ValueError("a random sweep needs points >= 1")
        values = [*self.persona.values(), *(v for p in self.params.values() for v in p.values())]
        if not values:
            raise ValueError("the sweep names no parameter: give [sweep.persona] or [sweep.params.<peer>]")
        for v in values:
            if isinstance(v, dict):
                if self.mode == "grid" or set(v) != {"low", "high"} or not v["low"] <= v["high"]:
                    raise ValueError(f"{v}: a range is {{low, high}} with low <= high, and only in a random sweep")
            elif not v:
                raise ValueError("a sweep's list of values is empty")


def sweep_points(sweep: Sweep) -> list[dict]:
    """Every point of the sweep: {"persona": {field: value}, "params": {peer: {param: value}}}."""
    axes = [(("persona", f), v) for f, v in sweep.persona.items()]
    axes += [(("params", peer, k), v) for peer, ps in sweep.params.items() for k, v in ps.items()]
    if sweep.mode == "grid":
        combos = itertools.product(*(v for _, v in axes))
    else:
        rng = random.Random(f"sweep:{sweep.seed}")
        combos = ([rng.choice(v) if isinstance(v, list) else round(rng.uniform(v["low"], v["high"]), 3)
                   for _, v in axes] for _ in range(sweep.points))
    points = []
    for combo in combos:
        point: dict = {"persona": {}, "params": {}}
        for (where, value) in zip((a for a, _ in axes), combo):
            if where[0] == "persona":
                point["persona"][where[1]] = value
            else:
                point["params"].setdefault(where[1], {})[where[2]] = value
        points.append(point)
    return points


def check(sweep: Sweep, team_file: Path, persona_type: type) -> None:
    """Persona fields and peer parameters the sweep names must exist: a typo would sweep nothing."""
    from deploy.team.registry import peer_class
    from deploy.team.teamfile import load_team

    fields = {f.name for f in msgspec.structs.fields(persona_type)}
    for name in sweep.persona:
        if name not in fields:
            raise ValueError(f"the sweep names persona parameter {name!r}; a persona has {', '.join(sorted(fields))}")
    peers = {p.name: p for p in load_team(team_file).peers}
    for peer, params in sweep.params.items():
        if peer not in peers:
            raise ValueError(f"the sweep names peer {peer!r}; the team file {team_file} has {', '.join(peers)}")
        settings = getattr(peer_class(peers[peer].kind), "settings_type", None)
        known = {f.name for f in msgspec.structs.fields(settings)} if settings else set()
        for k in params:
            if k not in known:
                raise ValueError(f"the sweep names {peer}'s parameter {k!r}; {peer} ({peers[peer].kind}) takes "
                                 f"{', '.join(sorted(known))}")


def apply(point: dict, params: dict[str, dict[str, Any]], participant: str,
          overrides: dict[str, Any] | None = None) -> dict[str, dict[str, Any]]:
    """A session's peer params at a point: the participant's persona ``overrides`` (those of the team
    file, then the session's, then the point's) and every swept peer's parameters."""
    out = {peer: dict(v) for peer, v in params.items()}
    mine = out.setdefault(participant, {})
    mine["overrides"] = {**(overrides or {}), **mine.get("overrides", {}), **point["persona"]}
    for peer, ps in point["params"].items():
        out[peer] = {**out.get(peer, {}), **ps}
    return out


def describe(point: dict) -> str:
    """A point's values on one line: recall=0.6, planner.lockstep_nodes=50."""
    values = {**point["persona"], **{f"{peer}.{k}": v for peer, ps in point["params"].items() for k, v in ps.items()}}
    return ", ".join(f"{k}={v}" for k, v in values.items())
