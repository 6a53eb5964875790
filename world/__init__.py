"""mixteam world: the kitting lab (000_e3b834a61fe2d239.txt, Sec. IV.A.1) in SAPIEN physics. No networking here.

Modules, one job each:
    lab.py            the layout: frozen msgspec Structs loaded from deploy/scenarios/kitting-lab.toml
    fetch.py          a Fetch-like mobile manipulator declared ManiSkill3-style (links, joints, limits,
                      keyframes, controllers), built from primitives as a SAPIEN articulation
    motion.py         Ruckig segments within Fetch's limits, gripper-down IK, skill plans,
                      ``robot_task_durations(lab)``
    zones.py          FCL separation zones, checked every physics step (conservative advancement)
    avatar.py         the human's kinematic body walking at 1.3 m/s, ``human_task_durations(lab)``
    events.py         the physical facts the world reports (tagged msgspec Structs)
    skills.py         skill handles (phase, progress, result)
    kitting_world.py  ``KittingWorld(lab, seed)``: the scene, ``step(dt)``, robot and human skills
    bench_session.py  ``python -m world.bench_session``: a scripted 20-placement session, timed

Importing ``world`` does not import SAPIEN; ``world.lab``, ``world.motion`` and ``world.avatar`` work without it
(``world.motion`` needs ruckig).
"""
