"""The fetch/build planner's parameters (a team file's ``[peers.params]``), and the session context its
phases share: the base problem, the clock, the engine and what is to be published."""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any, Literal

import msgspec

from planner.engine import (EXACT_NODES_PER_ITERATION, GUARD_SECONDS, RESCHEDULE_NODES_PER_ITERATION,
                            RESCHEDULE_TERCIO_ITERATIONS, EngineResult, Problem, ProblemError, solve)
from protocols.messages import AUTHORITY_MODES, Body, Envelope, Rejection, SessionEnd

# The engine's objectives (planner.engine's problem format): 003 eq. 12's, the default, and 001's makespan.
OBJECTIVES = ("max_workload", "tercio_workload", "makespan")
# The three preference settings of the study (001 5.2); the engine knows more (its PREFERENCE_SETTINGS).
STUDY_PREFERENCES = ("positive", "neutral", "negative")


class FetchBuildPlannerSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    problem: str = ""  # the team's problem file (required; the team file gives it)
    participant: str = "subject"
    robot: str = "robot"
    assistant: str = "assistant"
    authority: str | None = None  # default: scenario_params.authority, else autonomous
    preference: str | None = None  # default: scenario_params.preference, else neutral
    prefers: str | None = None  # the participant's preferred kind, if known without asking
    prefetched: tuple[str, ...] | None = None  # kits fetched before the session (default: scenario_params)
    sagat_at: float | None = None  # s into execution (default: scenario_params.sagat_at); None = no probe
    # 001 experiment 1 (6.2.1: "the experiment concluded following administration of the questionnaire"): the
    # session ends once the probe's answers are scored (default: scenario_params.sagat_ends, else it runs on)
    sagat_ends: bool | None = None
    robot_seconds: dict[str, float] | None = None  # "fetchN" -> the PR2's fetch seconds (the launcher, from the lab)
    robot_seconds_from: str = ""  # where robot_seconds came from (the lab file), for the summary
    # the engine's objective: "max_workload", 003 eq. 12 (the least largest amount of work given to any one
    # agent, subject to eqs. 1-11), "tercio_workload" (003 IV.E as run: 25 allocations in eq. 12's order, the least
    # makespan kept), or "makespan" (001)
    objective: str = "max_workload"
    solve_seconds: float = 2.0  # the engine's time limit for the first schedule (it stops once proven)
    reschedule_seconds: float = 0.3  # and for a reschedule
    # A budget of work instead of seconds: the engine's search stops after this many iterations (its time limits
    # then only guard against a hang). The planner peer sets LOCKSTEP_ITERATIONS in lockstep, so that a lockstep
    # record does not depend on the machine's speed; None: the time limits decide (the wall clock's modes).
    search_iterations: int | None = None
    reschedule_iterations: int | None = None  # and of a reschedule (LOCKSTEP_RESCHEDULE_ITERATIONS in lockstep)
    dispatch_slack: float = 60.0  # seconds beyond the promised makespan the flexible schedule may use
    overrun_margin: float = 0.15  # a member past its upper bound is expected to need this share of it more
    duration_slack: float = 0.0  # s added to every upper bound (a world body's start and end lag a tick each)
    handoff_seconds: float | None = None  # s each subtask is planned longer for dispatch latency (None: 2 ticks)
    max_attempts: int = 3  # allocations refused before the robot allocates instead
    answer_timeout: float = 1200.0  # simulated seconds to wait for the participant's allocation

    def resolved(self, scenario: dict[str, Any]) -> FetchBuildPlannerSettings:
        """These settings with the scenario's defaults filled in (authority, preference, prefetched,
        sagat_at), checked."""
        mode = self.authority or scenario.get("authority", "autonomous")
        setting = self.preference or scenario.get("preference", "neutral")
        if mode not in AUTHORITY_MODES:
            raise ValueError(f"authority must be one of {AUTHORITY_MODES}, got {mode!r}")
        if setting not in STUDY_PREFERENCES:
            raise ValueError(f"preference must be one of {STUDY_PREFERENCES}, got {setting!r}")
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {self.objective!r}")
        fetched = self.prefetched if self.prefetched is not None else scenario.get("prefetched")
        sagat_at = self.sagat_at if self.sagat_at is not None else scenario.get("sagat_at")
        sagat_ends = self.sagat_ends if self.sagat_ends is not None else bool(scenario.get("sagat_ends", False))
        return msgspec.structs.replace(
            self, authority=mode, preference=setting, prefetched=tuple(str(k) for k in (fetched or ())),
            sagat_at=None if sagat_at is None else float(sagat_at), sagat_ends=sagat_ends)


