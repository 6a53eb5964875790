"""The experimenter's live view of a running team or a replay (deploy/web/live/view.py)."""
from .view import LiveView, parse_address

__all__ = ["LiveView", "parse_address", "start_for_launcher"]


def start_for_launcher(session, team, clock_mode: str, address: str, out, console) -> LiveView:
    """The launcher's hook: serve the live view of ``team`` beside its router; the URL is printed and
    written to ``out/live.url`` (for a script that opens the page)."""
    members = [(p.name, p.kind) for p in team.peers]
    view = LiveView(session, team.team, members, mode=clock_mode, address=address)
    url = view.start()
    tmp = out / "live.url.part"
    tmp.write_text(url + "\n")
    tmp.replace(out / "live.url")  # whole or not at all, for a reader polling for it
    console.print(f"[bold]live view: {url}[/]")
    return view
