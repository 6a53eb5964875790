"""What every constant of the fetch/build planner means and where its value comes from (001, 003): the
planner peer's settings (``settings.FetchBuildPlannerSettings``, a team file's ``[peers.params]``) and the
module constants it runs with. Each entry is (meaning, source, where), source one of "paper" (001 or 003
with its section), "literature", "measured" (ours) or "choice" (ours). tests/test_explain.py checks that
every field of the settings has an entry (and nothing else has), so a new setting cannot go unexplained;
``mixteam study deploy/fetchbuild-study.toml --explain`` shows the table with a study's values."""
from __future__ import annotations

PARAMETERS: dict[str, dict[str, tuple[str, str, str]]] = {
    "planner.fetchbuild.settings.FetchBuildPlannerSettings": {
        "problem": ("the team's problem file (003 eqs. 1-12)", "choice",
                    "deploy/problems/fetchbuild.json: the papers give no durations; the file's note says how they "
                    "were chosen (the subject's lower bound 25% below training, 003 IV.E)"),
        "participant": ("the participant member's name", "choice", "a label"),
        "robot": ("the robot member's name (the PR2 of 003 IV.B: fetches only)", "choice", "a label"),
        "assistant": ("the confederate assistant's name (003 IV.B)", "choice", "a label"),
        "authority": ("who allocates: manual, semi or autonomous; default the scenario's, else autonomous",
                      "paper", "003 III.A, 001 3.1.1: the independent variable"),
        "preference": ("how the robot treats the participant's fetch-or-build preference: positive, neutral or "
                       "negative; default the scenario's, else neutral", "paper", "001 5.2"),
        "prefers": ("the participant's preferred kind when known without asking", "paper",
                    "001 6.2.2: participants were asked at the start of each condition"),
        "prefetched": ("kits fetched before the session", "paper",
                       "001 3.1.3: the SA experiment began with kits A and D fetched; 003 fetched none"),
        "sagat_at": ("the SAGAT freeze, s into execution; None: no probe", "paper",
                     "001 6.2.1: at approximately 200 s into task execution"),
        "sagat_ends": ("the session ends once the SAGAT answers are scored (default: the scenario's, else it runs on)",
                       "paper", "001 6.2.1: the experiment concluded following administration of the questionnaire"),
        "robot_seconds": ("the PR2's fetch times", "measured", "with a world: the lab's motions (ours); without: "
                          "the problem file's"),
        "robot_seconds_from": ("where robot_seconds came from (the lab file), for the summary", "choice", "a label"),
        "objective": ("the engine's objective: max_workload (the least largest amount of work given to any one "
                      "agent, then the least makespan at it), tercio_workload (25 allocations in that order, the "
                      "least makespan kept) or makespan", "paper", "003 IV.D eq. 12: max_workload, the default; "
                      "tercio_workload is 003 IV.E's 25 Tercio iterations as run; makespan the engine's other "
                      "objective"),
        "solve_seconds": ("the engine's time limit for the first schedule (it stops once proven)", "choice",
                          "003 IV.E ran Tercio for 25 iterations; our engine's limit is ours"),
        "reschedule_seconds": ("the engine's time limit for a reschedule", "choice", "003 does not reschedule"),
        "search_iterations": ("the engine's search budget in iterations (set to LOCKSTEP_ITERATIONS = 2000 in lockstep, "
                              "so that a record does not depend on the machine); None: the time limits decide",
                              "choice", "about 0.1-0.2 s of search on this machine; measured, not tuned"),
        "reschedule_iterations": ("the engine's search budget for a reschedule (LOCKSTEP_RESCHEDULE_ITERATIONS = 250 "
                                  "in lockstep); None: reschedule_seconds decides", "choice",
                                  "a reschedule answers a failure while the team waits: about 0.3 s here, as "
                                  "reschedule_seconds (2000 took up to 4 s after an early kill)"),
        "dispatch_slack": ("seconds beyond the promised makespan the flexible schedule may use", "choice",
                           "003 IV.E: a flexible, dispatchable schedule [24]; the slack is ours"),
        "overrun_margin": ("share of its upper bound a member past it is expected to need more", "choice",
                           "not in the papers"),
        "duration_slack": ("s added to every upper bound (a world body's start and end lag a tick each)", "choice",
                           "for the simulated bodies; not in the papers"),
        "handoff_seconds": ("s each subtask is planned longer for dispatch latency; None: two ticks", "choice",
                            "003 IV.F: members acknowledge starts and finishes by message; the latency is ours"),
        "max_attempts": ("allocations refused before the robot allocates instead", "choice", "not in the papers"),
        "answer_timeout": ("simulated seconds to wait for the participant's allocation", "choice",
                           "not in the papers"),
    },
    "planner.fetchbuild.probe": {
        "ANSWER_GRACE": ("simulated seconds the session's end waits for the SAGAT answers", "choice",
                         "not in the papers"),
    },
}

__all__ = ["PARAMETERS"]