Channel = Literal["command", "schedule", "session"]


@dataclass(frozen=True)
class Send:
    """One message to publish: on ``command/<member>``, on the team's ``schedule`` or ``session`` key."""

    channel: Channel
    body: Body
    member: str = ""


@dataclass
class Session:
    """What every phase of the loop shares: the settings (resolved), the base problem (the file's, less
    the prefetched kits, with the robot's times), the clock, the engine, and the outbox."""

    settings: FetchBuildPlannerSettings
    base: Problem
    seed: int = 0
    log: logging.Logger = field(default_factory=lambda: logging.getLogger("mixteam.fetchbuild-planner"))
    now: float = 0.0
    dt: float = 1.0
    phase: str = "start"  # start -> asking -> executing -> done
    planner_seconds: list[float] = field(default_factory=list)  # the engine's, wall seconds
    engine_errors: list[str] = field(default_factory=list)
    out: list[Send] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.members: list[str] = list(self.base.members)
        self.subs = {t.id: t for t in self.base.subtasks}
        s = self.settings
        for m in (s.participant, s.robot, s.assistant):
            if m not in self.members:
                raise ValueError(f"{m!r} is not a member of the problem ({', '.join(self.members)})")

    # --- the outbox ----------------------------------------------------------------------------------------
    def command(self, member: str, body: Body) -> None:
        self.out.append(Send("command", body, member))

    def schedule(self, body: Body) -> None:
        self.out.append(Send("schedule", body))

    def end(self, body: SessionEnd) -> None:
        self.out.append(Send("session", body))

    def reject(self, env: Envelope, reason: str) -> None:
        """A Rejection of ``env`` to its sender: nothing changed."""
        self.log.info("rejected %s #%d from %s: %s", env.kind, env.seq, env.sender, reason)
        self.command(env.sender, Rejection(of_sender=env.sender, of_seq=env.seq, of_kind=env.kind, reason=reason))

    def take(self) -> list[Send]:
        out, self.out = self.out, []
        return out

    # --- the engine ----------------------------------------------------------------------------------------
    def solve(self, p: Problem, rescheduling: bool = False, limit: float | None = None) -> EngineResult:
        """The engine's first schedule or a reschedule, within the settings' seconds for it (or ``limit``), or their
        budget of iterations where one is set; an engine failure other than an infeasible problem is logged and
        reported as ProblemError, so the session goes on (the allocation is refused, or relaxed)."""
        ps = self.settings
        limit = limit or (ps.reschedule_seconds if rescheduling else ps.solve_seconds)
        budget = ps.reschedule_iterations if rescheduling else ps.search_iterations
        per = RESCHEDULE_NODES_PER_ITERATION if rescheduling else EXACT_NODES_PER_ITERATION
        # Tercio's 25 iterations are 25 allocation MILPs (~3 s under tercio_workload): a reschedule, which 003 never
        # made, runs RESCHEDULE_TERCIO_ITERATIONS
        tercio = {"iterations": RESCHEDULE_TERCIO_ITERATIONS} if rescheduling else {}
        try:
            if budget is not None:  # work decides, not the clock (the limit only guards against a hang)
                return solve(p, time_limit=max(limit, GUARD_SECONDS), seed=self.seed, search_iterations=budget,
                             nodes_per_iteration=per, **tercio)
            return solve(p, time_limit=limit, seed=self.seed, **tercio)
        except ProblemError:
            raise
        except Exception as e:  # noqa: BLE001 - a solver bug must not end the team's session
            self.log.exception("the engine failed on %s (%s authority)", p.name, p.authority.mode)
            self.engine_errors.append(f"{type(e).__name__}: {e}")
            raise ProblemError(f"the engine failed: {type(e).__name__}: {e}", "engine") from None


__all__ = ["FetchBuildPlannerSettings", "STUDY_PREFERENCES", "Send", "Channel", "Session"]
