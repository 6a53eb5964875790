"""tau_new (000 Fig. 9) as a scheduling instance for the kitting scheduler: the precedence DAG with the
in-progress edges (a member's subtask in progress precedes all its others), ancestors and descendants,
heads and tails raised by each member's own work, the root lower bound (critical path, and the
one-machine bound of each member: 000 eqs. 15-23 relaxed), the robot's V of 000 eqs. 21-22, the
evaluation of fixed member sequences, and the time-reversed instance."""
from __future__ import annotations

from typing import Sequence

from protocols.kitting import HUMAN, PLACE, ScheduledTask

from ..bounds import jackson_preemptive, member_heads_tails, topological_order

EPS = 1e-6


class Instance:
    """Precomputed structure of tau_new: DAG, ancestors, heads, tails, V."""

    def __init__(self, nodes: Sequence[ScheduledTask], robot_must_start: bool) -> None:
        self.nodes = tuple(nodes)
        n = self.n = len(nodes)
        self.d = [float(nd.duration) for nd in nodes]
        self.member = [0 if nd.member == HUMAN else 1 for nd in nodes]
        self.preds: list[set[int]] = [set(nd.preds) for nd in nodes]
        for m in (0, 1):
            prog = [i for i in range(n) if nodes[i].in_progress and self.member[i] == m]
            if len(prog) > 1:
                raise ValueError("a member can have at most one subtask in progress")
            if prog:  # everything else of that member comes after the one in progress, but what takes no time:
                # an assignment (zero seconds, Appendix B) can go out now, while the robot's arm is busy
                for j in range(n):
                    if self.member[j] == m and j != prog[0] and self.d[j] > EPS:
                        self.preds[j].add(prog[0])
        self.in_progress = [nd.in_progress for nd in nodes]
        self.topo = self._toposort()
        self.succs: list[set[int]] = [set() for _ in range(n)]
        for j in range(n):
            for i in self.preds[j]:
                self.succs[i].add(j)
        self._closure()
        robot_busy = any(self.in_progress[i] and self.member[i] == 1 for i in range(n))
        # 000 Appendix B: V holds "all feasible subtasks in tau_robot that the robot can immediately perform by
        # placing the blocks on the shared area": the robot's placements (R1 / R4) free to start now, never an
        # assignment (R2) or a fix (R3). With no such placement V is empty and eqs. 21-22 do not apply (as
        # printed, sum b <= |V| - 1 = -1 would make the schedule infeasible).
        self.V = (
            [i for i in range(n) if self.member[i] == 1 and not self.preds[i] and nodes[i].kind == PLACE]
            if robot_must_start and not robot_busy
            else []
        )
        # zero-time robot subtasks free to start (an assignment, zero seconds as Appendix B assumes): with eqs.
        # 21-22 they may come before the V node, at time 0. Putting them first never delays anything (they take
        # no robot time and only release their successors), so the search puts them there (dominance).
        self.Z0 = [i for i in range(n) if self.V and self.member[i] == 1 and not self.preds[i]
                   and self.d[i] <= EPS and i not in self.V]
        self._vset, self._z0set = set(self.V), set(self.Z0)
        self._heads_tails()

    def _toposort(self) -> list[int]:
        succ: list[list[int]] = [[] for _ in range(self.n)]
        for j, ps in enumerate(self.preds):
            for i in ps:
                succ[i].append(j)
        order = topological_order(succ)
        if len(order) != self.n:
            raise ValueError("tau_new precedence graph has a cycle")
        return order

    def _closure(self) -> None:
        n = self.n
        anc = [0] * n
        for j in self.topo:
            a = 0
            for i in self.preds[j]:
                a |= anc[i] | (1 << i)
            anc[j] = a
        desc = [0] * n
        for i in reversed(self.topo):
            dsc = 0
            for j in self.succs[i]:
                dsc |= desc[j] | (1 << j)
            desc[i] = dsc
        self.anc, self.desc = anc, desc

    def comparable(self, i: int, j: int) -> bool:
        return bool((self.anc[j] >> i) & 1 or (self.anc[i] >> j) & 1)

    def _heads_tails(self) -> None:
        n, d, mem = self.n, self.d, self.member
        head, tail = member_heads_tails(self.topo, self.preds, self.succs, self.anc, self.desc, d, mem,
                                        self.in_progress)
        self.head, self.tail = head, tail
        lb = max((head[i] + d[i] + tail[i] for i in range(n)), default=0.0)
        for m in (0, 1):
            jobs = [(head[i], d[i], tail[i]) for i in range(n) if mem[i] == m]
            if jobs:
                lb = max(lb, jackson_preemptive(jobs))
        self.lb = lb

    # -- evaluation of member sequences ------------------------------------------------------------------
    def evaluate(self, seqs: Sequence[Sequence[int]]) -> tuple[float, list[float]] | None:
        """Earliest starts for fixed member sequences (semi-active schedule); None if they contradict precedence."""
        n, d = self.n, self.d
        prev_on = [-1] * n
        for seq in seqs:
            for a, b in zip(seq, seq[1:]):
                prev_on[b] = a
        if self.V:  # eqs. 21-22: the robot's first subtask that takes time is one of V (the Z0 ones at 0 before)
            first = next((i for i in seqs[1] if i not in self._z0set), None)
            if first is None or first not in self._vset:
                return None
        indeg = [len(self.preds[j]) + (1 if prev_on[j] >= 0 and prev_on[j] not in self.preds[j] else 0)
                 for j in range(n)]
        next_on = [-1] * n
        for j in range(n):
            if prev_on[j] >= 0:
                next_on[prev_on[j]] = j
        start = [0.0] * n
        stack = [j for j in range(n) if indeg[j] == 0]
        done = 0
        while stack:
            i = stack.pop()
            done += 1
            f = start[i] + d[i]
            for j in self.succs[i]:
                if start[j] < f:
                    start[j] = f
                indeg[j] -= 1
                if indeg[j] == 0:
                    stack.append(j)
            j = next_on[i]
            if j >= 0 and i not in self.preds[j]:
                if start[j] < f:
                    start[j] = f
                indeg[j] -= 1
                if indeg[j] == 0:
                    stack.append(j)
        if done != n:
            return None
        return max((start[i] + d[i] for i in range(n)), default=0.0), start


def reversed_instance(inst: Instance, last: int | None) -> Instance:
    """The time-reversed problem: every edge (the in-progress ones included) turned round, so that a schedule
    of makespan C maps to one of makespan C (s'_i = C - f_i). A node that must be first on its member (in
    progress, or ``last``: the robot's V node of eqs. 21-22 chosen to start at 0) must be last there; the zero-time
    ones that precede the V node (``inst.Z0``) come after it."""
    n = inst.n
    preds = [set(inst.succs[i]) for i in range(n)]
    if last is not None:
        m = inst.member[last]
        z0 = set(inst.Z0)
        for j in range(n):
            if j != last and inst.member[j] == m:
                (preds[j] if j in z0 else preds[last]).add(last if j in z0 else j)
    rnodes = tuple(ScheduledTask(nd.kind, nd.subtask, nd.member, nd.duration, tuple(sorted(preds[i])), False)
                   for i, nd in enumerate(inst.nodes))
    return Instance(rnodes, robot_must_start=False)
