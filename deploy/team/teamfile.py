"""Team files (TOML): which peers a team has, the scenario, the clock, the seed,
the Zenoh settings and an optional fault plan.

Unknown keys and missing required ones are rejected with the file, the line and
what was expected (``TeamFileError``)."""
from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any, Literal

import msgspec

from protocols.keys import check_name
from protocols.messages import AUTHORITY_MODES, ClockMode
from .paths import FETCHBUILD_PERSONAS, KITTING_PERSONAS, data_path


class ClockSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    mode: ClockMode = "lockstep"
    dt: float = 0.1  # simulated seconds per tick
    speed: float = 10.0  # "fast" mode: simulated seconds per wall second
    max_time: float = 3600.0  # simulated seconds before the launcher ends the session

    def __post_init__(self) -> None:
        if self.dt <= 0 or self.speed <= 0 or self.max_time <= 0:
            raise ValueError("dt, speed and max_time must be > 0")


class NetworkSettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Zenoh settings of the team. The launcher runs a router on ``router`` (a free
    port on 127.0.0.1 when empty) and every peer connects to it.

    ``client`` (default): all traffic goes through the router, whose FIFO links keep
    cause before effect, so a lockstep run is reproducible from its seed.
    ``peer``: each member also listens on a free loopback port and links directly to
    the others it learns of by gossip (lower latency; lockstep order then relies on
    timing, not on the topology). eclipse-zenoh 1.10 routers do not broker between
    peers, so a peer that cannot link directly hears nothing."""

    mode: Literal["peer", "client"] = "client"
    router: str = ""
    multicast_scouting: bool = False
    extra_connect: tuple[str, ...] = ()  # e.g. a real tablet's or robot's router


class SecuritySettings(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    """Credentials, TLS and the router's access control (docs/security.md).

    ``enabled``: ``on`` (the default, loopback included: on an open team any local process can end the
    session or act as a member, issue 29), ``off`` (the explicit way out: an open team), or ``auto`` (on only
    when the router listens on a non-loopback address). ``keys``: the folder made by ``mixteam keys`` (relative to the
    working directory); empty: the launcher makes fresh keys in ``<run folder>/keys``.
    ``tls``: ``auto`` listens on a ``tls/`` endpoint off loopback only. ``hosts``: more names
    or addresses of the router for its certificate (its LAN address, say)."""

    enabled: Literal["auto", "on", "off"] | bool = "on"  # true / false mean on / off
    keys: str = ""
    tls: Literal["auto", "on", "off"] | bool = "auto"
    hosts: tuple[str, ...] = ()


class PeerEntry(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    name: str
    kind: str
    params: dict[str, Any] = {}
    lockstep: bool = True  # a simulated member that acknowledges ticks
    external: bool = False  # a real device joins as this member; the launcher starts nothing
    restart: Literal["never", "on-failure"] = "never"  # start it again when it dies (and it recovers)
    max_restarts: int = 3

    def __post_init__(self) -> None:
        check_name(self.name, "peer name")


class FaultEntry(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    at: float  # simulated seconds
    member: str
    fault: Literal["kill", "terminate", "fail_task", "overrun"]  # the last two: a message the member acts out
    detail: str = ""


class TeamFile(msgspec.Struct, frozen=True, forbid_unknown_fields=True):
    team: str
    scenario: str
    peers: tuple[PeerEntry, ...]
    seed: int = 0
    description: str = ""
    clock: ClockSettings = ClockSettings()
    zenoh: NetworkSettings = NetworkSettings()
    security: SecuritySettings = SecuritySettings()
    faults: tuple[FaultEntry, ...] = ()
    scenario_params: dict[str, Any] = {}

    def __post_init__(self) -> None:
        check_name(self.team, "team name")
        names = [p.name for p in self.peers]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"peer names must be unique; repeated: {', '.join(sorted(dup))}")
        known = names if any(p.kind == "recorder" for p in self.peers) else names + ["recorder"]  # the launcher's
        for f in self.faults:
            if f.member not in known:
                raise ValueError(f"fault for unknown member {f.member!r} (members: {', '.join(known)})")

    def peer(self, name: str) -> PeerEntry:
        return next(p for p in self.peers if p.name == name)


class TeamFileError(ValueError):
    def __init__(self, path: Path, line: int | None, message: str):
        self.path, self.line = path, line
        where = f"{path}:{line}" if line else str(path)
        super().__init__(f"{where}: {message}")


def _locate(text: str, json_path: str) -> int | None:
    """The line of a msgspec path such as ``$.peers[2].params`` in the TOML text (best effort)."""
    parts = re.findall(r"\.([A-Za-z0-9_\-]+)|\[(\d+)\]", json_path)
    lines = text.splitlines()
    start, table = 0, ""
    line_no: int | None = None
    i = 0
    while i < len(parts):
        key, index = parts[i]
        nxt = parts[i + 1][1] if i + 1 < len(parts) else ""
        if key and nxt:  # an array of tables: the index-th [[key]] header
            header = re.compile(rf"^\s*\[\[\s*{re.escape((table + '.' if table else '') + key)}\s*\]\]")
            hits = [n for n, l in enumerate(lines) if header.match(l)]
            if int(nxt) < len(hits):
                start = hits[int(nxt)]
                line_no = start + 1
            table = (table + "." if table else "") + key
            i += 2
            continue
        if key:
            full = (table + "." if table else "") + key
            pattern = re.compile(rf"^\s*(\[\s*{re.escape(full)}\s*\]|{re.escape(key)}\s*=|\[\[\s*{re.escape(full)}\s*\]\])")
            for n in range(start, len(lines)):
                if pattern.match(lines[n]):
                    line_no, start = n + 1, n
                    break
            table = full
        i += 1
    return line_no


def load_team(path: str | Path) -> TeamFile:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise TeamFileError(path, None, f"cannot read the team file ({e.strerror})") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise TeamFileError(path, int(m.group(1)) if m else None, f"not valid TOML: {e}") from None
    try:
        return msgspec.convert(raw, TeamFile, strict=True)
    except msgspec.ValidationError as e:
        message = str(e)
        m = re.search(r" - at `(\$[^`]*)`", message)
        json_path = m.group(1) if m else "$"
        what = message.split(" - at ")[0]
        unknown = re.search(r"unknown field `([^`]+)`", message)
        missing = re.search(r"missing required field `([^`]+)`", message)
        if unknown:
            # point at the unknown key itself
            json_path = f"{json_path}.{unknown.group(1)}"
            expected = _expected_fields(json_path)
            what = f"unknown key {unknown.group(1)!r}" + (f"; expected one of: {expected}" if expected else "")
        elif missing:
            what = f"missing required key {missing.group(1)!r}"
        section = json_path[2:] or "top level"
        raise TeamFileError(path, _locate(text, json_path), f"{what} (in {section})") from None


_SECTIONS: dict[str, type] = {"": TeamFile, "peers": PeerEntry, "clock": ClockSettings,
                              "zenoh": NetworkSettings, "faults": FaultEntry, "security": SecuritySettings}


def _expected_fields(json_path: str) -> str:
    parts = [p for p in re.findall(r"\.([A-Za-z0-9_\-]+)", json_path)][:-1]
    struct = _SECTIONS.get(parts[-1] if parts else "")
    return ", ".join(f.name for f in msgspec.structs.fields(struct)) if struct else ""


def with_choices(team: TeamFile, *, persona: str | None = None, pattern: str | None = None,
                 authority: str | None = None, preference: str | None = None) -> TeamFile:
    """The team with a persona for its simulated participants, a pattern for its scenario (kitting), and
    the decision authority and preference setting of the fetch/build team (its scenario_params)."""
    if persona is not None:
        fb = [p for p in team.peers if p.kind == "fb-human" and not p.external]
        if fb:  # the fetch/build team: the participant among its human members (not the confederate)
            from agents.fetchbuild.persona import load_fetchbuild_personas

            presets = load_fetchbuild_personas(data_path(fb[0].params.get("personas", FETCHBUILD_PERSONAS)))
            if persona not in presets:
                raise ValueError(f"unknown fetch/build persona {persona!r}; presets: {', '.join(presets)}")

            def role(p):
                name = p.params.get("persona", "average")
                return p.params.get("role") or (presets[name].role if name in presets else "participant")
            humans = [p for p in fb if role(p) == "participant"]
            if not humans:
                raise ValueError("--persona: this team has no simulated participant among its fb-human members")
        else:
            from agents.kitting.persona import load_kitting_personas

            humans = [p for p in team.peers if p.kind == "human" and not p.external]
            presets = load_kitting_personas(data_path(humans[0].params.get("personas", KITTING_PERSONAS)
                                                      if humans else KITTING_PERSONAS))
            if persona not in presets:
                raise ValueError(f"unknown persona {persona!r}; presets: {', '.join(presets)}")
            if not humans:
                raise ValueError("--persona: this team has no simulated participant (a peer of kind 'human')")
        peers = tuple(msgspec.structs.replace(p, params={**p.params, "persona": persona}) if p in humans else p
                      for p in team.peers)
        team = msgspec.structs.replace(team, peers=peers)
    if pattern is not None:
        team = msgspec.structs.replace(team, scenario_params={**team.scenario_params, "pattern": pattern})
    for key, value, allowed in (("authority", authority, AUTHORITY_MODES),
                                ("preference", preference, ("positive", "neutral", "negative"))):
        if value is None:
            continue
        if value not in allowed:
            raise ValueError(f"--{key} must be one of {', '.join(allowed)}, got {value!r}")
        takes = ("fetchbuild-planner", "pilot-planner") if key == "authority" else ("fetchbuild-planner",)
        if not any(p.kind in takes for p in team.peers):
            raise ValueError(f"--{key}: this team has no planner that takes it (a peer of kind "
                             f"{' or '.join(repr(k) for k in takes)})")
        team = msgspec.structs.replace(team, scenario_params={**team.scenario_params, key: value})
    return team
