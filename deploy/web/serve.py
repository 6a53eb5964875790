"""Serve an ASGI app (Starlette) with uvicorn on its own thread, so that a peer or the launcher can
run a page beside its Zenoh session. Nothing is fetched from outside: the pages are files of ours."""
from __future__ import annotations

import socket
import threading
import time

import uvicorn


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


class PageServer:
    """``PageServer(app, host, port).start()`` -> the URL; ``stop()`` ends it. Port 0 picks a free one."""

    def __init__(self, app, host: str = "127.0.0.1", port: int = 0):
        self.host, self.port = host, port or free_port(host)
        self._server = uvicorn.Server(uvicorn.Config(app, host=self.host, port=self.port, log_level="warning",
                                                     lifespan="off", ws="websockets-sansio"))
        self._server.install_signal_handlers = lambda: None  # the peer's own handlers stay in charge
        self._thread = threading.Thread(target=self._server.run, name="page-server", daemon=True)

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"

    def start(self, timeout: float = 10.0) -> str:
        self._thread.start()
        end = time.monotonic() + timeout
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > end:
                raise RuntimeError(f"the page server did not start on {self.host}:{self.port}")
            time.sleep(0.01)
        return self.url

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(5.0)
