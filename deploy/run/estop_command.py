"""``mixteam estop TARGET [--release]``: engage (or release) the team's emergency stop from outside the run.

TARGET is a run folder (``mixteam run`` writes ``DIR/endpoint.json`` as soon as its router is up: the router,
the team, the keys folder when security is on), a team file whose ``[zenoh] router`` is a fixed address, or an
endpoint (``tcp/HOST:PORT``) with ``--team``. The message goes out as the experimenter (with the experimenter's
credential and the team CA when the team runs with security), stamped with the team's clock."""
from __future__ import annotations

import json
import time
from pathlib import Path

import zenoh

from protocols import codec
from protocols.keys import TeamKeys
from protocols.messages import EmergencyStop, Tick
from protocols.session import ZenohSettings, open_session

from deploy.team.security import EXPERIMENTER, TeamKeysFolder
from deploy.team.teamfile import load_team


class EstopError(ValueError):
    pass


def resolve(target: str, team: str | None) -> tuple[str, str, Path | None]:
    """(endpoint, team name, keys folder or None) of a run folder, a team file or an endpoint."""
    path = Path(target)
    if path.is_dir():
        info = path / "endpoint.json"
        if not info.exists():
            raise EstopError(f"{path} has no endpoint.json: is it the --out folder of a running `mixteam run`?")
        d = json.loads(info.read_text())
        return d["router"], d["team"], Path(d["keys"]) if d.get("keys") else None
    if path.is_file():
        tf = load_team(path)
        if not tf.zenoh.router:
            raise EstopError(f"{path}: its router is a free port chosen when the run starts; give the run's --out "
                             "folder instead (it holds endpoint.json)")
        keys = Path(tf.security.keys) if tf.security.keys else None
        return tf.zenoh.router.replace("0.0.0.0", "127.0.0.1"), tf.team, keys
    if "/" in target and ":" in target:
        if not team:
            raise EstopError("an endpoint needs --team NAME (the team's name in its team file)")
        return target, team, None
    raise EstopError(f"{target!r} is neither a run folder, a team file nor an endpoint like tcp/127.0.0.1:7447")


def send_estop(target: str, *, engaged: bool = True, reason: str = "", team: str | None = None,
               wait_tick: float = 2.0) -> float:
    """Publish the EmergencyStop; returns the team time it was stamped with."""
    endpoint, team_name, keys_dir = resolve(target, team)
    credential = root_ca = ""
    if keys_dir is not None:
        folder = TeamKeysFolder(keys_dir)
        credential = str(folder.credential(EXPERIMENTER))
        if endpoint.startswith("tls/"):
            root_ca = str(folder.ca)
    keys = TeamKeys(team_name)
    session = open_session(ZenohSettings(mode="client", connect=(endpoint,), credential=credential, root_ca=root_ca))
    try:
        now = [0.0]

        def on_tick(sample: zenoh.Sample) -> None:
            env = codec.decode(sample.payload.to_bytes())
            if not isinstance(env, codec.DecodeError) and isinstance(env.body, Tick):
                now[0] = max(now[0], env.body.time)

        sub = session.declare_subscriber(keys.clock, on_tick)
        end = time.monotonic() + wait_tick
        while now[0] == 0.0 and time.monotonic() < end:
            time.sleep(0.02)
        sub.undeclare()
        # seq: grows across invocations as the team's clock does (centiseconds of it: a plausible number for the
        # peers' replay check, protocols.security.plausible_seq, for 46 simulated hours)
        env = codec.make(team_name, EXPERIMENTER, int(now[0] * 100), now[0], EmergencyStop(engaged=engaged, reason=reason))
        pub = session.declare_publisher(keys.estop, congestion_control=zenoh.CongestionControl.BLOCK)
        pub.put(codec.encode(env))
        pub.undeclare()
        time.sleep(0.2)  # let it leave before the session closes
        return now[0]
    finally:
        session.close()
