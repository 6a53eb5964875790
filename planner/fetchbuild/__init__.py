"""The fetch/build planner (001 sections 3-6, 003 III-IV): a pure decision loop behind a thin peer.

    settings.py    the planner's parameters; the session context its phases share (clock, engine, outbox)
    problem.py     the problem's transforms: prefetched kits, the PR2's fetch times, the dispatch handoff
    allocation.py  allocation by decision authority (001 5.1, 003 III.A) and preference (001 5.2)
    dispatch.py    dispatch with start windows and rescheduling (003 IV.F)
    probe.py       the SAGAT probe (001 section 3.1.3)
    measures.py    the objective measures of 003 IV.I (pure functions of the executed record)
    summary.py     the session's end: the measures and the SA score
    loop.py        the loop that composes them: decoded messages and the clock in, what to publish out
    peer.py        the team member (kind "fetchbuild-planner")
"""
