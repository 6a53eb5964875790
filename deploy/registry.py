"""Peer kinds a team file may name, and the class that implements each."""
from __future__ import annotations

import importlib

PEER_KINDS: dict[str, str] = {
    "recorder": "deploy.recorder:Recorder",
    "planner": "planner.peer:PlannerPeer",
    "human": "agents.human_proxy:SimulatedHuman",
    "fetch": "agents.fetch:FetchMember",
    "world": "world.peer:WorldPeer",
    "echo": "deploy.bench.echo:EchoPeer",
}


def peer_class(kind: str) -> type:
    try:
        module, name = PEER_KINDS[kind].split(":")
    except KeyError:
        raise ValueError(f"unknown peer kind {kind!r}; known kinds: {', '.join(sorted(PEER_KINDS))}") from None
    return getattr(importlib.import_module(module), name)
