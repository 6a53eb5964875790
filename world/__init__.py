"""mixteam world: the teams' labs in SAPIEN physics, the kitting lab (000 IV.A.1), the fetch/build lab (001
section 3.1 and Fig. 2; 003 eqs. 1-12) and the pilot lab (004 IV.A). No networking here but the world peers;
world/ imports only protocols/ and itself. The lab's scenario file comes in the peer's params (``lab``), never from a path here.

What both labs use, at the root:
    skills.py    ``SkillHandle`` (phase, progress, the SkillDone / SkillFailed it ends with), ``SkillError``,
                 ``RunsUntil``
    zones.py     FCL separation zones checked every physics step (conservative advancement): ``ZoneMonitor``
                 (kitting), ``StationMonitor`` (fetch/build) and their ``SeparationLog``
    grasping.py  a robot's hold on a body (a locked drive) and a human's kinematic carry
    motion.py    Ruckig segments within a robot's limits (``SegmentPlanner``), the Fetch arm's IK
    avatars.py   the humans' bodies walking polylines at a constant speed
    robots/      the Fetch, the PR2 and the youBot, declared ManiSkill3-style from primitives
    lab_peer.py  what every world peer does: the skill interface, cancels, the e-stop, events and poses
    geometry.py  ``Pose2`` and quaternion helpers

The dispatch labs (``world/fetchbuild``, ``world/pilot``) are one wing, ``world/dispatch``, the way ManiSkill3's
tasks share one environment base: its world base, lift-and-reach motions, scene builder, restore and peer exist
once, and each lab is its layout, rules and skills as small subclasses (``world.dispatch``'s doc).

A wing a lab (``world/kitting``, ``world/fetchbuild``, ``world/pilot``), each with:
    lab.py            the layout: frozen msgspec Structs loaded from a scenario TOML (``load_lab``,
                      ``load_fetchbuild_lab``), no SAPIEN
    durations.py      how long the tasks take, from the world's own motions, without physics (the launcher
                      passes them to the planner: ``kitting_timing``, ``robot_fetch_seconds``)
    motions.py        the robot's motion plans in that lab (``MotionPlanner``, ``PR2Planner``)
    scene.py          building the scene in SAPIEN and reading it back
    robot_skills.py   the robot's skills; human_skills.py the humans'
    world.py          ``KittingWorld`` / ``FetchBuildWorld`` / ``PilotWorld``: composing the above (the dispatch
                      labs' time and skill plumbing is ``world.dispatch.world``'s)
    peer.py           the world as a team member (``skill/<member>``, ``world/event``, ``world/state``)
and for kitting ``walking.py`` (the avatar's paths) and ``session.py`` (a scripted session, timed:
``python -m world.kitting.session --lab deploy/scenarios/kitting-lab.toml``).

Importing ``world``, the labs, the durations and the motions does not import SAPIEN (``motion`` needs ruckig).
"""
