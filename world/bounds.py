"""Cheap lower bounds on signed distances, so the zone monitors ask FCL only where the answer could change.

Every shape lies within a sphere about its centre (``radius``), and a signed distance is 1-Lipschitz in the point,
so (distance from the centre) - radius is a lower bound on the shape's signed distance to an axis-aligned box
(``box_gap``) or, with both radii, to another shape. A monitor queries FCL in the order of these bounds and stops
once the next bound cannot beat what it has: its answers are FCL's, as if it had queried every shape.
"""
from __future__ import annotations

import math

import fcl

SLACK = 1e-6  # m: FCL's GJK distance may fall short of the true distance by its tolerance; bounds keep clear of it


def radius(shape) -> float:
    """The radius of a sphere about a ``world.robots.fetch.Shape``'s centre that holds it."""
    if shape.kind == "box":
        return math.hypot(*shape.size)
    r, h = shape.size
    return h + r if shape.kind == "capsule" else math.hypot(h, r)


def box_gap(c, lo, hi) -> float:
    """Signed distance from point ``c`` to the axis-aligned box [lo, hi] (negative inside)."""
    dx = max(lo[0] - c[0], 0.0, c[0] - hi[0])
    dy = max(lo[1] - c[1], 0.0, c[1] - hi[1])
    dz = max(lo[2] - c[2], 0.0, c[2] - hi[2])
    if dx or dy or dz:
        return math.sqrt(dx * dx + dy * dy + dz * dz)
    return -min(c[0] - lo[0], hi[0] - c[0], c[1] - lo[1], hi[1] - c[1], c[2] - lo[2], hi[2] - c[2])


def least(candidates, exact, stop: float = -math.inf):
    """The least exact value over ``candidates`` ((lower bound, key) pairs), calling ``exact(key)`` in the order
    of the bounds until the next bound is at least the least so far and at least ``stop``; keys whose bound is
    below ``stop`` are always queried. Returns (least, key of the least, [(value, key) of every query])."""
    best, best_key, seen = math.inf, None, []
    for lb, key in sorted(candidates, key=lambda c: c[0]):
        if lb - SLACK >= best and lb - SLACK >= stop:
            break
        d = exact(key)
        seen.append((d, key))
        if d < best or (d == best and key < best_key):  # ties go to the first key, as a query of every key gives
            best, best_key = d, key
    return best, best_key, seen


class Posed:
    """An FCL object, set to its pose (q wxyz, p) the first time a query needs it: a check poses a part at most once,
    and only if a bound could not settle the answer."""

    __slots__ = ("obj", "q", "p", "done")

    def __init__(self, obj, q, p):
        self.obj, self.q, self.p, self.done = obj, q, p, False

    def __call__(self):
        if not self.done:
            self.obj.setTransform(fcl.Transform(self.q, self.p))
            self.done = True
        return self.obj
