"""HTML helpers of the report: escaping, tables, figures, boxes and the page template.

Plain string templates (no template engine): every piece of text that comes from data goes through
:func:`esc`. The page is self-contained: inline CSS, figures as base64 ``data:`` PNG, the 3-D view
as an ``<iframe srcdoc>``; no script or style is loaded from the network.
"""

from __future__ import annotations

import base64
import html as _html
import math
from collections.abc import Iterable, Sequence
from typing import Any

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:0;color:#1d2330;
     background:#f6f7f9;line-height:1.45}
header{background:#1f3a5f;color:#fff;padding:18px 32px}
header h1{margin:0 0 4px 0;font-size:1.6em}
header p{margin:2px 0;opacity:.9}
main{max-width:1180px;margin:0 auto;padding:12px 32px 48px 32px}
nav.toc{background:#fff;border:1px solid #d8dce3;border-radius:6px;padding:8px 18px;margin:16px 0}
nav.toc ol{margin:4px 0;columns:2}
section.sec{background:#fff;border:1px solid #d8dce3;border-radius:6px;padding:4px 22px 16px 22px;
            margin:18px 0;page-break-inside:auto}
section.sec h2{border-bottom:2px solid #1f3a5f;padding-bottom:4px}
table.data{border-collapse:collapse;margin:8px 0 4px 0;font-size:.86em}
table.data th,table.data td{border:1px solid #cdd2da;padding:3px 7px;vertical-align:top}
table.data th{background:#e9edf3;text-align:left}
table.data td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
div.tablewrap{overflow-x:auto}
figure{margin:12px 0;text-align:center}
figure img{max-width:100%;height:auto;border:1px solid #e1e4ea}
figcaption{font-size:.88em;color:#444;margin-top:4px;text-align:left}
.csv{font-size:.85em}
.box{border-radius:6px;padding:10px 14px;margin:12px 0}
.box.na{background:#f1f1f1;border:1px dashed #888;color:#444}
.box.error{background:#fde8e8;border:2px solid #c0392b;color:#7b1d14}
.box.warning{background:#fff5dc;border:2px solid #d49a00;color:#6b4d00}
.box.ok{background:#e7f6ec;border:1px solid #2e8b57;color:#1b5e38}
.box.note{background:#eef3fb;border:1px solid #8aa6d1}
.banner{font-size:1.05em}
.st-reproduced{color:#1b7a3a;font-weight:600}
.st-differs{color:#a66a00;font-weight:600}
.st-contradicted{color:#b03020;font-weight:600}
.st-not-reproducible,.st-pending{color:#666;font-weight:600}
.small{font-size:.85em;color:#555}
code{background:#eef0f4;padding:0 3px;border-radius:3px}
iframe.view3d{width:100%;height:560px;border:1px solid #cdd2da;background:#fff}
@media print{body{background:#fff} header{background:#fff;color:#000} section.sec{border:none}
  iframe.view3d{display:none} nav.toc{display:none}}
"""


def esc(text: Any) -> str:
    """HTML-escape ``str(text)`` (quotes included)."""
    return _html.escape(str(text), quote=True)


def fmt(value: Any, digits: int = 4) -> str:
    """Format a number for a table cell (``digits`` significant digits), anything else with str()."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "—"
        if math.isinf(value):
            return "∞" if value > 0 else "−∞"
        if value == 0.0:
            return "0"
        mag = abs(value)
        if 1e-3 <= mag < 1e6:
            dec = max(0, digits - 1 - math.floor(math.log10(mag)))
            return f"{value:.{dec}f}"
        return f"{value:.{digits - 1}e}"
    try:  # numpy scalars
        import numpy as np

        if isinstance(value, np.generic):
            return fmt(value.item(), digits)
    except ImportError:  # pragma: no cover
        pass
    return str(value)


def table(headers: Sequence[str], rows: Iterable[Sequence[Any]], digits: int = 4,
          raw_columns: Sequence[int] = (), css: str = "data") -> str:
    """An HTML table. Cells are escaped and numbers formatted unless their column is in ``raw_columns``."""
    raw = set(raw_columns)
    out = [f'<div class="tablewrap"><table class="{esc(css)}"><thead><tr>']
    out += [f"<th>{esc(h)}</th>" for h in headers]
    out.append("</tr></thead><tbody>")
    for row in rows:
        out.append("<tr>")
        for k, cell in enumerate(row):
            if k in raw:
                out.append(f"<td>{cell}</td>")
            elif isinstance(cell, (int, float)) and not isinstance(cell, bool):
                out.append(f'<td class="num">{esc(fmt(cell, digits))}</td>')
            else:
                out.append(f"<td>{esc(fmt(cell, digits))}</td>")
        out.append("</tr>")
    out.append("</tbody></table></div>")
    return "".join(out)


def png_img(png: bytes, alt: str) -> str:
    """An ``<img>`` with the PNG embedded as a base64 data URI."""
    b64 = base64.b64encode(png).decode("ascii")
    return f'<img src="data:image/png;base64,{b64}" alt="{esc(alt)}">'


def figure(png: bytes, caption: str, links: Sequence[tuple[str, str]] = ()) -> str:
    """A ``<figure>`` with an embedded PNG, a caption and links (label, relative href) to its data."""
    link_html = " ".join(f'<a href="{esc(href)}">{esc(label)}</a>' for label, href in links)
    cap = esc(caption) + (f' <span class="csv">[{link_html}]</span>' if link_html else "")
    return f"<figure>{png_img(png, caption)}<figcaption>{cap}</figcaption></figure>"


def box(kind: str, text_html: str) -> str:
    """A coloured box: kind in ``na``, ``error``, ``warning``, ``ok``, ``note``; content is raw HTML."""
    return f'<div class="box {esc(kind)}">{text_html}</div>'


def not_available(reason: str) -> str:
    """The box shown for a section whose module is missing or failed."""
    return box("na", f"<b>not available:</b> {esc(reason)}")


def para(text: str) -> str:
    """An escaped paragraph."""
    return f"<p>{esc(text)}</p>"


def status_span(status: str) -> str:
    """A coloured status word for the statements table."""
    cls = "st-" + status.replace(" ", "-")
    return f'<span class="{esc(cls)}">{esc(status)}</span>'


def iframe_srcdoc(page_html: str, title: str, css: str = "view3d") -> str:
    """An ``<iframe>`` whose document is ``page_html`` inlined in ``srcdoc`` (no network, no sibling file)."""
    return (f'<iframe class="{esc(css)}" title="{esc(title)}" loading="eager" '
            f'srcdoc="{_html.escape(page_html, quote=True)}"></iframe>')


def page(title: str, header_lines: Sequence[str], banner_html: str, toc: Sequence[tuple[str, str]],
         sections_html: Sequence[str], footer: str) -> str:
    """The full report page."""
    hdr = "".join(f"<p>{line}</p>" for line in header_lines)
    toc_html = "".join(f'<li><a href="#{esc(sid)}">{esc(t)}</a></li>' for sid, t in toc)
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>{esc(title)}</title>"
        f"<style>{_CSS}</style></head><body>"
        f"<header><h1>{esc(title)}</h1>{hdr}</header><main>{banner_html}"
        f'<nav class="toc"><b>Contents</b><ol>{toc_html}</ol></nav>'
        + "".join(sections_html)
        + f'<p class="small">{footer}</p></main></body></html>\n'
    )


def section(sid: str, title: str, body_html: str) -> str:
    """One report section."""
    return f'<section class="sec" id="{esc(sid)}"><h2>{esc(title)}</h2>{body_html}</section>'
