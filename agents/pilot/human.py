"""The human builder of the pilot team (004 IV.A): builds kit 1 (and whatever it is given), fetches its own bins when
told to, and, in the manual condition, decides after Kooka's failure between 004's two options
(``agents.pilot.persona.decide``), answering the planner's ``AllocationRequest`` after its decision time with an
``AllocationChoice`` that gives every listed subtask a member by the chosen option."""
from __future__ import annotations

from statistics import mean
from typing import Any

from protocols.messages import AckFinish, AckStart, AllocationChoice, AllocationRequest, Envelope, Tick

from .member import PilotMember, PilotMemberSettings
from .persona import _lognormal, decide, option_costs, pilot_persona


def kit_of(subtask: str) -> int:
    return int(subtask[-2])


def by_option(subtasks, option: str, human: str, burra: str) -> dict[str, str]:
    """004's options as an allocation: ``independent`` (each its own kit and bins), ``burra_fetches``."""
    if option == "independent":
        return {t: human if kit_of(t) == 1 else burra for t in subtasks}
    return {t: burra if t.startswith("fetch") else human for t in subtasks}


class PilotHumanSettings(PilotMemberSettings, frozen=True, forbid_unknown_fields=True, kw_only=True):
    persona: str = "participant"
    personas: str = ""  # the presets file (the launcher gives deploy/pilot-personas.toml)
    overrides: dict[str, Any] = {}
    burra: str = "burra"
    kooka: str = "kooka"


class PilotHuman(PilotMember):
    kind, settings_type = "pilot-human", PilotHumanSettings
    persona_presets = (pilot_persona, "deploy/pilot-personas.toml")

    def setup(self) -> None:
        super().setup()
        self.seen: dict[str, list[float]] = {"own_build": [], "burra_build": [], "robot_fetch": []}
        self._starts: dict[str, tuple[str, float]] = {}
        self.answer: tuple[float, AllocationChoice] | None = None
        self.decisions: list[dict] = []
        self.subscribe(self.keys.all_actions, self.on_team_action)

    def seconds_for(self, subtask: str) -> float | None:
        if subtask.startswith("build"):
            return _lognormal(self.rng, self.persona.build_s, self.persona.build_cv)
        return self.persona.fetch_extra_s if self.persona.fetch_extra_s > 0 else None

    # ---- watching the team (what its estimates come from) --------------------------------------------------------
    def on_team_action(self, env: Envelope) -> None:
        b = env.body
        if isinstance(b, AckStart):
            self._starts[str(b.subtask)] = (b.member, env.time)
        elif isinstance(b, AckFinish) and b.ok and str(b.subtask) in self._starts:
            m, t0 = self._starts.pop(str(b.subtask))
            kind = str(b.subtask).rstrip("0123456789")
            key = ("own_build" if m == self.name else "burra_build" if m == self.params.burra else "") \
                if kind == "build" else ("robot_fetch" if m in (self.params.burra, self.params.kooka) else "")
            if key:
                self.seen[key].append(env.time - t0)

    # ---- deciding -------------------------------------------------------------------------------------------------
    def on_other_command(self, env: Envelope) -> None:
        b = env.body
        if not (isinstance(b, AllocationRequest) and b.member == self.name):
            return
        items = [str(i.subtask) for i in b.items]
        left = {k: len({t[-1] for t in items if t.startswith("build") and kit_of(t) == k}) for k in (1, 2)}
        est = {k: mean(v) if v else d for (k, v), d in zip(self.seen.items(),
                                                           (self.persona.build_s, self.persona.build_s, 30.0))}
        costs = option_costs(self.persona, left[1], left[2], est["own_build"], est["burra_build"], est["robot_fetch"])
        option, took = decide(self.persona, self.rng, costs)
        choice = AllocationChoice(member=self.name, mode="manual", decision_seconds=round(took, 3),
                                  assignments=by_option(items, option, self.name, self.params.burra),
                                  attempt=b.attempt)
        self.answer = (self.now + took, choice)
        self.decisions.append({"at": self.now, "option": option, "seconds": took, "costs": costs})
        self.log.info("deciding: %s in %.0f s (estimated costs %s)", option, took,
                      {k: round(v) for k, v in costs.items()})

    def on_work_tick(self, tick: Tick) -> None:
        if self.answer is not None and self.now >= self.answer[0] - 1e-9:
            self.publish(self.keys.action(self.name), self.answer[1])
            self.answer = None


__all__ = ["PilotHuman"]
