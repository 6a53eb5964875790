"""Independent feasibility checker for schedules of tau_new (used by the planner tests)."""

from __future__ import annotations

TOL = 1e-6


def check_schedule(nodes, entries, robot_must_start: bool) -> float:
    """Assert that ``entries`` (aligned with ``nodes``) is a feasible schedule; return its makespan."""
    assert len(entries) == len(nodes)
    for nd, e in zip(nodes, entries):
        assert (e.kind, e.subtask, e.member) == (nd.kind, nd.subtask, nd.member)
        assert e.start >= -TOL
        assert abs(e.finish - e.start - nd.duration) <= TOL, "duration"  # eq. 8
        if nd.in_progress:
            assert abs(e.start) <= TOL, "a subtask in progress starts now"
        for p in nd.preds:  # eq. 16
            assert entries[p].finish <= e.start + TOL, f"precedence {nodes[p].key} -> {nd.key}"
    for member in ("human", "robot"):  # eqs. 17-20: one subtask at a time
        mine = sorted((e.start, e.finish, k) for k, e in enumerate(entries) if e.member == member)
        for (s1, f1, a), (s2, f2, b) in zip(mine, mine[1:]):
            assert f1 <= s2 + TOL, f"overlap on {member}: {nodes[a].key} and {nodes[b].key}"
        busy = [k for k, nd in enumerate(nodes) if nd.in_progress and nd.member == member]
        for k in busy:
            assert all(entries[j].start >= entries[k].finish - TOL
                       or (nd.duration <= TOL and entries[j].finish <= entries[k].start + TOL)  # zero time, now
                       for j, nd in enumerate(nodes)
                       if nd.member == member and j != k), "the member finishes its current subtask first"
    robot_busy = any(nd.in_progress and nd.member == "robot" for nd in nodes)
    # eqs. 21-22: V holds the robot's placements free to start now (000 Appendix B: "by placing the blocks")
    v = [k for k, nd in enumerate(nodes) if nd.member == "robot" and not nd.preds and nd.kind == "place"]
    if robot_must_start and not robot_busy and v:
        assert any(abs(entries[k].start) <= TOL for k in v), "the robot starts placing a block at once"
    return max((e.finish for e in entries), default=0.0)
