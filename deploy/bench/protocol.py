"""``mixteam bench protocol``: the round trip of an action between two peer
processes, through mixteam's protocol layer and through raw Zenoh with the same
payload size. Target: mixteam's layer adds at most 20% to raw Zenoh's median.

Security (issue #16): the same round trip between two clients of a team's router, once through a
plain router and once through a router with TLS, usrpwd credentials and the team's access-control
list (deploy/team/security.py), in alternating blocks of the same run."""
from __future__ import annotations

import json
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import msgspec
import zenoh

from protocols import codec
from protocols.actions import AssignTask
from protocols.messages import Envelope, Probe
from protocols.peer import Peer, wait_for
from protocols.session import PeerSettings, ZenohSettings, free_endpoint, open_session

TEAM = "bench"
ACTION = AssignTask(actor="human", subtask=7, color="pink")


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


class _Driver(Peer):
    """Sends a probe, waits for its echo, sends the next: through the full peer layer."""

    kind = "bench-driver"

    def __init__(self, settings: PeerSettings, rounds: int, echo: str):
        super().__init__(settings)
        self.rounds, self.echo = rounds, echo
        self.rtts: list[float] = []
        self._t0 = 0
        self._n = 0

    def setup(self) -> None:
        self.subscribe(self.keys.action(self.echo), self.on_echo)
        self.watch_members()

    def on_member(self, member: str, alive: bool) -> None:
        if member == self.echo and alive and self._n == 0:
            time.sleep(0.2)  # let the echo's subscription settle
            self._send()

    def _send(self) -> None:
        self._t0 = time.perf_counter_ns()
        self.publish(self.keys.action(self.name), Probe(n=self._n, action=ACTION))

    def on_echo(self, env: Envelope) -> None:
        t1 = time.perf_counter_ns()
        if not isinstance(env.body, Probe) or env.body.n != self._n:
            return
        self.rtts.append((t1 - self._t0) / 1000.0)
        self._n += 1
        if self._n >= self.rounds:
            self.stop()
        else:
            self._send()


def _mixteam_block(rounds: int, workdir: Path) -> list[float]:
    endpoint = free_endpoint()
    driver_settings = PeerSettings(name="driver", kind="bench-driver", team=TEAM,
                                   zenoh=ZenohSettings(mode="peer", listen=(endpoint,)))
    echo_settings = PeerSettings(name="echo", kind="echo", team=TEAM, params={"listen_to": "driver"},
                                 zenoh=ZenohSettings(mode="peer", connect=(endpoint,)))
    return _probe_echo(driver_settings, echo_settings, rounds, workdir / "echo.json", "mixteam echo")


