"""Entry point of one peer process: ``python -m deploy.run.peer_main SPEC.json``.

With ``MIXTEAM_PROFILE=DIR`` in the launcher's environment every peer runs under cProfile and writes
``DIR/<name>-<instance>.prof`` when it ends (where a simulated second goes, peer by peer:
``python -m pstats DIR/world-0.prof``)."""
from __future__ import annotations

import logging
import os
import sys
from pathlib import Path

import msgspec

from deploy.run.orphans import die_with_parent
from deploy.team.registry import peer_class
from protocols.session import PeerSettings

PROFILE_ENV = "MIXTEAM_PROFILE"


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
    folder = os.environ.get(PROFILE_ENV)
    if not folder:
        return peer.run()
    import cProfile

    profile = cProfile.Profile()
    try:
        return profile.runcall(peer.run)
    finally:
        Path(folder).mkdir(parents=True, exist_ok=True)
        profile.dump_stats(str(Path(folder) / f"{settings.name}-{settings.restarted}.prof"))


if __name__ == "__main__":
    sys.exit(main())
