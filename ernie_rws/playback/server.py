"""A meshcat server bound to the loopback interface only.

meshcat's own ``meshcat-server`` binds its ZeroMQ socket to 127.0.0.1 but its web server (tornado
``app.listen(port)``) to every interface. :class:`LoopbackBridge` binds both to ``host``.
Run as ``python -m ernie_rws.playback.server [--host 127.0.0.1]``; it prints ``zmq_url=...`` and
``web_url=...`` like meshcat's server.
"""

from __future__ import annotations

import argparse
import atexit
import os
import select
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

from ..errors import PlaybackError

LOOPBACK = "127.0.0.1"


@dataclass
class MeshcatServer:
    """A running server subprocess and its URLs."""

    process: subprocess.Popen
    zmq_url: str
    web_url: str

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def start_server(host: str = LOOPBACK, timeout: float = 30.0) -> MeshcatServer:
    """Start a meshcat server subprocess on ``host`` and wait for its URLs (``timeout`` [s])."""
    args = [sys.executable, "-u", "-m", "ernie_rws.playback.server", "--host", host]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                            start_new_session=True, env=dict(os.environ))
    urls: dict[str, str] = {}
    buffer = b""
    deadline = time.monotonic() + timeout
    while len(urls) < 2:
        remaining = deadline - time.monotonic()
        ready, _, _ = select.select([proc.stdout], [], [], max(remaining, 0.0))
        if not ready:
            proc.kill()
            proc.wait()
            raise PlaybackError("meshcat server", f"no URLs within {timeout} s", "a server that starts")
        chunk = os.read(proc.stdout.fileno(), 4096)
        if not chunk:
            proc.wait()
            raise PlaybackError("meshcat server", f"exited with code {proc.returncode}", "a server that starts")
        buffer += chunk
        *lines, buffer = buffer.split(b"\n")
        for line in lines:
            key, _, value = line.decode("utf-8", "replace").strip().partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
    # keep draining the pipe, so that a chatty server never blocks on a full one
    threading.Thread(target=_drain, args=(proc.stdout.fileno(),), daemon=True).start()
    server = MeshcatServer(proc, urls["zmq_url"], urls["web_url"])
    atexit.register(server.close)
    return server


def _drain(fd: int) -> None:
    while os.read(fd, 4096):
        pass


def main(argv: list[str] | None = None) -> None:
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=self.host, **kw)
            return app

    parser = argparse.ArgumentParser(description="meshcat server bound to one interface")
    parser.add_argument("--host", default=LOOPBACK)
    args = parser.parse_args(argv)
    bridge = LoopbackBridge(host=args.host)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
