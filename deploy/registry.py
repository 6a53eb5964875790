"""Peer kinds a team file may name, and the class that implements each."""
from __future__ import annotations

import importlib

PEER_KINDS: dict[str, str] = {
    "recorder": "deploy.recorder:Recorder",
    "planner": "planner.peer:PlannerPeer",
    "human": "agents.human_proxy:SimulatedHuman",
    "fetch": "agents.fetch:FetchMember",
    "world": "world.peer:WorldPeer",
    "fetchbuild-world": "world.fetchbuild_peer:FetchBuildWorldPeer",
    "echo": "deploy.bench.echo:EchoPeer",
    "fetchbuild-planner": "planner.fetchbuild_peer:FetchBuildPlanner",
    "pr2": "agents.fetchbuild_member:PR2Member",
    "fb-human": "agents.fetchbuild_member:FBHumanMember",
}


def peer_class(kind: str) -> type:
    try:
        module, name = PEER_KINDS[kind].split(":")
    except KeyError:
        raise ValueError(f"unknown peer kind {kind!r}; known kinds: {', '.join(sorted(PEER_KINDS))}") from None
    return getattr(importlib.import_module(module), name)
