"""How a simulated member of the fetch/build team behaves (001, 003): its pace, when it reacts, what it
prefers, how it allocates, how long each decision takes, what it notices and how it forgets.

These describe behaviour, never an outcome of a study. Decision times come out of a model of deciding
(``agents.fetchbuild.deciding``): the decisions the authority mode asks for, each timed by the
keystroke-level model's mental preparation, the Hick-Hyman law in its number of options, weighing each
option and writing the answer down, after reading the problem. What the participant answers in the SAGAT
probe comes out of what it decided, did and noticed, through a memory that fades
(``agents.fetchbuild.memory``: ACT-R's base-level activation). ``PARAMETERS`` says for every field what it
means and where its value comes from."""
from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import msgspec

from ..personas import load_presets, preset


class FetchBuildPersona(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str = "custom"
    description: str = ""
    role: Literal["participant", "assistant"] = "participant"
    pace: float = 0.5
    pace_sd: float = 0.2
    reaction_s: float = 0.0
    prefers: Literal["fetch", "build"] = "build"
    # how it allocates
    manual_strategy: Literal["weigh", "rotate"] = "weigh"
    allocation_noise: float = 0.5
    couple: float = 0.5
    semi_share: float = 0.4
    # how long each decision takes (agents.fetchbuild.deciding)
    read_s: float = 0.5
    prepare_s: float = 1.35
    choice_bit_s: float = 0.15
    weigh_s: float = 2.0
    write_s: float = 3.0
    decision_cv: float = 0.3
    # what it notices and how it forgets (agents.fetchbuild.memory), and its SAGAT answers
    notice_idle: float = 0.9
    notice_busy: float = 0.5
    memory_decay: float = 0.5
    recall_threshold: float = -2.5
    recall_noise: float = 0.4
    false_alarm: float = 0.1
    overrun: float = 0.0
    overrun_factor: float = 1.4

    def __post_init__(self) -> None:
        for f in ("pace", "allocation_noise", "couple", "semi_share", "notice_idle", "notice_busy", "false_alarm",
                  "overrun"):
            v = getattr(self, f)
            if not 0.0 <= v <= 1.0:
                raise ValueError(f"persona {self.name}: {f} must be within [0, 1], got {v}")
        for f in ("pace_sd", "reaction_s", "read_s", "prepare_s", "choice_bit_s", "weigh_s", "write_s",
                  "decision_cv", "memory_decay"):
            if getattr(self, f) < 0:
                raise ValueError(f"persona {self.name}: {f} must be >= 0")
        if self.recall_noise <= 0:
            raise ValueError(f"persona {self.name}: recall_noise must be > 0")
        if self.overrun_factor < 1.0:
            raise ValueError(f"persona {self.name}: overrun_factor must be >= 1")


# Every field: (what it means, where its value comes from: "paper" | "literature" | "measured" | "choice",
# the section, citation or reason). Preset values (deploy/fetchbuild-personas.toml) differ per persona;
# the source says where the defaults and the presets' values come from. tests/test_explain.py checks that
# every field has an entry.
PARAMETERS: dict[str, tuple[str, str, str]] = {
    "name": ("the preset's name", "choice", "a label"),
    "description": ("what the preset is meant to be", "choice", "a label"),
    "role": ("participant (allocates when asked, answers SAGAT) or assistant (the confederate, never allocates)",
             "paper", "003 IV.B, IV.H: a subject and a confederate human assistant at a nearly constant speed"),
    "pace": ("where in [lb, ub] a subtask's duration falls (0 = lower bound, 1 = upper bound = training time); "
             "the same in every trial: a simulated participant does not learn, so the study has no learning effect "
             "for its counterbalancing to cancel (003 IV.B: third trials 519 s against first 585 s)",
             "choice", "the papers give no spread of the members' times; 003 IV.E sets lb 25% below training; "
                       "every persona's training times are the problem file's, not measured in a training round"),
    "pace_sd": ("spread of pace, drawn per subtask from N(pace, pace_sd)", "choice", "no spread is published"),
    "reaction_s": ("seconds after the start of its window before the member starts (clipped to the window)",
                   "choice", "the papers give no reaction time to a dispatch"),
    "prefers": ("the kind of work the participant says it prefers (fetch | build)", "paper",
                "001 6.2.2: 14 of 18 participants (78%) preferred building; presets mostly build"),
    "manual_strategy": ("manual allocation: weigh (each subtask, every capable member's load and time) or "
                        "rotate (each subtask to the next capable member in turn, nothing weighed)", "choice",
                        "two ways of allocating; 003 IV.G only says subjects were told to allocate quickly "
                        "and efficiently"),
    "allocation_noise": ("how far the allocation strays from balancing the expected work (0: balances like the "
                         "robot, 1: almost at random)", "choice", "no published measure of allocation quality"),
    "couple": ("chance (manual) to give a kit's build to whoever it had fetch the kit, without weighing it",
               "choice", "a shortcut people take; not measured in the papers"),
    "semi_share": ("share of the team's work the participant takes for itself (semi-autonomous)", "choice",
                   "003 does not report how much work subjects took"),
    "read_s": ("seconds to read one cell of the table of expected times (003 IV.F: each agent's time for each "
               "subtask), once per allocation asked for; manual reads every cell, semi its own column",
               "choice", "about a fixation and the encoding of a number; not taken from a paper"),
    "prepare_s": ("mental preparation before each decision: the M operator of the keystroke-level model",
                  "literature", "Card, Moran & Newell (1980), CACM 23(7): M = 1.35 s"),
    "choice_bit_s": ("seconds per bit of choosing among n options, b log2(n + 1): the Hick-Hyman law", "literature",
                     "Hick (1952), Hyman (1953); 150 ms/bit as in Card, Moran & Newell (1983), the Model Human "
                     "Processor's I_C"),
    "weigh_s": ("seconds to weigh one option: take its expected time and add it to that member's running load",
                "choice", "of the order of a mental addition of two- and three-digit numbers; not from a paper"),
    "write_s": ("seconds to write one assignment down (003 IV.F: on a sheet of paper)", "choice",
                "a short handwritten entry; not from a paper"),
    "decision_cv": ("coefficient of variation of each of those times (lognormal, drawn per operation)", "choice",
                    "people's operation times vary; no published spread for these operations"),
    "notice_idle": ("chance to take in another member's start or finish, or a displayed schedule entry, while "
                    "not working", "choice", "001 3.1.3 measures what participants recall, not what they saw"),
    "notice_busy": ("the same while working on a subtask of its own", "choice", "attention is divided while "
                    "working; the share is not measured in the papers"),
    "memory_decay": ("d of ACT-R's base-level activation B = ln(sum_j t_j^-d) over the times t_j since each "
                     "presentation of a fact", "literature",
                     "Anderson & Lebiere (1998), The Atomic Components of Thought: d = 0.5, ACT-R's default"),
    "recall_threshold": ("tau: the activation at which a fact is recalled half of the time; "
                         "P(recall) = 1 / (1 + exp(-(B - tau) / s))", "choice",
                         "the retrieval equation is ACT-R's (Anderson, Bothell, Lebiere & Matessa 1998); "
                         "tau is fitted per task in ACT-R, here chosen (a fact seen once 3 minutes ago: ~0.4)"),
    "recall_noise": ("s: the activation noise of that retrieval equation", "choice",
                     "ACT-R models use values of a few tenths; chosen"),
    "false_alarm": ("chance per team member and question to report a task that is not right", "choice",
                    "001 reports scores, not their false alarms"),
    "overrun": ("chance that a subtask runs past its upper bound", "choice", "no overrun rate is published"),
    "overrun_factor": ("by how much an overrun runs past the upper bound (x ub)", "choice",
                       "no overrun size is published"),
}


def load_fetchbuild_personas(path: str | Path) -> dict[str, FetchBuildPersona]:
    return load_presets(path, FetchBuildPersona, "fetch/build personas")


def fetchbuild_persona(name: str, overrides: dict[str, Any] | None, path: str | Path) -> FetchBuildPersona:
    return preset(name, overrides, path, FetchBuildPersona, "fetch/build persona")
