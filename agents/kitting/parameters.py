"""What every field of the kitting persona (``agents.kitting.persona.KittingPersona``, presets in
deploy/personas.toml) means and where its value comes from: (meaning, source, where), source one of
"paper" (000 with its section), "literature", "measured" (ours) or "choice" (ours). The presets' values
differ per persona; the source says where they come from. tests/test_explain.py checks that every field
of the persona has an entry here (and nothing else has), so a new field cannot go unexplained;
``mixteam study deploy/kitting-study.toml --explain`` shows the table."""
from __future__ import annotations

PARAMETERS: dict[str, dict[str, tuple[str, str, str]]] = {
    "agents.kitting.persona.KittingPersona": {
        "name": ("the preset's name", "choice", "a label"),
        "description": ("what the preset is meant to be", "choice", "a label"),
        "follow": ("chance to perform a subtask the robot assigned (H4) rather than reject it (H6)", "choice",
                   "000 V.A.3 gives the groups (lead, collaborative-lead, collaborative-follow, follow) from the "
                   "interviews, not rates; each preset's value is ours"),
        "assign": ("chance to assign a free spot to the robot (H2) when deciding what to do", "choice",
                   "000 V.A.3 describes leaders handing the robot work; the rates are ours"),
        "wait_for_robot": ("chance to wait for the robot's assignment instead of taking a spot oneself", "choice",
                           "000 V.A.3 describes followers waiting for the robot; the rates are ours"),
        "recall": ("chance to recall the right color of a partially known spot (two colors on the sheet)",
                   "choice", "000 IV.A designs the partially known spots (patterns B2, C2, D2); the recall rate is not reported"),
        "slip": ("chance of a wrong color on a fully known spot", "choice", "000 does not report slip rates"),
        "fatigue_follow": ("rise of follow (and of waiting) per simulated minute: tiring leaders follow more",
                           "choice", "000 I names fatigue as a reason preferences change; no rate is given"),
        "late_drop_at": ("share of the twenty spots placed after which performance drops; 1 = never", "choice",
                         "the case of 000 V.C.4 (Fig. 15h), mistakes near the end; the share is ours"),
        "late_recall": ("recall after the drop", "choice", "000 V.C.4 (Fig. 15h) gives no rate"),
        "defer_unsure": ("chance to leave a partially known spot for the robot to assign, taking a sure one or "
                         "waiting instead", "choice",
                         "000 V.A.5 and V.C.2 (Fig. 15c-d): people unsure of Pattern B let the robot assign; "
                         "the chance is ours"),
    },
}

__all__ = ["PARAMETERS"]
