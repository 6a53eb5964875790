"""A team's keys: one credential per member (and the experimenter), the router's usrpwd dictionary,
TLS material (a team CA, the router's certificate) made with ``cryptography``, and the router's Zenoh
config: usrpwd authentication plus the access-control list generated from ``protocols.keys.KEY_RULES``.

Files of a keys folder (``mixteam keys TEAMFILE --out DIR``; the folder is 0700, secrets 0600):
    credentials/<name>.json   {"team", "user", "password"}: what member <name> connects with (0600)
    users.txt                 the router's dictionary, ``user:password`` lines (0600)
    ca.pem / ca.key           the team CA (members trust ca.pem; ca.key signs, 0600)
    router.pem / router.key   the router's certificate (names: 127.0.0.1, localhost, the router's
                              host, or this machine's name and addresses when it listens on 0.0.0.0,
                              ``--host`` and ``[security] hosts``) and its key (0600)
    gateway.secret            the key of the tablet gateway's short-lived tokens (0600)
    manifest.json             the team and the names the folder holds

Departures from issue #16: clients authenticate with usrpwd only (no client certificates: usrpwd names
the ACL subject already, and a tablet's browser cannot hold a client key); the ``session`` key may be
published by the planner too (it ends a session it completed); refused connections are seen by the
member that was refused (Zenoh's router does not report them to Python), dropped messages are recorded.
"""
from __future__ import annotations

import datetime
import hashlib
import hmac
import ipaddress
import json
import os
import secrets
import time
from dataclasses import dataclass
from pathlib import Path

from protocols.keys import check_name
from protocols.security import CLOCK_SENDER, LAUNCHER_SENDER, access_control

from .teamfile import TeamFile

EXPERIMENTER = "experimenter"
ROLE_OF_KIND = {"recorder": "recorder", "planner": "planner", "fetchbuild-planner": "planner",
                "world": "world", "fetchbuild-world": "world", "safety": "safety",
                "pilot-planner": "planner", "pilot-world": "world"}
LOOPBACK_HOSTS = {"127.0.0.1", "localhost", "::1", "[::1]", ""}


class SecurityError(ValueError):
    """Keys missing, stale or too open; the message says what to do."""


def role_of(kind: str) -> str:
    return ROLE_OF_KIND.get(kind, "member")


def roster(team: TeamFile) -> dict[str, str]:
    """Every sender name of the team with its role: the members, the clock, the launcher, the experimenter."""
    names = {p.name: role_of(p.kind) for p in team.peers}
    if not any(p.kind == "recorder" for p in team.peers):
        names.setdefault("recorder", "recorder")  # the launcher adds one
    clash = {CLOCK_SENDER, LAUNCHER_SENDER, EXPERIMENTER} & set(names)
    if clash:
        raise SecurityError(f"member names {', '.join(sorted(clash))} are reserved for the launcher; rename them")
    return {**names, CLOCK_SENDER: "clock", LAUNCHER_SENDER: "experimenter", EXPERIMENTER: "experimenter"}


def endpoint_host(endpoint: str) -> str:
    """``tcp/192.168.1.5:7447`` -> ``192.168.1.5``."""
    rest = endpoint.split("/", 1)[-1]
    return rest.rsplit(":", 1)[0] if ":" in rest else rest


def on_loopback(endpoint: str) -> bool:
    host = endpoint_host(endpoint)
    if host in LOOPBACK_HOSTS:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _switch(mode: str | bool, router: str) -> bool:
    if isinstance(mode, bool):
        return mode
    return mode == "on" or (mode == "auto" and not on_loopback(router))


def security_on(team: TeamFile) -> bool:
    return _switch(team.security.enabled, team.zenoh.router)


def tls_on(team: TeamFile) -> bool:
    return _switch(team.security.tls, team.zenoh.router)


def _write_secret(path: Path, data: bytes | str) -> None:
    """Created 0600 from the start (never briefly readable by others)."""
    data = data.encode() if isinstance(data, str) else data
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.chmod(path, 0o600)


# --- TLS ----------------------------------------------------------------------------------------------

