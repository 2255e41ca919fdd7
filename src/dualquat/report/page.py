"""HTML building blocks of the report: escaped-by-default markup, tables, images, the page shell.

Every piece of text goes through :func:`escape` unless it is already :class:`Markup`
built here, so file names, titles and frame names can hold ``<``, ``&`` or quotes
without breaking the page.  The page needs no network: the style sheet is inline,
the fonts are the system's, images are ``data:`` URIs, and there is no script.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Iterable, Sequence

__all__ = ["Markup", "data_image", "escape", "join", "page", "table", "tag"]

_VOID = frozenset({"br", "hr", "img", "meta"})


class Markup(str):
    """A string of HTML that is safe to insert as it is (built here, from escaped parts)."""

    __slots__ = ()


def escape(value: object) -> Markup:
    """`value` as HTML text: unchanged if it is :class:`Markup`, else ``html.escape(str(value))``."""
    if isinstance(value, Markup):
        return value
    return Markup(html.escape(str(value), quote=True))


def join(parts: Iterable[object], separator: object = "") -> Markup:
    """The escaped `parts`, one after the other."""
    return Markup(escape(separator).join(escape(p) for p in parts))


def tag(name: str, /, *children: object, **attributes: object) -> Markup:
    """``<name attributes>children</name>``, every child and attribute value escaped.

    A keyword ending in ``_`` loses it (``class_`` -> ``class``), ``_`` inside becomes
    ``-``; attributes whose value is None are left out.
    """
    attrs = "".join(
        f' {key.rstrip("_").replace("_", "-")}="{html.escape(str(value), quote=True)}"'
        for key, value in attributes.items()
        if value is not None
    )
    if name in _VOID:
        return Markup(f"<{name}{attrs}>")
    return Markup(f"<{name}{attrs}>{join(children)}</{name}>")


def table(
    rows: Iterable[Sequence[object]],
    header: Sequence[object] | None = None,
    *,
    class_: str | None = None,
    row_header: bool = True,
) -> Markup:
    """A table; with `row_header` the first cell of each row is a ``<th>``."""
    head = tag("thead", tag("tr", *(tag("th", h, scope="col") for h in header))) if header else Markup("")
    body_rows = []
    for row in rows:
        cells = [
            tag("th", cell, scope="row") if (row_header and i == 0) else tag("td", cell) for i, cell in enumerate(row)
        ]
        body_rows.append(tag("tr", *cells))
    return tag("table", head, tag("tbody", *body_rows), class_=class_)


def data_image(png: bytes, alt: str, *, width: int | None = None) -> Markup:
    """An ``<img>`` whose source is the PNG itself, base64 in a ``data:`` URI."""
    uri = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    return tag("img", src=uri, alt=alt, width=width, class_="chart")


_CSS = """
:root { --ink: #1f2328; --muted: #59636e; --line: #d0d7de; --soft: #f6f8fa;
        --good: #1a7f37; --good-bg: #dafbe1; --warn: #9a6700; --warn-bg: #fff8c5;
        --bad: #b35900; --bad-bg: #fff1e5; }
* { box-sizing: border-box; }
body { margin: 0; color: var(--ink); background: #ffffff;
       font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue", Arial, sans-serif; }
main { max-width: 1140px; margin: 0 auto; padding: 24px 28px 40px; }
h1 { font-size: 26px; margin: 0 0 4px; }
h2 { font-size: 20px; margin: 34px 0 10px; padding-bottom: 4px; border-bottom: 1px solid var(--line); }
h3 { font-size: 16px; margin: 0 0 6px; }
p { margin: 6px 0; }
.sub { color: var(--muted); margin: 0 0 16px; }
code, .num, pre { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, "Liberation Mono", monospace;
                  font-size: 13.5px; }
table { border-collapse: collapse; margin: 6px 0 12px; }
th, td { border: 1px solid var(--line); padding: 4px 10px; text-align: left; vertical-align: top; }
thead th { background: var(--soft); }
tbody th { background: var(--soft); font-weight: 600; white-space: nowrap; }
table.matrix td { text-align: right; font-family: ui-monospace, Menlo, Consolas, monospace; font-size: 13.5px; }
table.matrix { margin-top: 2px; }
td.num { text-align: right; white-space: nowrap; }
tr.outlier td, tr.outlier th { background: var(--bad-bg); }
.cards { display: grid; grid-template-columns: repeat(auto-fit, minmax(330px, 1fr)); gap: 16px; margin: 12px 0; }
.card { border: 1px solid var(--line); border-radius: 8px; padding: 12px 16px; background: #ffffff; }
.card .desc { color: var(--muted); font-size: 13.5px; }
.callout { border-radius: 8px; padding: 10px 16px; margin: 10px 0; border: 1px solid; }
.callout ul { margin: 4px 0; padding-left: 20px; }
.callout.good { background: var(--good-bg); border-color: #aceebb; }
.callout.warn { background: var(--warn-bg); border-color: #eed888; }
.callout.bad { background: var(--bad-bg); border-color: #ffc9a6; }
img.chart { display: block; max-width: 100%; height: auto; margin: 8px 0 14px; border: 1px solid var(--line);
            border-radius: 6px; }
details { margin: 8px 0; }
summary { cursor: pointer; color: var(--muted); }
footer { color: var(--muted); font-size: 13px; margin-top: 36px; border-top: 1px solid var(--line);
         padding-top: 8px; }
@media print { main { max-width: none; } h2 { break-after: avoid; } img.chart { break-inside: avoid; } }
"""


def page(title: str, body: Iterable[object]) -> str:
    """The whole document: doctype, head with the inline style sheet, and `body` inside ``<main>``."""
    head = join(
        [
            tag("meta", charset="utf-8"),
            tag("meta", name="viewport", content="width=device-width, initial-scale=1"),
            tag("meta", name="generator", content="dualquat.report"),
            tag("title", title),
            Markup(f"<style>{_CSS}</style>"),
        ]
    )
    main = tag("main", *body)
    return f'<!DOCTYPE html>\n<html lang="en">\n<head>\n{head}\n</head>\n<body>\n{main}\n</body>\n</html>\n'
