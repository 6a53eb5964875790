"""Peer kinds a team file may name, and the class that implements each."""
from __future__ import annotations

import importlib

PEER_KINDS: dict[str, str] = {
    "recorder": "deploy.record.recorder:Recorder",
    "planner": "planner.kitting.peer:PlannerPeer",
    "human": "agents.kitting.participant:SimulatedHuman",
    "fetch": "agents.kitting.fetch:FetchMember",
    "world": "world.kitting.peer:WorldPeer",
    "fetchbuild-world": "world.fetchbuild.peer:FetchBuildWorldPeer",
    "echo": "deploy.bench.echo:EchoPeer",
    "fetchbuild-planner": "planner.fetchbuild.peer:FetchBuildPlanner",
    "pr2": "agents.fetchbuild.member:PR2Member",
    "fb-human": "agents.fetchbuild.participant:FetchBuildHuman",
    "pilot-world": "world.pilot.peer:PilotWorldPeer",
    "pilot-planner": "planner.pilot.peer:PilotPlanner",
    "youbot": "agents.pilot.member:YouBotMember",
    "pilot-human": "agents.pilot.human:PilotHuman",
    "tablet": "deploy.web.tablet.gateway:TabletGateway",  # a person on a web page (deploy/web/tablet/)
}


def peer_class(kind: str) -> type:
    try:
        module, name = PEER_KINDS[kind].split(":")
    except KeyError:
        raise ValueError(f"unknown peer kind {kind!r}; known kinds: {', '.join(sorted(PEER_KINDS))}") from None
    return getattr(importlib.import_module(module), name)
