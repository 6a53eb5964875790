"""The planner of a dispatch team (001 / 003 fetch/build, 004 pilot) as a team member: ``peer.DispatchPlanner``,
the thin peer around a lab's decision loop (``planner.fetchbuild.loop``, ``planner.pilot.loop``)."""
