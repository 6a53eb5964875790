"""A scripted kitting session in physics, timed:
``python -m world.kitting.session --lab deploy/scenarios/kitting-lab.toml [--seed N]``.

Twenty placements on the four workspaces (human: W1 and W2, robot: W3 and W4, each workspace in spot order), one
wrong human block that the robot sends back on the conveyor and the human replaces. Prints the simulated time,
the wall time and the real-time factor, and checks the final spot contents against the pattern.
"""

from __future__ import annotations

import argparse
import time

from protocols.events import BlockDelivered, BlockPlaced, LightChanged
from world.kitting.lab import Lab, load_lab
from world.kitting.world import KittingWorld

PATTERN = ("green", "orange", "pink", "blue", "green",
           "orange", "green", "blue", "pink", "orange",
           "pink", "green", "blue", "orange", "pink",
           "blue", "pink", "green", "green", "orange")
HUMAN_SPOTS = list(range(1, 11))
ROBOT_SPOTS = list(range(11, 21))
WRONG_AT = 3  # the human first puts a wrong colour on spot 3


def run_session(lab: Lab, seed: int = 0, dt: float = 0.1) -> dict:
    w = KittingWorld(lab, seed=seed)
    wrong = "blue" if PATTERN[WRONG_AT - 1] != "blue" else "green"
    human_plan: list[tuple[str, int]] = []
    for spot in HUMAN_SPOTS:
        if spot == WRONG_AT:
            human_plan += [(wrong, spot), ("wait_empty", spot)]
        human_plan.append((PATTERN[spot - 1], spot))
    robot_plan = list(ROBOT_SPOTS)
    return_state = "none"  # none -> due -> started
    h_h = h_r = None
    failed = []
    human_skills = []
    t0 = time.perf_counter()
    while human_plan or robot_plan or return_state == "due" or not (h_r is None or h_r.done) \
            or not (h_h is None or h_h.done):
        if h_r is not None and h_r.done and not h_r.ok:
            failed.append(h_r.result)
        if h_h is not None and h_h.done and not h_h.ok:
            failed.append(h_h.result)
        if h_h is not None and h_h.done and h_h.ok and h_h.args.get("color") == wrong \
                and h_h.args.get("spot") == WRONG_AT and return_state == "none":
            return_state = "due"
        if h_r is None or h_r.done:
            h_r = None
            if return_state == "due":
                h_r = w.robot_return(WRONG_AT)
                return_state = "started"
            elif robot_plan:
                spot = robot_plan.pop(0)
                h_r = w.robot_pick_and_place(PATTERN[spot - 1], spot)
        if h_h is None or h_h.done:
            h_h = None
            if human_plan:
                what, spot = human_plan[0]
                if what == "wait_empty":
                    if w.spot_contents()[spot] is None and return_state == "started":
                        human_plan.pop(0)
                else:
                    human_plan.pop(0)
                    h_h = w.human_place(what, spot)
                    human_skills.append(h_h)
        w.step(dt)
        if w.t > 1200:
            break
    w.step(12.0)  # let the returned block ride to the human's side
    wall = time.perf_counter() - t0
    contents = w.spot_contents()
    correct = sum(contents[s] == PATTERN[s - 1] for s in range(1, 21))
    events = w.events()
    placed = [e for e in events if isinstance(e, BlockPlaced)]
    return {
        "sim_s": w.t, "wall_s": wall, "rtf": w.t / wall,
        "placements": len(placed), "correct_spots": correct,
        "robot_placements": sum(1 for e in placed if e.member == w.robot_name),
        "human_placements": sum(1 for e in placed if e.member == w.human_name),
        "returns_delivered": sum(isinstance(e, BlockDelivered) for e in events),
        "light_switches": sum(isinstance(e, LightChanged) for e in events),
        "zone_violations": w.zones.violations, "failed_skills": len(failed),
        "min_robot_clearance_m": w.zones.min_robot_clearance,
        "min_avatar_clearance_m": w.zones.min_avatar_clearance,
        "human_waits_for_light": sum(1 for h in human_skills if h.done and h.result.duration > h.expected_s + 0.5),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--lab", required=True, help="the lab's scenario file, e.g. deploy/scenarios/kitting-lab.toml")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    r = run_session(load_lab(args.lab), args.seed)
    for k, v in r.items():
        print(f"{k:>24}: {v:.3f}" if isinstance(v, float) else f"{k:>24}: {v}")
    print(f"real-time factor {r['rtf']:.1f}x ({r['sim_s']:.1f} s simulated in {r['wall_s']:.2f} s)")


if __name__ == "__main__":
    main()
