"""The far end of the protocol benchmark: echoes probes back, through mixteam's
layer (``EchoPeer``) or through raw Zenoh (``python -m deploy.bench.echo ENDPOINT PING PONG``)."""
from __future__ import annotations

import sys

import msgspec

from protocols.messages import Envelope, Probe
from protocols.peer import Peer
from protocols.session import ZenohSettings, open_session


class EchoSettings(msgspec.Struct, frozen=True):
    listen_to: str = "driver"


class EchoPeer(Peer):
    kind = "echo"
    settings_type = EchoSettings

    def setup(self) -> None:
        self.subscribe(self.keys.action(self.params.listen_to), self.on_probe)

    def on_probe(self, env: Envelope) -> None:
        if isinstance(env.body, Probe):
            self.publish(self.keys.action(self.name), env.body)


def raw_echo(connect: str, ping: str, pong: str) -> int:
    """Echo every payload on ``ping`` to ``pong`` with nothing but Zenoh's own API."""
    with open_session(ZenohSettings(mode="peer", connect=(connect,))) as session:
        pub = session.declare_publisher(pong)
        sub = session.declare_subscriber(ping)  # Zenoh's default FIFO channel
        token = session.liveliness().declare_token(pong)
        while True:
            sample = sub.recv()
            if sample.payload.to_bytes() == b"stop":
                break
            pub.put(sample.payload)
        token.undeclare()
        sub.undeclare()
        pub.undeclare()
    return 0


if __name__ == "__main__":
    _, connect, ping, pong = sys.argv  # python -m deploy.bench.echo ENDPOINT PING_KEY PONG_KEY
    sys.exit(raw_echo(connect, ping, pong))
