"""A team across hosts, on this machine: Linux network namespaces joined by a veth pair (addresses of our
own, 10.231.x.0/30, only inside the namespaces this test creates and removes). The launcher and its router
listen on the non-loopback address in one namespace (security on, as off loopback: credentials and TLS
from ``mixteam keys``), the example device member joins as the robot from the other. The test cuts the link
during the session: the member's lease runs out and the team reports it gone (the recorder's
``member_down``, the planner hands the robot's work back); the link comes back and the member rejoins
(``member_up``); the experimenter then ends the session, and every process and the namespaces go."""
from __future__ import annotations

import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time

import pytest

from .conftest import DEMO, REPO
from .test_device_member import EXAMPLE, external_fetch

PY = sys.executable
END_SESSION = """
import sys, time, zenoh
from protocols import codec
from protocols.keys import TeamKeys
from protocols.messages import SessionEnd
from protocols.session import ZenohSettings, open_session
endpoint, team, cred, ca = sys.argv[1:5]
keys = TeamKeys(team)
s = open_session(ZenohSettings(mode="client", connect=(endpoint,), credential=cred, root_ca=ca))
env = codec.make(team, "experimenter", int(time.time()), 0.0, SessionEnd(reason="the link test is over"))
s.put(keys.session, codec.encode(env), congestion_control=zenoh.CongestionControl.BLOCK)
time.sleep(0.5)
s.close()
"""


def sh(*cmd: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, check=check)


@pytest.fixture
def two_hosts():
    """Namespaces ``a`` (the router's host) and ``b`` (the device's host) and the veth link between them."""
    tag = f"{os.getpid() % 100000}"
    a, b = f"mta{tag}", f"mtb{tag}"
    va, vb = f"vma{tag}", f"vmb{tag}"
    net = 10 + os.getpid() % 200
    ip_a, ip_b = f"10.231.{net}.1", f"10.231.{net}.2"
    probe = sh("ip", "netns", "add", a, check=False)
    if probe.returncode != 0:
        pytest.skip(f"`ip netns add` is not permitted here: {probe.stderr.strip() or probe.returncode}")
    try:
        sh("ip", "netns", "add", b)
        sh("ip", "link", "add", va, "type", "veth", "peer", "name", vb)
        sh("ip", "link", "set", va, "netns", a)
        sh("ip", "link", "set", vb, "netns", b)
        for ns, dev, addr in ((a, va, ip_a), (b, vb, ip_b)):
            sh("ip", "-n", ns, "addr", "add", f"{addr}/30", "dev", dev)
            sh("ip", "-n", ns, "link", "set", dev, "up")
            sh("ip", "-n", ns, "link", "set", "lo", "up")
        yield {"a": a, "b": b, "dev_b": vb, "ip_a": ip_a, "ip_b": ip_b}
    finally:
        sh("ip", "netns", "del", b, check=False)  # deleting a namespace removes its end of the veth pair
        sh("ip", "netns", "del", a, check=False)
        sh("ip", "link", "del", va, check=False)


def alive_rows(db, member: str) -> list[tuple[str, float]]:
    try:
        con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5)
        try:
            return con.execute("SELECT kind, wall FROM messages WHERE kind IN ('member_up', 'member_down') AND key "
                               "LIKE ? ORDER BY id", (f"%/alive/{member}",)).fetchall()
        finally:
            con.close()
    except sqlite3.OperationalError:
        return []


def wait_rows(db, member: str, count: int, timeout: float) -> list[tuple[str, float]]:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        rows = alive_rows(db, member)
        if len(rows) >= count:
            return rows
        time.sleep(0.2)
    return alive_rows(db, member)


