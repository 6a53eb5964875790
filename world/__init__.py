"""mixteam world: the labs of the teams in SAPIEN physics: the kitting lab (000_e3b834a61fe2d239.txt, Sec. IV.A.1) and the fetch/build lab. No networking here.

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
    peer.py           the kitting world as a team member (skill/<member>, world/event, world/state)

The fetch/build lab (001_b9fab7a8f7e00d6d.txt Fig. 2, 003_8809bbbfe366f468.txt eqs. 1-12):
    fetchbuild_lab.py        its layout, from deploy/scenarios/fetchbuild-lab.toml
    pr2.py                   the PR2 fetcher (holonomic base, torso lift, reach with a suction pad), Ruckig plans
    fetchbuild_durations.py  the PR2's fetch times and the humans' least walking times, without physics
    fetchbuild_world.py      ``FetchBuildWorld``: stations, kits, the PR2, two avatars, FCL station monitor
    fetchbuild_peer.py       that world as a team member (kind "fetchbuild-world")

Importing ``world`` does not import SAPIEN; ``world.lab``, ``world.motion`` and ``world.avatar`` work without it
(``world.motion`` needs ruckig).
"""
