"""How the simulated human builder of the pilot team behaves (004 IV.A): its pace, and how it decides after Kooka's
failure in the manual condition. These describe behaviour, never a study's outcome; none of 004's results (436 s,
599 s, three of four choosing option 2) was used to set them.

The decision model (``decide``): the participant estimates how long each of 004's two options would take from what
it has seen in the session (its own build times, Burra's builds, Kooka's fetches, as the means of what it watched;
its own fetch by walking from ``own_fetch_s``), adds ``builder_pref_s`` for every bin it would fetch itself (how much
it prefers to stay a builder: 004 II-III, workers derive purpose from their roles), and picks the option with the
lower cost, seen through logit noise of scale ``choice_noise_s``. Deciding takes reading the message (``read_s``),
weighing each option (``weigh_s`` each, more when the two are close: ``close_s`` times e^(-|gap| / close_scale_s)) and
entering the choice (``enter_s``), each spread log-normally with ``decision_cv``."""
from __future__ import annotations

import math
import random
from typing import Any

import msgspec

from ..personas import preset


class PilotPersona(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str = "custom"
    description: str = ""
    build_s: float = 25.0  # s a Lego step takes this person (choice: a few bricks from a bin, by instructions)
    build_cv: float = 0.2  # spread between steps
    reaction_s: float = 1.0  # s from being told to starting
    fetch_extra_s: float = 0.0  # s more than walking and handling at the shelf (looking for the bin)
    # deciding (manual condition)
    own_fetch_s: float = 15.0  # what it expects its own walk to the shelf and back to take
    robot_bias: float = 1.0  # x its estimate of the robots' times (>1: it thinks the robots slower than it saw)
    builder_pref_s: float = 10.0  # s of finishing time it would give up per bin it does not have to fetch
    choice_noise_s: float = 20.0  # logit noise on the options' costs (s)
    read_s: float = 10.0  # reading the malfunction notice and the two options
    weigh_s: float = 12.0  # thinking one option through
    close_s: float = 20.0  # more thinking when the options are close
    close_scale_s: float = 40.0
    enter_s: float = 4.0  # entering the choice on the interface
    decision_cv: float = 0.35

    def __post_init__(self) -> None:
        for f in ("build_s", "robot_bias", "choice_noise_s", "close_scale_s"):
            if getattr(self, f) <= 0:
                raise ValueError(f"persona {self.name}: {f} must be > 0")
        for f in ("build_cv", "reaction_s", "fetch_extra_s", "own_fetch_s", "builder_pref_s", "read_s", "weigh_s",
                  "close_s", "enter_s", "decision_cv"):
            if getattr(self, f) < 0:
                raise ValueError(f"persona {self.name}: {f} must be >= 0")


def pilot_persona(name: str, overrides: dict[str, Any] | None, path: str) -> PilotPersona:
    return preset(name, overrides, path, PilotPersona)


def _lognormal(rng: random.Random, mean: float, cv: float) -> float:
    if mean <= 0 or cv <= 0:
        return max(mean, 0.0)
    s2 = math.log(1 + cv * cv)
    return rng.lognormvariate(math.log(mean) - s2 / 2, math.sqrt(s2))


def option_costs(persona: PilotPersona, n1: int, n2: int, own_build: float, burra_build: float,
                 robot_fetch: float) -> dict[str, float]:
    """Expected finishing time (s from now) of each option, plus the fetching it would do itself
    (``builder_pref_s`` a bin). ``n1`` / ``n2``: steps of kit 1 / kit 2 still to build."""
    fetch = robot_fetch * persona.robot_bias
    bb = burra_build * persona.robot_bias
    independent = max(n1 * (persona.own_fetch_s + own_build), n2 * (fetch + bb))
    burra_fetches = max((n1 + n2) * own_build, (n1 + n2) * fetch) + min(own_build, fetch)
    return {"independent": independent + persona.builder_pref_s * n1, "burra_fetches": burra_fetches}


def decide(persona: PilotPersona, rng: random.Random, costs: dict[str, float]) -> tuple[str, float]:
    """(the option chosen, the seconds deciding took)."""
    noisy = {o: c + persona.choice_noise_s * -math.log(-math.log(max(rng.random(), 1e-12))) for o, c in costs.items()}
    choice = min(sorted(noisy), key=noisy.get)
    gap = abs(costs["independent"] - costs["burra_fetches"])
    think = persona.read_s + 2 * persona.weigh_s + persona.close_s * math.exp(-gap / persona.close_scale_s) + persona.enter_s
    return choice, _lognormal(rng, think, persona.decision_cv)
