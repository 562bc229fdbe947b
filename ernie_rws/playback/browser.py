"""Screenshots of a playback page in headless Chromium (software WebGL), for tests and pictures.

Uses the browser's own ``--screenshot`` with a virtual-time budget, so no driver is needed; the
animation time is chosen with the page's ``#t=SECONDS`` hook (:mod:`.html`).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path

from ..errors import PlaybackError

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
INSTALL_HINT = "install it with: apt-get install chromium"
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
    "--disable-default-apps", "--disable-extensions", "--hide-scrollbars", "--mute-audio",
)


def find_chromium() -> str | None:
    """Path of a Chromium (``$CHROMIUM`` first, then ``/usr/bin/chromium`` and the PATH), or None."""
    candidates = [os.environ.get("CHROMIUM"), "/usr/bin/chromium"] + [shutil.which(n) for n in CHROMIUM_NAMES]
    for c in candidates:
        if c and os.path.isfile(c) and os.access(c, os.X_OK):
            return c
    return None


def screenshot(html: str | Path, png: str | Path, t: float | None = None, *, size: tuple[int, int] = (1000, 700),
               budget_ms: int = 3000, timeout: float = 90.0, chromium: str | None = None) -> Path:
    """Render ``html`` in headless Chromium and write a PNG of ``size`` (width, height) [px].

    t: animation time [s] to pause at (None: let the animation play for ``budget_ms`` of
    virtual time). Raises :class:`PlaybackError` if no browser is found or no picture is made.
    """
    chromium = chromium or find_chromium()
    if chromium is None:
        raise PlaybackError("chromium", None, f"a headless Chromium on the PATH ({INSTALL_HINT})")
    html, png = Path(html).resolve(), Path(png).resolve()
    url = html.as_uri() + ("" if t is None else f"#t={float(t):.6f}")
    png.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="ernie-chromium-") as profile:
        args = [chromium, *FLAGS, f"--user-data-dir={profile}", f"--window-size={size[0]},{size[1]}",
                f"--virtual-time-budget={int(budget_ms)}", f"--screenshot={png}", url]
        # its own process group, so that a hung browser is ended with all of its helpers
        proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                start_new_session=True)
        try:
            _, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise PlaybackError("chromium screenshot", f"no picture within {timeout} s", "a browser that finishes") from None
    if not png.is_file() or png.stat().st_size == 0:
        tail = stderr.decode("utf-8", "replace")[-2000:]
        raise PlaybackError("chromium screenshot", f"exit code {proc.returncode}, no {png.name}", f"a PNG; stderr: {tail}")
    return png
