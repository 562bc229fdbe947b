"""Self-contained HTML playback: the scene and animation recorded without a server.

:class:`RecordingWindow` stands in for meshcat's server connection: it keeps the scene tree the
server would keep, and :meth:`~RecordingWindow.get_scene` writes it out, like meshcat's
``Visualizer.static_html()``, as one HTML page with meshcat's viewer (three.js included) inline and
every command embedded, so the page plays offline from a file.

Seeking (a small documented hook): opened with the URL fragment ``#t=SECONDS``, or after a call to
``window.ernieSeek(SECONDS)``, the page pauses the animation at that playback time [s]. The
fragment is re-read on ``hashchange``. ``document.body.dataset.ernieReady`` is ``"1"`` once every
command has been applied.
"""

from __future__ import annotations

import base64
import html as html_lib
from collections.abc import Sequence
from pathlib import Path

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk
from meshcat.servers.zmqserver import VIEWER_ROOT

from ..result import GaitResult
from .player import SceneInfo, draw_gaits

_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  function bytes(b64) {{
    var s = atob(b64), a = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
    return a;
  }}
  commands.forEach(function (c) {{ viewer.handle_command_bytearray(bytes(c)); }});
  // seek hook: #t=SECONDS pauses the animation at that playback time
  window.ernieSeek = function (t) {{
    viewer.animator.pause();
    viewer.animator.seek(t);
    viewer.animator.display_progress(t);
  }};
  function fromHash() {{
    var m = /(?:^#|&)t=([0-9.eE+-]+)/.exec(window.location.hash);
    if (m) window.ernieSeek(parseFloat(m[1]));
  }}
  window.addEventListener("hashchange", fromHash);
  fromHash();
  document.body.dataset.ernieReady = "1";
}})();
</script>
</body>
</html>
"""


class RecordingWindow:
    """A meshcat window that records commands into a scene tree instead of sending them."""

    def __init__(self, title: str = "ERNIE gaits"):
        self.tree = SceneTree()
        self.title = title
        self.web_url = None

    def send(self, command) -> None:
        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "delete":
            if path:
                find_node(self.tree, path[:-1]).pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        else:
            raise ValueError(f"meshcat command {kind!r} cannot be recorded")

    def commands(self) -> list[bytes]:
        """Every recorded command, objects before transforms, animations last."""
        nodes = list(walk(self.tree))
        out = []
        for node in nodes:
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        out.extend(node.animation for node in nodes if node.animation is not None)
        return out

    def get_scene(self) -> str:
        """The standalone HTML page (what ``Visualizer.static_html()`` returns)."""
        viewer_js = (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
        commands = ",\n".join(f'    "{base64.b64encode(c).decode("ascii")}"' for c in self.commands())
        return _PAGE.format(title=html_lib.escape(self.title), viewer_js=viewer_js, commands=commands)

    def open(self):
        raise NotImplementedError("a recording has no server to open; write it with write_html")


def recording_visualizer(title: str = "ERNIE gaits") -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` that records (no server); ``vis.static_html()`` gives the page."""
    return meshcat.Visualizer(window=RecordingWindow(title))


def gait_html(results: GaitResult | Sequence[GaitResult], steps: int = 4, speed_factor: float = 1.0,
              labels: Sequence[str] | None = None, *, title: str = "ERNIE gaits", show_robots: bool = True,
              repetitions: int = 1) -> tuple[str, SceneInfo]:
    """The self-contained HTML page of gaits walking (see :func:`draw_gaits` for the arguments)."""
    vis = recording_visualizer(title)
    info = draw_gaits(vis, results, steps=steps, speed_factor=speed_factor, labels=labels,
                      show_robots=show_robots, repetitions=repetitions)
    return vis.static_html(), info


def write_html(results: GaitResult | Sequence[GaitResult], path: str | Path, steps: int = 4, speed_factor: float = 1.0,
               labels: Sequence[str] | None = None, **kwargs) -> Path:
    """Write one HTML file that plays the gaits offline (no server); returns its path.

    Keyword arguments as :func:`gait_html` (``title``, ``show_robots``, ``repetitions``).
    """
    page, _ = gait_html(results, steps, speed_factor, labels, **kwargs)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(page, encoding="utf-8")
    return path


def show_gaits(results: GaitResult | Sequence[GaitResult], steps: int = 4, speed_factor: float = 1.0,
               labels: Sequence[str] | None = None, height: int = 480, **kwargs):
    """A notebook display of the playback: an ``IPython.display.HTML`` iframe holding the page.

    Self-contained, so it works with the kernel on another machine and in exported notebooks.
    """
    from IPython.display import HTML

    page, _ = gait_html(results, steps, speed_factor, labels, **kwargs)
    srcdoc = html_lib.escape(page, quote=True)
    return HTML(f'<div style="height: {int(height)}px; width: 100%; resize: both; overflow: hidden">'
                f'<iframe srcdoc="{srcdoc}" style="width: 100%; height: 100%; border: none"></iframe></div>')
