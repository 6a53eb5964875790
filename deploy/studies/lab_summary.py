"""A lab study's summary page (STUDYDIR/export/summary.html, written with the tables by ``mixteam export``): per
condition, the SA score (001 eqs. 1-2) and each questionnaire scale, with people and simulated participants in
separate rows, never pooled. Descriptives only: the tests of the simulated studies (deploy/studies/fetchbuild.py)
need every participant in every condition, which a between-participants study (001 experiment 1, 004) has not."""
from __future__ import annotations

from pathlib import Path

import pandas as pd

from deploy.reports.html import esc, fmt, page, table

FOOTER = "mixteam export: descriptives of a lab study; people and simulated participants apart"


def _who(df: pd.DataFrame) -> pd.Series:
    return df["simulated"].map({True: "simulated", False: "people"})


def _describe(df: pd.DataFrame, by: list[str], value: str) -> list[tuple]:
    rows = []
    d = df.dropna(subset=[value])
    if d.empty:
        return rows
    d = d.assign(who=_who(d))
    for key, g in d.groupby(by + ["who"], dropna=False, sort=True, observed=True):
        x = g[value].astype(float)
        rows.append((*key, len(x), fmt(x.mean()), fmt(x.std(ddof=1)) if len(x) > 1 else "—", fmt(x.median())))
    return rows


def summary_html(t: dict[str, pd.DataFrame], title: str) -> str:
    parts = []
    p = t["participants"]
    if not p.empty:
        counts = p.assign(who=_who(p)).groupby(["who", "status"]).size().reset_index(name="n")
        parts.append("<h2>Participants</h2>" + table(["who", "status", "n"], counts.itertuples(index=False)))
    sa = t["sa_scores"]
    if not sa.empty and "question" in sa:
        order = ["1", "5", "9", "13", "17", "fig3", "total"]
        sa = sa.assign(question=pd.Categorical(sa["question"].astype(str), categories=order, ordered=True))
        rows = _describe(sa, ["condition", "question"], "score")
        parts.append("<h2>SA score (001 eqs. 1-2; 0 is perfect)</h2>"
                     + table(["condition", "question", "who", "n", "mean", "sd", "median"], rows)
                     + "<p>fig3: questions 1, 5, 9 and 13 (001 Fig. 3). Question 17, and so the total, is not scored for "
                       "a session concluded after the probe (see the sagat table's note).</p>")
    sc = t["scales"]
    if not sc.empty and "scale" in sc:
        rows = _describe(sc, ["questionnaire", "scale", "condition"], "score")
        parts.append("<h2>Questionnaire scales (item means, reverse-scored items reversed)</h2>"
                     + table(["questionnaire", "scale", "condition", "who", "n", "mean", "sd", "median"], rows))
        items = t["items"]
        if not items.empty and items["placeholder"].astype(bool).any():
            qs = sorted(items[items["placeholder"].astype(bool)]["questionnaire"].unique())
            parts.append(f"<p><b>Placeholders:</b> {esc(', '.join(qs))} hold placeholder items, not the published "
                         "instruments.</p>")
    if not parts:
        parts.append("<p>No data yet.</p>")
    return page(title, "Descriptives per condition; people and simulated participants in separate rows.",
                "".join(parts), FOOTER)


def write_summary(t: dict[str, pd.DataFrame], folder: Path, title: str) -> Path:
    path = Path(folder) / "summary.html"
    path.write_text(summary_html(t, title))
    return path


__all__ = ["summary_html", "write_summary"]
