"""The 3D view as one self-contained HTML file (``mixteam view3d RUN``, ``view3d.html`` in the run folder): the
page's CSS and JS and the whole timeline inlined, so that it opens from file:// with no server and nothing
fetched. The frames stay msgspec arrays (a 900 s session is about 1.5 MB)."""
from __future__ import annotations

from pathlib import Path

import msgspec

from .server import STATIC, model_json
from .timeline import Timeline


def _inline_script(text: str) -> str:
    return "<script>\n" + text.replace("</script", "<\\/script") + "\n</script>"


def static_page(timeline: Timeline) -> str:
    if timeline.model is None:
        raise ValueError("the timeline has no model: nothing to draw (was the world's view_every 0?)")
    html = (STATIC / "index.html").read_text()
    data = msgspec.json.encode({"model": model_json(timeline.model), "frames": timeline.since(0)}).decode()
    css = (STATIC / "view3d.css").read_text()
    swaps = {
        '<link rel="stylesheet" href="static/view3d.css">': "<style>\n" + css + "</style>",
        '<script src="static/gl.js"></script>': _inline_script((STATIC / "gl.js").read_text()),
        '<script src="static/view3d.js"></script>': _inline_script((STATIC / "view3d.js").read_text()),
        "<!--VIEW3D_DATA-->": "<script>window.VIEW3D_DATA = " + data.replace("</", "<\\/") + ";</script>",
    }
    for old, new in swaps.items():
        if old not in html:
            raise RuntimeError(f"deploy/web/view3d/static/index.html lost its {old!r}")
        html = html.replace(old, new)
    return html


def write_static_page(timeline: Timeline, path: str | Path) -> Path:
    """Write the self-contained page of ``timeline`` to ``path`` (whole or not at all)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    tmp.write_text(static_page(timeline))
    tmp.replace(path)
    return path
