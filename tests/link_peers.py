"""Two mixteam peers for the link test (tests/test_netns.py): a talker that owns a clock and, every tick, publishes
the schedule and a dispatch to the listener; a listener, on the other host, that writes down every message its
loop was handed. Run as ``python -m tests.link_peers talker|listener|router ENDPOINT OUT``."""
from __future__ import annotations

import json
import logging
import sys

from protocols.clock import ClockSpec
from protocols.messages import Dispatch, Envelope, Schedule, Tick
from protocols.peer import Peer
from protocols.session import PeerSettings, ZenohSettings, open_session

TEAM = "linktest"


class Talker(Peer):
    kind = "link-talker"

    def setup(self) -> None:
        self.clock.start(0, 0.0)  # no launcher hands it tick 0

    def on_tick(self, tick: Tick) -> None:
        self.publish(self.keys.schedule, Schedule(entries=(), makespan=float(tick.tick)))
        self.publish(self.keys.command("listener"), Dispatch(member="listener", subtask=f"s{tick.tick}",
                                                             earliest_start=tick.time, latest_start=tick.time))


class Listener(Peer):
    kind = "link-listener"

    def setup(self) -> None:
        self.got: list[tuple[str, str, int]] = []
        for key in (self.keys.schedule, self.keys.command(self.name)):
            self.subscribe(key, lambda env, k=key: self.on_message(k, env))

    def on_message(self, key: str, env: Envelope) -> None:
        self.got.append((key, env.sender, env.seq))

    def teardown(self) -> None:
        with open(self.params["out"], "w") as f:
            json.dump({"got": self.got, "stamps": self.stamps}, f)


def main(role: str, endpoint: str, out: str) -> int:
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format=f"%(asctime)s %(levelname)s {role}: %(message)s")
    if role == "router":
        import signal
        import threading
        session = open_session(ZenohSettings(mode="router", listen=(endpoint,)))
        done = threading.Event()
        signal.signal(signal.SIGTERM, lambda *_: done.set())
        done.wait()
        session.close()
        return 0
    if role == "talker":
        settings = PeerSettings(name="talker", kind=Talker.kind, team=TEAM,
                                zenoh=ZenohSettings(mode="client", connect=(endpoint,)),
                                own_clock=ClockSpec("realtime", 0.05, 1.0))
        return Talker(settings).run()
    settings = PeerSettings(name="listener", kind=Listener.kind, team=TEAM, params={"out": out},
                            zenoh=ZenohSettings(mode="client", connect=(endpoint,), lease_ms=3000))
    return Listener(settings).run()


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:4]))
