"""What every constant of the kitting planner means and where its value comes from (000): the planner
peer's settings (a team file's ``[peers.params]``), the planner's parameters and their parts (the
estimator's, the allocation's, the scheduler's) and the scenario's nominal timing. Each entry is
(meaning, source, where), source one of "paper" (000 with its section), "literature", "measured" (ours) or
"choice" (ours). tests/test_explain.py checks that every field of each class named here has an entry (and
nothing else has), so a new constant cannot go unexplained; ``mixteam study deploy/kitting-study.toml
--explain`` shows the table with the values a study's team runs with."""
from __future__ import annotations

_SOLVER = "a solver setting of ours; 000 IV.B only says the solver had a time limit and a warm start"

PARAMETERS: dict[str, dict[str, tuple[str, str, str]]] = {
    "planner.kitting.peer.PlannerSettings": {
        "human": ("the human member's name in the team", "choice", "a label"),
        "robot": ("the robot member's name in the team", "choice", "a label"),
        "pattern": ("the colors of the twenty spots; default the scenario's pattern (A-D)", "paper",
                    "000 IV.A: patterns A-D (the study runs B, C, D)"),
        "timing": ("the nominal durations (below); the launcher fills them from the lab's motions", "measured",
                   "with a world: the lab's motions (ours); without: the nominal timing below"),
        "lockstep_nodes": ("branch-and-bound nodes per MILP in lockstep runs (a deterministic budget instead of "
                           "a time limit)", "choice", "so that lockstep records do not depend on the machine"),
    },
    "protocols.kitting.KittingTiming": {
        "human_speed_mps": ("the human's walking speed", "paper", "000 IV.B: the average human walking speed, 1.3 m/s"),
        "human_distance_m": ("round trip shared area -> table -> shared area, near / far table", "choice",
                             "placeholders (2 m, 6 m) until the lab's layout gives them"),
        "human_handling_s": ("pick, scan the marker on the tablet, place", "choice", "000 gives no handling time"),
        "robot_duration_s": ("the robot's pick and place from its near / far table", "choice",
                             "000 IV.B measured these and used the average, but gives no values; 25 s / 45 s "
                             "(the robot is slower than the human, 000 V.A); a world gives its own"),
        "assign_s": ("the robot's time to assign a subtask through the GUI", "choice",
                     "000 Appendix B assumes zero; 1 s so the assignment is a visible action"),
        "fix_s": ("the robot's time to return a wrong block to the conveyor", "choice", "000 gives no value"),
    },
    "planner.kitting.planner.PlannerParams": {
        "timing": ("the scenario's durations (KittingTiming)", "measured", "as PlannerSettings.timing"),
        "belief": ("the estimator's constants (BeliefParams)", "paper", "000 IV.B, Appendix C"),
        "allocation": ("the allocation's constants (AllocationParams)", "paper", "000 eqs. 10-14"),
        "schedule": ("the scheduler's settings (ScheduleParams)", "choice", _SOLVER),
        "max_allocation_attempts": ("allocations tried (each excluded by a no-good cut) before the step gives up",
                                    "choice", "000 eqs. 1-4 exclude infeasible allocations; the number is ours"),
        "schedule_assign_s": ("the robot's time for an assignment (R2) in the schedule of tau_new; None: the "
                              "timing's assign_s", "paper", "000 Appendix B assumes zero"),
    },
    "planner.kitting.belief.BeliefParams": {
        "k": ("length of the action history the human policy is computed from", "paper",
              "000 IV.B (bounded memory, after [39]) and V.B.1: a 3-step history"),
        "alpha": ("weight of F1 (assigning to the robot) in eq. 25; must be > 1", "choice",
                  "000 Appendix C requires alpha > 1 and gives no value"),
        "sigma": ("scale of the skew-normal transition of eq. 26", "choice", "one grid step; 000 gives no value"),
        "beta_1": ("skewness of eq. 26 after an error (alpha_e moves up)", "choice", "000 gives no value"),
        "beta_2": ("skewness of eq. 26 after a correct action (alpha_e moves down)", "choice", "000 gives no value"),
        "prior_p_follow": ("the prior of alpha_f: b(i; 10, p)", "paper", "000 IV.B: p = 0.7"),
        "prior_p_error": ("the prior of alpha_e: b(i; 10, p)", "paper", "000 IV.B: p = 0.1"),
    },
    "planner.kitting.belief": {
        "GRID": ("the values alpha_f and alpha_e take, W = (0, 0.1, ..., 1)", "paper", "000 IV.B: steps of 0.1"),
    },
    "planner.kitting.allocation.AllocationParams": {
        "c_f": ("eq. 10: cost of giving a subtask to a human who prefers to lead", "choice",
                "000 gives no value; 30 s, about three far-table trips of the human"),
        "c_e": ("eq. 10: cost of the robot doing a subtask the human could be guided through", "choice",
                "000 gives no value"),
        "c_v": ("eq. 10: cost of moving a subtask already allocated to the other member", "choice",
                "000 gives no value"),
        "tie_break": ("weight of the total cost in the objective, below any min-max difference", "choice",
                      "picks among min-max-optimal allocations; not in 000"),
        "time_limit_s": ("the allocation MILP's time limit (HiGHS)", "choice", _SOLVER),
        "node_limit": ("the MILP's node limit instead (lockstep: the planner peer's lockstep_nodes)", "choice",
                       "so that lockstep runs do not depend on the machine"),
        "symmetry_breaking": ("order identical subtasks (q_a >= q_b) unless no-good cuts are present", "choice",
                              "a solver setting; keeps an optimal allocation"),
    },
    "planner.kitting.scheduling.ScheduleParams": {
        "time_limit_s": ("the scheduler's time limit", "choice", _SOLVER),
        "node_limit": ("its node budget instead (lockstep: the planner peer's lockstep_nodes)", "choice",
                       "so that lockstep runs do not depend on the machine"),
        "heuristic_restarts": ("random priority weightings of the list scheduler besides the fixed ones", "choice",
                               "a solver setting"),
        "local_search_passes": ("local-search passes over the list schedules", "choice", "a solver setting"),
        "perturbation_iters": ("priority-space search steps after the list schedules", "choice", "a solver setting"),
        "seed": ("seed of the heuristic's random weightings", "choice", "a solver setting"),
        "use_bnb": ("run the exact branch and bound before the MILP", "choice", "a solver setting"),
        "bnb_nodes_per_limit_node": ("branch-and-bound search nodes per node of node_limit", "choice",
                                     "a solver setting"),
        "bnb_forward_probe": ("share of the search budget for a short forward search first", "choice",
                              "a solver setting"),
        "bnb_reverse_share": ("share of the rest for the time-reversed problem", "choice", "a solver setting"),
        "milp_fallback": ("the HiGHS MILP on the time the branch and bound leaves (not with a node budget)",
                          "choice", "a solver setting"),
    },
}

__all__ = ["PARAMETERS"]