def _probe_echo(driver_settings: PeerSettings, echo_settings: PeerSettings, rounds: int, spec: Path,
                what: str) -> list[float]:
    """Start the echo peer as its own process, send it ``rounds`` probes one after another; the round trips (us)."""
    spec.write_bytes(msgspec.json.encode(echo_settings))
    driver = _Driver(driver_settings, rounds, "echo")
    proc = subprocess.Popen([sys.executable, "-m", "deploy.run.peer_main", str(spec)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        timer = threading.Timer(120, driver.stop, args=(1,))
        timer.start()
        driver.run()
        timer.cancel()
    finally:
        proc.terminate()
        proc.wait(10)
    if len(driver.rtts) < rounds:
        raise RuntimeError(f"{what} answered {len(driver.rtts)} of {rounds} probes")
    return driver.rtts


def _routed_block(rounds: int, workdir: Path, secure: bool) -> list[float]:
    """Driver and echo as clients of a router, as in a team: plain, or with TLS + usrpwd + ACL."""
    from deploy.team.security import make_keys, router_config
    from deploy.team.teamfile import PeerEntry, TeamFile

    port = free_endpoint().rsplit(":", 1)[1]
    endpoint = f"{'tls' if secure else 'tcp'}/127.0.0.1:{port}"
    team = TeamFile(team=TEAM, scenario="bench", peers=(PeerEntry(name="driver", kind="bench-driver"),
                                                       PeerEntry(name="echo", kind="echo")))
    router_conf, cred, ca = "", {}, ""
    if secure:
        keys = make_keys(team, workdir / f"keys-{port}")
        path = workdir / f"router-{port}.json"
        path.write_text(json.dumps(router_config(team, keys, tls=True)))
        router_conf, ca = str(path), str(keys.ca)
        cred = {n: str(keys.credential(n)) for n in ("driver", "echo")}

    def net(name: str) -> ZenohSettings:
        return ZenohSettings(mode="client", connect=(endpoint,), credential=cred.get(name, ""), root_ca=ca)

    with open_session(ZenohSettings(mode="router", listen=(endpoint,), router_config=router_conf)):
        echo_settings = PeerSettings(name="echo", kind="echo", team=TEAM, params={"listen_to": "driver"}, zenoh=net("echo"))
        driver_settings = PeerSettings(name="driver", kind="bench-driver", team=TEAM, zenoh=net("driver"))
        return _probe_echo(driver_settings, echo_settings, rounds, workdir / "echo-routed.json",
                           f"{'secure' if secure else 'plain'} routed echo")


def _raw_block(rounds: int, size: int) -> list[float]:
    endpoint = free_endpoint()
    ping, pong = f"{TEAM}/raw/ping", f"{TEAM}/raw/pong"
    payload = bytes(size)
    rtts: list[float] = []
    with open_session(ZenohSettings(mode="peer", listen=(endpoint,))) as session:
        pub = session.declare_publisher(ping)
        sub = session.declare_subscriber(pong)  # Zenoh's default FIFO channel
        alive = session.liveliness().declare_subscriber(pong, history=True)
        proc = subprocess.Popen([sys.executable, "-m", "deploy.bench.echo", endpoint, ping, pong],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            if alive.recv() is None:
                raise RuntimeError("the raw echo did not come up")
            time.sleep(0.2)
            for _ in range(rounds):
                t0 = time.perf_counter_ns()
                pub.put(payload)
                sub.recv()
                rtts.append((time.perf_counter_ns() - t0) / 1000.0)
            pub.put(b"stop")
            proc.wait(10)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            alive.undeclare()
            sub.undeclare()
            pub.undeclare()
    return rtts


def payload_size() -> int:
    return len(codec.encode(codec.make(TEAM, "driver", 123456, 1234.5, Probe(n=123456, action=ACTION))))


def run(progress=None, quick: bool = False) -> dict:
    """Alternate blocks of raw and mixteam round trips, so both see the same machine load."""
    blocks, rounds, warmup = (2, 300, 50) if quick else (5, 2000, 200)
    size = payload_size()
    raw: list[float] = []
    mix: list[float] = []
    routed: list[float] = []
    secure: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        for b in range(blocks):
            raw += _raw_block(rounds + warmup, size)[warmup:]
            mix += _mixteam_block(rounds + warmup, Path(tmp))[warmup:]
            routed += _routed_block(rounds + warmup, Path(tmp), secure=False)[warmup:]
            secure += _routed_block(rounds + warmup, Path(tmp), secure=True)[warmup:]
            if progress:
                progress(f"block {b + 1}/{blocks}: raw median {statistics.median(raw):.1f} us, "
                         f"mixteam median {statistics.median(mix):.1f} us, through a router "
                         f"{statistics.median(routed):.1f} us, with TLS+ACL {statistics.median(secure):.1f} us")
    raw_median, mix_median = statistics.median(raw), statistics.median(mix)
    routed_median, secure_median = statistics.median(routed), statistics.median(secure)
    return {
        "payload_bytes": size,
        "round_trips": len(mix),
        "mixteam_median_us": round(mix_median, 2),
        "mixteam_p99_us": round(_percentile(mix, 0.99), 2),
        "raw_median_us": round(raw_median, 2),
        "raw_p99_us": round(_percentile(raw, 0.99), 2),
        "ratio": round(mix_median / raw_median, 3),
        "routed_median_us": round(routed_median, 2),  # two clients of a plain router (a team's topology)
        "routed_p99_us": round(_percentile(routed, 0.99), 2),
        "secure_median_us": round(secure_median, 2),  # the same through TLS + usrpwd + the team's ACL
        "secure_p99_us": round(_percentile(secure, 0.99), 2),
        "secure_ratio": round(secure_median / routed_median, 3),
        "targets": {"ratio": "<= 1.2", "secure_ratio": "(issue #16: a figure, no target)"},
    }
