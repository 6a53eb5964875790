"""The reports' HTML: one self-contained page (inline CSS, images beside it, nothing fetched from
outside), readable on a laptop and a tablet, printable to PDF (one figure per block, no page break
inside a figure or a table row)."""
from __future__ import annotations

import html
from typing import Iterable

CSS = """
:root { --ink: #222; --muted: #666; --line: #ddd; --band: #f6f6f6; --ok: #2e7d32; --bad: #c62828; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; color: var(--ink);
       margin: 0 auto; padding: 1.2rem 1.4rem 3rem; max-width: 1180px; }
h1 { font-size: 1.55rem; margin: 0 0 .2rem; }
h2 { font-size: 1.2rem; margin: 2rem 0 .6rem; border-bottom: 1px solid var(--line); padding-bottom: .2rem; }
h3 { font-size: 1rem; margin: 1.2rem 0 .4rem; }
p.lede { color: var(--muted); margin: 0 0 1rem; }
table { border-collapse: collapse; margin: .4rem 0 1rem; font-size: .92rem; }
th, td { text-align: left; padding: .3rem .6rem; border-bottom: 1px solid var(--line); vertical-align: top; }
th { background: var(--band); font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
tr { break-inside: avoid; }
.grid { display: grid; grid-template-columns: repeat(auto-fit, minmax(420px, 1fr)); gap: 0 2rem; }
.scroll { overflow-x: auto; }
.nowrap { white-space: nowrap; }
figure { margin: 1rem 0 1.6rem; break-inside: avoid; }
figure img { max-width: 100%; height: auto; border: 1px solid var(--line); }
figcaption { color: var(--muted); font-size: .9rem; margin-top: .3rem; }
figcaption b { color: var(--ink); }
.badge { display: inline-block; padding: 0 .5rem; border-radius: .7rem; font-size: .85rem; font-weight: 600; }
.yes { background: #e8f5e9; color: var(--ok); }
.no { background: #ffebee; color: var(--bad); }
.na { background: var(--band); color: var(--muted); }
.swatch { display: inline-block; width: .8rem; height: .8rem; border-radius: 2px; vertical-align: -1px;
          margin-right: .3rem; border: 1px solid rgba(0,0,0,.25); }
details { margin: .3rem 0 1rem; }
summary { cursor: pointer; color: var(--muted); }
nav a { margin-right: 1rem; }
a { color: #1f5fa8; }
footer { margin-top: 2.5rem; color: var(--muted); font-size: .85rem; }
@media (max-width: 700px) { body { padding: .8rem; font-size: 14px; } th, td { padding: .25rem .35rem; } }
@media print { body { max-width: none; padding: 0; font-size: 11pt; } nav, details > summary { display: none; }
               details { display: block; } h2 { break-after: avoid; } }
"""


def esc(x) -> str:
    return html.escape("" if x is None else str(x))


def table(headers: Iterable[str], rows: Iterable[Iterable], *, cls: str = "", num: Iterable[int] = ()) -> str:
    """A table; cells are escaped unless they are ``Raw``; columns in ``num`` align right."""
    num = set(num)
    headers = list(headers)
    head = "".join(f"<th>{esc(h)}</th>" for h in headers) if any(headers) else ""
    body = "".join("<tr>" + "".join(f"<td{' class=num' if i in num else ''}>{cell(c)}</td>" for i, c in enumerate(r))
                   + "</tr>" for r in rows)
    thead = f"<thead><tr>{head}</tr></thead>" if head else ""
    return f"<div class='scroll'><table class='{cls}'>{thead}<tbody>{body}</tbody></table></div>"


class Raw(str):
    """HTML that a table puts in as it is (already escaped)."""


def cell(c) -> str:
    return c if isinstance(c, Raw) else esc(c)


def badge(value: bool | None, yes: str = "yes", no: str = "no") -> Raw:
    if value is None:
        return Raw("<span class='badge na'>—</span>")
    return Raw(f"<span class='badge {'yes' if value else 'no'}'>{esc(yes if value else no)}</span>")


def swatch(color: str, text: str) -> Raw:
    return Raw(f"<span class='nowrap'><span class='swatch' style='background:{esc(color)}'></span>{esc(text)}</span>")


def figure(src: str, title: str, caption: str, alt: str | None = None) -> str:
    return (f"<figure><img src='{esc(src)}' alt='{esc(alt or title)}' loading='eager'>"
            f"<figcaption><b>{esc(title)}.</b> {esc(caption)}</figcaption></figure>")


RUN_FOOTER = "mixteam report. Figures are PNG files beside this page; report.pdf holds the same for a paper."


def page(title: str, lede: str, body: str, footer: str = RUN_FOOTER) -> str:
    return (f"<!doctype html><html lang='en'><head><meta charset='utf-8'>"
            f"<meta name='viewport' content='width=device-width, initial-scale=1'><title>{esc(title)}</title>"
            f"<style>{CSS}</style></head><body><h1>{esc(title)}</h1><p class='lede'>{lede}</p>{body}"
            f"<footer>{esc(footer)}</footer></body></html>")


def fmt(v, digits: int = 3) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        if v.is_integer() and abs(v) < 1e9:
            return f"{int(v)}"
        return f"{v:.{digits}g}" if abs(v) < 1000 else f"{v:.0f}"
    return "—" if v is None else str(v)
