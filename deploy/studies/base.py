"""A study kind: one object with its hooks, registered once (deploy/studies/kinds.py), so that a study flows
one way: the study file names its kind; the kind designs and runs its sessions, analyses them and draws its
figures (``run``); its parameter tables (``parameters``) go into the summary; the study report asks the kind
for what only it knows (``findings_html``, ``design_html``, ``captions``, ``redraw``). A new study is one new
module with one subclass, added to ``KINDS``."""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

from rich.console import Console

from deploy.reports.html import esc, table


class StudyKind:
    name: ClassVar[str] = "?"
    title: ClassVar[str] = ""  # the report's title; "" for "<name> study"
    reported: ClassVar[bool] = True  # the study's end adds its parameter tables and draws report.html
    # figure file -> (title, the paper's figure, caption)
    captions: ClassVar[dict[str, tuple[str, str, str]]] = {}
    # the study's run_*_study(path, *, participants, seed, out, jobs, console, cluster) -> summary
    runner: ClassVar[Callable[..., dict] | None] = None

    def run(self, path: Path, raw: dict[str, Any], *, participants: int | None, seed: int | None, out: Path,
            jobs: int | None, console: Console | None, cluster: str | None) -> dict:
        """Design the sessions, run them (resuming what is done), analyse them, draw the figures, write
        ``out/summary.json``; returns the summary."""
        if self.runner is None:
            raise NotImplementedError(f"the {self.name} study cannot be run")
        return self.runner(path, participants=participants, seed=seed, out=out, jobs=jobs, console=console,
                           cluster=cluster)

    def parameters(self, path: Path, raw: dict[str, Any]) -> list[dict] | None:
        """Every parameter the sessions start with, as sections of rows (deploy/studies/param_tables.py);
        None when this kind has no table."""
        return None

    def findings_html(self, summary: dict) -> str | None:
        """The findings of a summary without a ``findings`` list; None: the report's own message."""
        return None

    def design_html(self, summary: dict, design: dict) -> str:
        """The design: who took part, in which order, with which seeds."""
        sessions = summary.get("sessions") or []
        if not isinstance(sessions, list):
            return f"<p>{esc(summary.get('participants'))} simulated participants, {esc(sessions)} sessions.</p>"
        people: dict = {}
        for r in sessions:
            people.setdefault(r.get("participant"), r)
        rows = [(f"p{pid:02d}" if isinstance(pid, int) else pid, r.get("persona"), " → ".join(r.get("order", [])),
                 ", ".join(str(s.get("seed")) for s in sessions if s.get("participant") == pid))
                for pid, r in people.items()]
        return self.design_lede(summary) + table(["participant", "persona", "condition order", "session seeds"],
                                                 rows)

    def design_lede(self, summary: dict) -> str:
        return (f"<p>{esc(summary.get('participants'))} simulated participants"
                f" ({esc(', '.join(summary.get('personas', [])))}), seed {esc(summary.get('seed'))}; team file "
                f"{esc(summary.get('team', ''))}.</p>")

    def redraw(self, summary: dict, figures: Path) -> None:
        """Draw the figures again from the summary, so that an older study gets today's figures."""


class UnknownStudy(StudyKind):
    """A study folder whose summary names no kind known here: the report shows what the summary holds."""

    def __init__(self, name: str) -> None:
        self.name = name
