"""The 3D view of a team session (WebGL2, ours): live beside the launcher's router, over a recording, or as one
self-contained HTML file (deploy/web/view3d/server.py, static_page.py; the data: timeline.py)."""
from .server import View3D, serve_recording
from .static_page import write_static_page
from .timeline import Timeline

__all__ = ["View3D", "serve_recording", "write_static_page", "Timeline", "start_for_launcher"]


def start_for_launcher(session, team: str, address: str, out, console) -> View3D:
    """The launcher's hook: serve the live 3D view of ``team`` beside its router; the URL is printed and written
    to ``out/view3d.url`` (for a script that opens the page)."""
    view = View3D(session, team, address)
    url = view.start()
    tmp = out / "view3d.url.part"
    tmp.write_text(url + "\n")
    tmp.replace(out / "view3d.url")  # whole or not at all, for a reader polling for it
    console.print(f"[bold]3D view: {url}[/]")
    return view
