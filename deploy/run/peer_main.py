"""Entry point of one peer process: ``python -m deploy.run.peer_main SPEC.json``."""
from __future__ import annotations

import logging
import sys
from pathlib import Path

import msgspec

from deploy.run.orphans import die_with_parent
from deploy.team.registry import peer_class
from protocols.session import PeerSettings


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m deploy.run.peer_main SPEC.json", file=sys.stderr)
        return 2
    die_with_parent()  # a launcher that dies (SIGKILL) takes its peers with it: no orphans on the machine
    settings = msgspec.json.decode(Path(argv[0]).read_bytes(), type=PeerSettings)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr,
                        format=f"%(asctime)s %(levelname)s {settings.name}: %(message)s")
    peer = peer_class(settings.kind)(settings)
    return peer.run()


if __name__ == "__main__":
    sys.exit(main())