@pytest.mark.timeout(420)
def test_member_on_another_host_leaves_when_the_link_is_cut_and_rejoins(tmp_path, two_hosts):
    h = two_hosts
    port = 20000 + os.getpid() % 20000
    text = external_fetch(DEMO, speed=2.0).replace("[[peers]]", f'[zenoh]\nrouter = "tcp/{h["ip_a"]}:{port}"\n\n'
                                                    f'[security]\nkeys = "{tmp_path / "keys"}"\n\n[[peers]]', 1)
    team = tmp_path / "team.toml"
    team.write_text(text)
    keys = sh(PY, "-m", "deploy.cli", "keys", str(team), "--out", str(tmp_path / "keys"), "--host", h["ip_a"], check=False)
    assert keys.returncode == 0, keys.stderr
    out = tmp_path / "run"
    launcher = subprocess.Popen(["ip", "netns", "exec", h["a"], PY, "-m", "deploy.cli", "run", str(team), "--out", str(out)],
                                cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    device = None
    try:
        seen = ""
        end = time.monotonic() + 90
        while "waiting for external members" not in seen and time.monotonic() < end and launcher.poll() is None:
            seen += launcher.stdout.readline()
        m = re.search(r"router on (\S+?),", seen)
        assert m, f"the launcher did not start its router:\n{seen}"
        endpoint = m.group(1)
        assert endpoint.startswith("tls/") and h["ip_a"] in endpoint  # off loopback: credentials and TLS
        device = subprocess.Popen(["ip", "netns", "exec", h["b"], PY, str(EXAMPLE), "--connect", endpoint, "--team", "demo",
                                   "--name", "fetch", "--credential", str(tmp_path / "keys" / "credentials" / "fetch.json"),
                                   "--ca", str(tmp_path / "keys" / "ca.pem"), "--lease-ms", "3000", "--max-wall", "300"],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        db = out / "session.sqlite"
        assert wait_rows(db, "fetch", 1, 60)[:1] and alive_rows(db, "fetch")[0][0] == "member_up"
        time.sleep(3.0)  # the session runs with the robot for a while

        cut = time.time()
        sh("ip", "-n", h["b"], "link", "set", h["dev_b"], "down")
        rows = wait_rows(db, "fetch", 2, 30)
        assert [k for k, _ in rows][:2] == ["member_up", "member_down"], rows
        gone_after = rows[1][1] - cut

        back = time.time()
        sh("ip", "-n", h["b"], "link", "set", h["dev_b"], "up")
        rows = wait_rows(db, "fetch", 3, 60)
        assert [k for k, _ in rows][:3] == ["member_up", "member_down", "member_up"], rows
        rejoined_after = rows[2][1] - back
        print(f"link cut: fetch reported gone after {gone_after:.1f} s (lease 3 s); "
              f"link up: fetch back after {rejoined_after:.1f} s")
        assert gone_after > 1.0  # the lease ran out, nothing said goodbye

        # the experimenter ends the session from the router's host (the team's own end is the planner's and the
        # simulated participant's business, not the link's)
        end = subprocess.run(["ip", "netns", "exec", h["a"], PY, "-c", END_SESSION, endpoint, "demo",
                              str(tmp_path / "keys" / "credentials" / "experimenter.json"), str(tmp_path / "keys" / "ca.pem")],
                             cwd=REPO, capture_output=True, text=True, timeout=60)
        assert end.returncode == 0, end.stderr
        rest, _ = launcher.communicate(timeout=120)
    finally:  # the launcher stops its peers on SIGINT (Ctrl-C), then the device is stopped
        for p, sig in ((launcher, signal.SIGINT), (device, signal.SIGTERM)):
            if p is not None and p.poll() is None:
                p.send_signal(sig)
                try:
                    p.wait(30)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "completed" and "the link test is over" in summary["reason"], summary["reason"]
    con = sqlite3.connect(out / "session.sqlite")
    started = con.execute("SELECT count(*) FROM messages WHERE kind = 'ack_start' AND sender = 'fetch' "
                          "AND key LIKE '%/action/fetch'").fetchone()[0]
    con.close()
    assert started >= 1  # the member on the other host did the robot's work over the link
    planner_log = (out / "logs" / "planner.log").read_text()
    assert "the robot fetch is gone" in planner_log  # the team handed the robot's work back


def _gaps(got: list, key: str, step: int) -> tuple[list[int], int]:
    """The holes and the repeats in what the listener was handed on ``key`` (the talker numbers ``step`` a tick)."""
    seqs = [seq for k, _sender, seq in got if k == key]
    holes = [a for a, b in zip(seqs, seqs[1:]) if b - a != step]
    return holes, len(seqs)


@pytest.mark.timeout(180)
def test_a_member_whose_link_was_cut_gets_what_it_missed_in_order(tmp_path, two_hosts):
    """A listener on another host, its link cut for longer than its lease (3 s; the router drops it) and then for
    less: every schedule and every dispatch the talker published reaches it once, in order, without a hole
    (protocols.link: after the long cut from the talker's caches; the short one Zenoh's transport bridges)."""
    h = two_hosts
    endpoint = f"tcp/{h['ip_a']}:{20000 + os.getpid() % 20000}"
    out = tmp_path / "listener.json"
    run = [PY, "-m", "tests.link_peers"]
    procs = {"router": subprocess.Popen(["ip", "netns", "exec", h["a"], *run, "router", endpoint, ""], cwd=REPO)}
    try:
        time.sleep(1.0)
        procs["talker"] = subprocess.Popen(["ip", "netns", "exec", h["a"], *run, "talker", endpoint, ""], cwd=REPO)
        procs["listener"] = subprocess.Popen(["ip", "netns", "exec", h["b"], *run, "listener", endpoint, str(out)],
                                             cwd=REPO, stderr=subprocess.PIPE, text=True)
        time.sleep(4.0)
        for down_s in (7.0, 1.0):  # past the lease, then within it
            sh("ip", "-n", h["b"], "link", "set", h["dev_b"], "down")
            time.sleep(down_s)
            sh("ip", "-n", h["b"], "link", "set", h["dev_b"], "up")
            time.sleep(6.0)
        procs["listener"].send_signal(signal.SIGTERM)
        _, err = procs["listener"].communicate(timeout=30)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
                try:
                    p.wait(20)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait()
    rec = json.loads(out.read_text())
    got = rec["got"]
    for key in ("mixteam/linktest/schedule", "mixteam/linktest/command/listener"):
        holes, n = _gaps(got, key, 3)  # a tick: the schedule, the dispatch, the tick
        assert n > 200 and holes == [], (key, n, holes[:10])  # (without protocols.link: a hole of about 7 s)
    assert "the link is cut" in err and "the link is back" in err, err[-3000:]
    assert rec["stamps"]["missed_on_cut"] >= 2 * 20 * 3  # at least 3 s of 20 ticks a second, on both keys
