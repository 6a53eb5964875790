"""How a peer joins its team: the settings a peer process is started with (``PeerSettings``, written as JSON
by the launcher), how it joins the team's Zenoh network (``ZenohSettings``: mode, endpoints, and the
credential, CA and router config of docs/security.md), and the session opened from them."""
from __future__ import annotations

import json
import socket
from typing import Any, Literal

import msgspec
import zenoh

from .clock import ClockSpec
from .keys import check_name


class ZenohSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """How a peer joins the team's Zenoh network. Defaults: loopback, no multicast."""

    mode: Literal["peer", "client", "router"] = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    multicast_scouting: bool = False
    # Gossip lets peers find each other and link directly; off keeps a star around
    # the router, whose per-link FIFO order is what makes lockstep runs reproducible.
    gossip: bool = False
    # Security (see docs/security.md). A client: a credential file (JSON {"user", "password"}, 0600) for
    # the router's usrpwd authentication, and the team CA that the router's tls/ certificate must chain to.
    credential: str = ""
    root_ca: str = ""
    # A router: a JSON file of Zenoh config entries (path -> value: the usrpwd dictionary, access_control,
    # the TLS key and certificate), written by deploy.team.security. Paths only: no secret enters PeerSettings.
    router_config: str = ""
    # Zenoh's lease (ms): how long the other end waits without a word before it takes this session for gone
    # (0: Zenoh's default, 10 s). A member on a flaky link may ask for a shorter one.
    lease_ms: int = 0

    def to_config(self) -> zenoh.Config:
        conf = zenoh.Config()
        conf.insert_json5("mode", json.dumps(self.mode))
        conf.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        conf.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        conf.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        conf.insert_json5("scouting/gossip/enabled", json.dumps(self.gossip))
        if self.lease_ms:
            conf.insert_json5("transport/link/tx/lease", json.dumps(self.lease_ms))
        if self.credential:
            cred = read_credential(self.credential)
            conf.insert_json5("transport/auth/usrpwd", json.dumps({"user": cred["user"], "password": cred["password"]}))
        if self.root_ca:
            conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(self.root_ca))
        if self.router_config:
            try:
                entries = json.loads(open(self.router_config).read())
            except (OSError, ValueError) as e:
                raise ValueError(f"cannot read the router's security config {self.router_config}: {e}") from None
            for path, value in entries.items():
                conf.insert_json5(path, json.dumps(value))
        return conf


def read_credential(path: str) -> dict:
    """A member's credential file: JSON with ``user`` and ``password`` (made by ``mixteam keys``)."""
    try:
        cred = json.loads(open(path).read())
    except (OSError, ValueError) as e:
        raise ValueError(f"cannot read the credential file {path}: {e}; make one with `mixteam keys`") from None
    if not isinstance(cred, dict) or not isinstance(cred.get("user"), str) or not isinstance(cred.get("password"), str):
        raise ValueError(f"credential file {path}: expected JSON with string fields 'user' and 'password'")
    return cred


def free_endpoint(host: str = "127.0.0.1") -> str:
    """A TCP endpoint on a port that is free now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return f"tcp/{host}:{s.getsockname()[1]}"


def open_session(settings: ZenohSettings) -> zenoh.Session:
    zenoh.init_log_from_env_or("error")
    return zenoh.open(settings.to_config())


class PeerSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Everything a peer process is started with (the launcher writes it as JSON)."""

    name: str
    kind: str
    team: str
    zenoh: ZenohSettings = ZenohSettings()
    params: dict[str, Any] = {}
    lockstep: bool = False  # acknowledge every tick, and act only on tick boundaries
    seed: int = 0
    scenario: dict[str, Any] = {}  # the team file's scenario_params, shared by every peer (e.g. the pattern)
    recording: str = ""  # the team's session.sqlite (a restarted peer may rebuild its state from it)
    restarted: int = 0  # how many times the launcher has restarted this member
    # Every sender name of the team and its role (protocols.keys.ROLES): what the second-line checks
    # compare a sender with. Empty: only the envelope checks run (team, sender of a member's key, replay).
    roster: dict[str, str] = {}
    # The clock this peer owns on the wall clock (a world peer in fast or realtime mode): it takes over from the
    # launcher's tick 0 and publishes each tick once its own on_tick (the physics) has reached that time.
    own_clock: ClockSpec | None = None
    # fast mode: a simulated member acknowledges every n-th tick, so that the world's clock does not run more than
    # its slack ahead of it (0: never; lockstep members acknowledge every tick anyway)
    pace_ack_every: int = 0

    def __post_init__(self) -> None:
        check_name(self.name, "peer name")
        check_name(self.team, "team name")