def _tls_material(out: Path, team: str, hosts: list[str], days: int = 365) -> None:
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    now = datetime.datetime.now(datetime.timezone.utc)
    valid = dict(not_valid_before=now - datetime.timedelta(minutes=5), not_valid_after=now + datetime.timedelta(days=days))

    def key_pem(k) -> bytes:
        return k.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())

    ca_key = ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"mixteam {team} team CA")])
    ca = (x509.CertificateBuilder().subject_name(ca_name).issuer_name(ca_name).public_key(ca_key.public_key())
          .serial_number(x509.random_serial_number()).not_valid_before(valid["not_valid_before"])
          .not_valid_after(valid["not_valid_after"])
          .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
          .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True, content_commitment=False,
                                       key_encipherment=False, data_encipherment=False, key_agreement=False,
                                       encipher_only=False, decipher_only=False), critical=True)
          .sign(ca_key, hashes.SHA256()))
    sans = []
    for h in dict.fromkeys(hosts):
        try:
            sans.append(x509.IPAddress(ipaddress.ip_address(h.strip("[]"))))
        except ValueError:
            sans.append(x509.DNSName(h))
    router_key = ec.generate_private_key(ec.SECP256R1())
    cert = (x509.CertificateBuilder()
            .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, f"mixteam {team} router")]))
            .issuer_name(ca.subject).public_key(router_key.public_key()).serial_number(x509.random_serial_number())
            .not_valid_before(valid["not_valid_before"]).not_valid_after(valid["not_valid_after"])
            .add_extension(x509.SubjectAlternativeName(sans), critical=False)
            .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
            .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
            .sign(ca_key, hashes.SHA256()))
    (out / "ca.pem").write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    _write_secret(out / "ca.key", key_pem(ca_key))
    (out / "router.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    _write_secret(out / "router.key", key_pem(router_key))


# --- the keys folder ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TeamKeysFolder:
    """A keys folder checked against a team: where each file is."""

    root: Path

    def credential(self, name: str) -> Path:
        return self.root / "credentials" / f"{check_name(name, 'member name')}.json"

    @property
    def users(self) -> Path:
        return self.root / "users.txt"

    @property
    def ca(self) -> Path:
        return self.root / "ca.pem"

    @property
    def router_cert(self) -> Path:
        return self.root / "router.pem"

    @property
    def router_key(self) -> Path:
        return self.root / "router.key"


def _router_names(endpoint: str) -> list[str]:
    """The names a device may reach the router by: its host, or for 0.0.0.0 this machine's name and addresses."""
    host = endpoint_host(endpoint)
    if host not in ("0.0.0.0", "[::]", "::"):
        return [host] if host else []
    import socket

    name = socket.gethostname()
    try:
        addresses = socket.gethostbyname_ex(name)[2]
    except OSError:
        addresses = []
    return [name, *addresses]


def make_keys(team: TeamFile, out: str | Path, hosts: tuple[str, ...] = ()) -> TeamKeysFolder:
    """Write a fresh keys folder for ``team``: a credential per member and the experimenter, the
    router's dictionary, the TLS material and the gateway's token key. Refuses a non-empty folder."""
    out = Path(out)
    if out.exists() and any(out.iterdir()):
        raise SecurityError(f"{out} is not empty: give a new folder (old credentials stay valid until "
                            "the router is restarted with new ones)")
    out.mkdir(parents=True, exist_ok=True)
    os.chmod(out, 0o700)
    (out / "credentials").mkdir(mode=0o700, exist_ok=True)
    names = [n for n, role in roster(team).items() if n not in (CLOCK_SENDER, LAUNCHER_SENDER)]
    lines = []
    for name in names:
        password = secrets.token_urlsafe(24)  # URL-safe: no ':' to break the dictionary's user:password lines
        _write_secret(out / "credentials" / f"{name}.json",
                      json.dumps({"team": team.team, "user": name, "password": password}))
        lines.append(f"{name}:{password}")
    _write_secret(out / "users.txt", "\n".join(lines) + "\n")
    _write_secret(out / "gateway.secret", secrets.token_hex(32))
    _tls_material(out, team.team, ["127.0.0.1", "localhost", *_router_names(team.zenoh.router), *hosts,
                                   *team.security.hosts])
    (out / "manifest.json").write_text(json.dumps({"team": team.team, "names": names,
                                                   "created": time.strftime("%Y-%m-%dT%H:%M:%S")}, indent=2))
    return TeamKeysFolder(out)


def check_keys(team: TeamFile, folder: str | Path) -> TeamKeysFolder:
    """The keys folder of ``team``, checked: made for this team, a credential for every member, secrets
    readable by the owner only."""
    root = Path(folder)
    hint = f"make them with `mixteam keys TEAMFILE --out {root}`"
    try:
        manifest = json.loads((root / "manifest.json").read_text())
    except (OSError, ValueError):
        raise SecurityError(f"{root} holds no team keys (no manifest.json); {hint}") from None
    if manifest.get("team") != team.team:
        raise SecurityError(f"{root} holds the keys of team {manifest.get('team')!r}, not {team.team!r}; {hint}")
    keys = TeamKeysFolder(root)
    need = [n for n in roster(team) if n not in (CLOCK_SENDER, LAUNCHER_SENDER)]
    missing = [n for n in need if not keys.credential(n).exists()]
    if missing:
        raise SecurityError(f"{root} has no credential for {', '.join(missing)} (the team changed?); {hint} "
                            "in a new folder")
    for path in [keys.users, keys.router_key, *(keys.credential(n) for n in need)]:
        if not path.exists():
            raise SecurityError(f"{path} is missing; {hint}")
        if path.stat().st_mode & 0o077:
            raise SecurityError(f"{path} is readable by others (mode {path.stat().st_mode & 0o777:o}); "
                                f"run `chmod 600 {path}`")
    return keys


def router_config(team: TeamFile, keys: TeamKeysFolder, tls: bool) -> dict:
    """The router's security entries (Zenoh config path -> value): usrpwd with the dictionary, the
    access-control list of the team's roster and, with TLS, the router's key and certificate."""
    entries: dict = {"transport/auth/usrpwd/dictionary_file": str(keys.users.resolve()),
                     "access_control": access_control(team.team, roster(team))}
    if tls:
        entries["transport/link/tls/listen_private_key"] = str(keys.router_key.resolve())
        entries["transport/link/tls/listen_certificate"] = str(keys.router_cert.resolve())
    return entries


# --- the tablet gateway's hook ------------------------------------------------------------------------

def member_credential(keys: TeamKeysFolder, member: str) -> dict:
    """The credential a gateway opens its Zenoh session with when it acts for ``member`` (the router's
    ACL then lets that session do only what the member may). For a trusted process only."""
    return json.loads(keys.credential(member).read_text())


def issue_token(keys: TeamKeysFolder, member: str, ttl: float = 8 * 3600.0, now: float | None = None) -> str:
    """A short-lived token a tablet page logs in with (the launcher prints one per external member):
    ``member.expiry.signature``, HMAC-SHA256 with the folder's ``gateway.secret``. The gateway (when it
    exists) checks it with ``verify_token`` and then acts only as that member, with its credential."""
    check_name(member, "member name")
    if not keys.credential(member).exists():
        raise SecurityError(f"no credential for {member!r} in {keys.root}")
    expiry = int((time.time() if now is None else now) + ttl)
    secret = (keys.root / "gateway.secret").read_bytes()
    sig = hmac.new(secret, f"{member}.{expiry}".encode(), hashlib.sha256).hexdigest()[:32]
    return f"{member}.{expiry}.{sig}"


def verify_token(keys: TeamKeysFolder, token: str, now: float | None = None) -> str:
    """The member a token stands for; raises SecurityError if it is forged, malformed or expired."""
    try:
        member, expiry_s, sig = token.rsplit(".", 2)
        expiry = int(expiry_s)
    except ValueError:
        raise SecurityError("malformed token: expected member.expiry.signature") from None
    secret = (keys.root / "gateway.secret").read_bytes()
    good = hmac.new(secret, f"{member}.{expiry}".encode(), hashlib.sha256).hexdigest()[:32]
    if not hmac.compare_digest(good, sig):
        raise SecurityError("forged token: the signature does not match")
    if (time.time() if now is None else now) > expiry:
        raise SecurityError(f"expired token for {member!r}: ask the experimenter for a new one")
    return member
