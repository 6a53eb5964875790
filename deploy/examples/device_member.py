#!/usr/bin/env python3
"""A robot member written from the protocol alone: zenoh, a MessagePack codec and
protocols/schema/messages.schema.json. It imports nothing of mixteam, so that a driver in another
language can do the same step by step (docs/tablet.md "Devices on other hosts", protocols/schema/PROTOCOL.md).

It joins a running kitting team as its robot (a team file names it `external = true`, `lockstep = false`):

1. open a Zenoh session in client mode connected to the team's router (``--connect``, printed by
   ``mixteam run``; with a secured team also ``--credential credentials/<me>.json --ca ca.pem``);
2. subscribe to ``mixteam/<team>/clock/tick`` (simulation time: stamp every message with the last tick's
   ``time``) and ``mixteam/<team>/command/<me>`` (the planner's ``command``: a Table II action R1-R6);
3. declare the liveliness token ``mixteam/<team>/alive/<me>`` (the launcher starts the session once
   every member's token is up; the team sees the member gone when it goes);
4. for a physical command (R1, R3, R4) publish ``ack_start`` on ``mixteam/<team>/action/<me>``, do the
   work, then ``ack_finish`` (``ok`` false with a ``detail`` if it failed); R2, R5, R6 need no work;
5. every envelope is ``{v, team, sender, seq, time, body}``: ``sender`` is me, ``seq`` grows with every
   message I send (a peer drops a message whose seq does not grow: a replay).

Here the "work" is the time a Fetch takes in the paper's setting (000 IV.A: 25 s from its near table,
45 s from its far one, 15 s to return a block on the conveyor; *chosen* placeholders, as in
protocols/kitting.py), counted on the team's clock. A real driver moves the arm instead.

    python deploy/examples/device_member.py --connect tcp/127.0.0.1:7447 --team demo --name fetch
"""
from __future__ import annotations

import argparse
import json
import queue
import sys
import time
from pathlib import Path

import msgspec  # any MessagePack library does; this one is already installed with mixteam
import zenoh

SCHEMA = Path(__file__).resolve().parents[2] / "protocols" / "schema" / "messages.schema.json"
NEAR = {"pink", "green"}  # the robot's near table (000 IV.A); orange and blue lie on its far table
SECONDS = {"near": 25.0, "far": 45.0, "return": 15.0}
PHYSICAL = {"R1", "R3", "R4"}


class Schema:
    """The message kinds of messages.schema.json and their required fields: checked before every send."""

    def __init__(self, path: Path):
        doc = json.loads(path.read_text())
        if "schema version 1" not in doc.get("title", ""):
            raise SystemExit(f"{path}: this member speaks schema version 1, the file says {doc.get('title')!r}")
        self.kinds: dict[str, list[str]] = {}
        for d in doc["$defs"].values():
            kind = d.get("properties", {}).get("kind", {}).get("enum", [None])[0]
            if kind:
                self.kinds[kind] = d.get("required", [])

    def check(self, body: dict) -> dict:
        required = self.kinds.get(body.get("kind"))
        if required is None:
            raise ValueError(f"unknown kind {body.get('kind')!r}")
        missing = [f for f in required if f not in body]
        if missing:
            raise ValueError(f"{body['kind']} lacks {missing}")
        return body


