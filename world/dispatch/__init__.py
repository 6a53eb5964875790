"""The dispatch team's world (001 / 003 fetch/build, 004 pilot): a lab in which a Tercio-style dispatcher's fetch and
build subtasks are done by robots that drive, reach and lift (``world.dispatch.motions``) and by people whose
avatars walk and carry, in SAPIEN physics.

One wing, two labs. What every lab of this kind shares lives here once:

    lab.py       the scenario's common parts (parts, the arm's and the people's parameters) and its loading
    motions.py   a lift-and-reach robot's Ruckig motions: pick, place, and a fetch's phases
    scene.py     the scene builder (tables, jittered part boxes, avatar bodies) and the parts' state
    world.py     the world base: simulated time in substeps, skills one at a time, cancel, the emergency stop
    restore.py   what a restarted world rebuilds from the team's recording
    peer.py      the world peer base: the lab's bodies served, the poses published, a restart rebuilt

A lab gives its scenario Structs, its robot's planner (a small ``LiftReachPlanner``), its world (a
``DispatchWorld`` with its skills and rules) and its peer (a ``DispatchWorldPeer`` with its request check):
``world.fetchbuild`` (001 / 003: the PR2, two humans, stations with queues) and ``world.pilot`` (004: two
youBots, one human, a shelf one member at a time). A new lab of this kind is a lab package and a scenario file.
"""
