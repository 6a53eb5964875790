"""The human's walks in the kitting lab (000 IV.B): straight legs at 1.3 m/s between its standing points.

The avatar walks between its standing points (at its tables, at the shared table in front of each workspace, at
the conveyor's end) in straight lines at constant speed, or through one other standing point where the straight
line would cross a table, so a walk lasts exactly path length / speed. Picking up or putting down a block takes
the lab's fixed handling times (``pick_s``, ``place_s``), so a human task lasts

    walking time (round trip shared table -> table -> shared table) + pick_s + place_s.
"""

from __future__ import annotations

import math

from world.kitting.lab import N_WORKSPACES, SPOTS_PER_WORKSPACE, Lab


def obstacles(lab: Lab) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """(centre, size) of every box the avatar must walk around: tables, the shared table, the conveyor."""
    out = [(t.center, t.size) for t in lab.tables] + [(lab.shared_table.center, lab.shared_table.size)]
    cv = lab.conveyor
    d = cv.direction()
    size = (abs(d[0]) * cv.length() + abs(d[1]) * cv.width, abs(d[1]) * cv.length() + abs(d[0]) * cv.width)
    out.append((cv.center(), size))
    return out


def segment_clear(lab: Lab, a, b, radius: float, samples: int = 60) -> bool:
    """Does a disc of ``radius`` moving straight from ``a`` to ``b`` stay off every obstacle?"""
    obs = obstacles(lab)
    n = max(2, int(math.dist(a, b) / 0.05) + 1, samples)
    for k in range(n + 1):
        f = k / n
        x, y = a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
        for c, sz in obs:
            dx = max(abs(x - c[0]) - sz[0] / 2, 0.0)
            dy = max(abs(y - c[1]) - sz[1] / 2, 0.0)
            if dx * dx + dy * dy < radius * radius - 1e-12:
                return False
    return True


def waypoints(lab: Lab) -> list[tuple[float, float]]:
    """The human's standing points: at each workspace, at each of its tables, at the conveyor's end."""
    st = lab.shared_table
    pts = [st.human_stand(w * SPOTS_PER_WORKSPACE + 1) for w in range(N_WORKSPACES)]
    pts += [(t.standoff().x, t.standoff().y) for t in lab.tables_of("human")]
    pts.append(tuple(lab.conveyor.human_stand))
    return pts


def plan_path(lab: Lab, a, b) -> list[tuple[float, float]]:
    """Straight from ``a`` to ``b`` when that is clear, else the shortest clear path through one standing point."""
    a, b = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
    r = lab.human.radius
    if segment_clear(lab, a, b, r):
        return [a, b]
    best = None
    for w in waypoints(lab):
        if segment_clear(lab, a, w, r) and segment_clear(lab, w, b, r):
            length = math.dist(a, w) + math.dist(w, b)
            if best is None or length < best[0]:
                best = (length, [a, w, b])
    if best is None:
        raise ValueError(f"no clear walking path from {a} to {b}")
    return best[1]


def path_length(path) -> float:
    return sum(math.dist(a, b) for a, b in zip(path, path[1:]))


def walk_time(lab: Lab, a, b) -> float:
    """Seconds to walk from ``a`` to ``b`` along the planned path at the lab's walking speed."""
    return path_length(plan_path(lab, a, b)) / lab.human.speed


def human_task_durations(lab: Lab) -> dict:
    """The human's nominal placement durations (s) from its near / far table, averaged over the four
    workspaces: round trip from the workspace's standing point to the table's standing point at 1.3 m/s,
    plus the handling time (pick_s + place_s). Also the one-way walking distances."""
    st = lab.shared_table
    out: dict = {}
    for prox in ("near", "far"):
        table = next(t for t in lab.tables_of("human") if t.proximity == prox)
        p = table.standoff()
        dists = [path_length(plan_path(lab, st.human_stand(w * SPOTS_PER_WORKSPACE + 1), (p.x, p.y)))
                 for w in range(N_WORKSPACES)]
        mean = sum(dists) / len(dists)
        out[f"place_{prox}_s"] = 2 * mean / lab.human.speed + lab.human.handling_s
        out[f"walk_{prox}_m"] = mean
    out["handling_s"] = lab.human.handling_s
    out["speed_mps"] = lab.human.speed
    return out