class DeviceMember:
    def __init__(self, args):
        self.team, self.me = args.team, args.name
        self.prefix = f"mixteam/{self.team}"
        self.schema = Schema(Path(args.schema))
        self.seq = 0
        self.now = 0.0  # simulation time, from the last tick
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()  # Zenoh's callbacks only enqueue
        self.work: tuple[dict, float] | None = None  # (the action, when it ends in simulation time)
        self.done = 0
        self.ended = False
        conf = zenoh.Config()
        conf.insert_json5("mode", '"client"')
        conf.insert_json5("connect/endpoints", json.dumps([args.connect]))
        conf.insert_json5("scouting/multicast/enabled", "false")
        if args.credential:
            cred = json.loads(Path(args.credential).read_text())
            conf.insert_json5("transport/auth/usrpwd", json.dumps({"user": cred["user"], "password": cred["password"]}))
        if args.ca:
            conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(args.ca))
        if args.lease_ms:  # how long the router waits without hearing from me before it calls me gone
            conf.insert_json5("transport/link/tx/lease", json.dumps(args.lease_ms))
        self.session = zenoh.open(conf)
        self.pub = self.session.declare_publisher(f"{self.prefix}/action/{self.me}")
        self.subs = [self.session.declare_subscriber(f"{self.prefix}/{k}", lambda s: self.inbox.put(s.payload.to_bytes()))
                     for k in ("clock/tick", f"command/{self.me}", "session")]
        self.token = self.session.liveliness().declare_token(f"{self.prefix}/alive/{self.me}")
        print(f"{self.me} joined team {self.team} at {args.connect}", flush=True)

    def send(self, body: dict) -> None:
        env = {"v": 1, "team": self.team, "sender": self.me, "seq": self.seq, "time": self.now,
               "body": self.schema.check(body)}
        self.seq += 1
        self.pub.put(msgspec.msgpack.encode(env))

    def on_sample(self, payload: bytes) -> None:
        try:
            env = msgspec.msgpack.decode(payload)
            body = env["body"]
        except (msgspec.DecodeError, KeyError, TypeError):
            return  # not ours to judge: a peer answers what it cannot read on its own keys
        if env.get("team") != self.team:
            return
        kind = body.get("kind")
        if kind == "tick":
            self.now = float(body["time"])
            if self.work is not None and self.now >= self.work[1]:
                action, self.work = self.work[0], None
                self.send({"kind": "ack_finish", "member": self.me, "subtask": action["subtask"], "ok": True})
                self.done += 1
                print(f"t={self.now:.1f} done {action['code']} on subtask {action['subtask']}", flush=True)
        elif kind == "command" and body.get("member") == self.me:
            self.on_command(body["action"])
        elif kind == "rejection":
            print(f"t={self.now:.1f} the planner refused my {body['of_kind']}: {body['reason']}", flush=True)
        elif kind == "session_end":
            print(f"t={self.now:.1f} session over: {body['reason']}", flush=True)
            self.ended = True

    def on_command(self, action: dict) -> None:
        code = action["code"]
        if code not in PHYSICAL:
            print(f"t={self.now:.1f} {code} on subtask {action['subtask']} (said on the tablet, no motion)", flush=True)
            return
        if self.work is not None:
            print(f"t={self.now:.1f} busy: {code} ignored", flush=True)
            return
        took = SECONDS["return"] if code == "R3" else SECONDS["near" if action.get("color") in NEAR else "far"]
        self.work = (action, self.now + took)
        self.send({"kind": "ack_start", "member": self.me, "subtask": action["subtask"]})
        print(f"t={self.now:.1f} start {code} on subtask {action['subtask']} ({action.get('color')}), {took:g} s",
              flush=True)

    def run(self, limit: float) -> int:
        end = time.monotonic() + limit
        try:
            while not self.ended and time.monotonic() < end:
                try:
                    self.on_sample(self.inbox.get(timeout=0.2))
                except queue.Empty:
                    pass
        except KeyboardInterrupt:
            pass
        finally:
            self.token.undeclare()
            for s in self.subs:
                s.undeclare()
            self.pub.undeclare()
            self.session.close()
        print(f"{self.me}: {self.done} tasks done", flush=True)
        return 0 if self.ended else 3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--connect", required=True, help="the team router's endpoint, e.g. tcp/10.0.0.5:7447")
    ap.add_argument("--team", required=True, help="the team's name (team = ... in its team file)")
    ap.add_argument("--name", default="fetch", help="the member this device is (an external peer of the team file)")
    ap.add_argument("--schema", default=str(SCHEMA), help="messages.schema.json (mixteam protocol schema)")
    ap.add_argument("--credential", default="", help="credentials/<name>.json of a secured team (mixteam keys)")
    ap.add_argument("--ca", default="", help="the team CA (ca.pem), for a tls/ router")
    ap.add_argument("--lease-ms", type=int, default=0, help="Zenoh lease (ms): a lost link is noticed after it (default 10000)")
    ap.add_argument("--max-wall", type=float, default=3600.0, help="give up after this many wall seconds")
    args = ap.parse_args(argv)
    return DeviceMember(args).run(args.max_wall)


if __name__ == "__main__":
    sys.exit(main())
