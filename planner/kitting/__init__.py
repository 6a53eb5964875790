"""The kitting planner (000): the belief over the human (000 eqs. 24-27), the allocation MILP (000 eqs. 11-14),
the schedule of tau_new (000 eqs. 15-23) by branch and bound and MILP, Algorithm 1 as a pure decision loop
(``loop.KittingLoop``) and the thin peer around it (``peer.PlannerPeer``)."""
