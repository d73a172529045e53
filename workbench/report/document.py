"""The report document: headings, paragraphs, tables and figures.

Rendered as Markdown and as one self-contained HTML file (figures embedded as base64 PNG, no
external assets).
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class Table:
    """A table: column names, rows of cells (str or numbers), caption and notes.

    Attributes
    ----------
    name : str
        Short identifier (tests and anchors).
    caption : str
        Title line.
    columns : list of str
        Header.
    rows : list of list
        Cells; floats are formatted with ``digits`` decimals, None/NaN as an empty cell.
    notes : str
        A paragraph under the table (definitions, provenance).
    digits : int
        Decimals of float cells.
    """

    name: str
    caption: str
    columns: list[str]
    rows: list[list] = field(default_factory=list)
    notes: str = ""
    digits: int = 4

    def cell(self, v: object) -> str:
        """One cell as text."""
        if v is None:
            return ""
        if isinstance(v, float):
            if v != v:  # NaN: not in the inputs
                return ""
            if v in (float("inf"), float("-inf")):  # never a result
                return "n/a"
            text = f"{v:.{self.digits}f}"
            return text[1:] if text.startswith("-") and float(text) == 0 else text  # no "-0.000"
        return str(v)


@dataclass
class Figure:
    """A PNG figure of the report.

    Attributes
    ----------
    name : str
        File stem (``<name>.png`` under ``figures/``).
    caption : str
        Caption (what is shown, from which data).
    path : Path
        The PNG file.
    """

    name: str
    caption: str
    path: Path


@dataclass
class Document:
    """An ordered list of blocks rendered to Markdown and HTML.

    Attributes
    ----------
    title : str
        Document title.
    blocks : list
        ``("h", level, text)``, ``("p", text)``, ``Table`` or ``Figure`` entries.
    """

    title: str
    blocks: list = field(default_factory=list)

    def h(self, level: int, text: str) -> None:
        """Add a heading.

        Parameters
        ----------
        level : int
            2 = section, 3 = subsection.
        text : str
            The heading.
        """
        self.blocks.append(("h", level, text))

    def p(self, text: str) -> None:
        """Add a paragraph (Markdown inline syntax: ``code``, **bold**)."""
        self.blocks.append(("p", text))

    def details(self, summary: str, text: str) -> None:
        """Add a collapsed pre-formatted block (a configuration, a log).

        Parameters
        ----------
        summary : str
            The line shown when collapsed.
        text : str
            The pre-formatted content.
        """
        self.blocks.append(("details", summary, text))

    def add(self, item: Table | Figure) -> None:
        """Add a table or a figure."""
        self.blocks.append(item)

    @property
    def tables(self) -> list[Table]:
        """The tables, in order."""
        return [b for b in self.blocks if isinstance(b, Table)]

    @property
    def figures(self) -> list[Figure]:
        """The figures, in order."""
        return [b for b in self.blocks if isinstance(b, Figure)]

    def markdown(self, base: Path) -> str:
        """The document as Markdown, figure paths relative to ``base``."""
        out = [f"# {self.title}", ""]
        for b in self.blocks:
            if isinstance(b, Table):
                out += [f"**{b.caption}**", ""]
                out.append("| " + " | ".join(_md(c) for c in b.columns) + " |")
                out.append("|" + "---|" * len(b.columns))
                for r in b.rows:
                    out.append("| " + " | ".join(_md(b.cell(c)) for c in r) + " |")
                out.append("")
                if b.notes:
                    out += [b.notes, ""]
            elif isinstance(b, Figure):
                rel = Path(b.path).relative_to(base)
                out += [f"![{b.name}]({rel.as_posix()})", "", f"*{b.caption}*", ""]
            elif b[0] == "h":
                out += ["#" * b[1] + " " + b[2], ""]
            elif b[0] == "details":
                out += [f"<details><summary>{html.escape(b[1])}</summary>", "", "```yaml"]
                out += [b[2].rstrip(), "```", "", "</details>", ""]
            else:
                out += [b[1], ""]
        return "\n".join(out).rstrip() + "\n"

    def html(self) -> str:
        """The document as one self-contained HTML page (figures inlined as base64 PNG)."""
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        toc = []
        for b in self.blocks:
            if isinstance(b, Table):
                rows = "".join(
                    "<tr>" + "".join(f"<td>{_inline(b.cell(c))}</td>" for c in r) + "</tr>"
                    for r in b.rows
                )
                head = "".join(f"<th>{_inline(c)}</th>" for c in b.columns)
                body.append(
                    f'<table id="t-{b.name}"><caption>{_inline(b.caption)}</caption>'
                    f"<thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"
                )
                if b.notes:
                    body.append(f'<p class="note">{_inline(b.notes)}</p>')
            elif isinstance(b, Figure):
                data = base64.b64encode(Path(b.path).read_bytes()).decode("ascii")
                body.append(
                    f'<figure id="f-{b.name}"><img alt="{html.escape(b.name)}" '
                    f'src="data:image/png;base64,{data}"/>'
                    f"<figcaption>{_inline(b.caption)}</figcaption></figure>"
                )
            elif b[0] == "h":
                anchor = f"s{sum(1 for x in body if x.startswith('<h'))}"  # unique
                if b[1] == 2:
                    toc.append(f'<li><a href="#{anchor}">{html.escape(b[2])}</a></li>')
                body.append(f'<h{b[1]} id="{anchor}">{_inline(b[2])}</h{b[1]}>')
            elif b[0] == "details":
                body.append(
                    f"<details><summary>{html.escape(b[1])}</summary>"
                    f"<pre>{html.escape(b[2])}</pre></details>"
                )
            else:
                body.append(f"<p>{_inline(b[1])}</p>")
        nav = f"<nav><ol>{''.join(toc)}</ol></nav>" if toc else ""
        body.insert(1, nav)
        return (
            '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"/>'
            f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head>"
            f"<body>{''.join(body)}</body></html>\n"
        )


_CSS = (
    "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
    "line-height:1.45;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:0.9em}"
    "caption{font-weight:bold;text-align:left;padding:0.3em 0}th,td{border:1px solid #ccc;"
    "padding:0.25em 0.6em;text-align:right}th{background:#f3f3f3}td:first-child,"
    "th:first-child{text-align:left}figure{margin:1.5em 0}img{max-width:100%}"
    "figcaption{font-size:0.9em;color:#444}p.note{font-size:0.85em;color:#555}"
    "code{background:#f5f5f5;padding:0 0.2em}nav ol{columns:2}"
)


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _inline(text: str) -> str:
    """Escape for HTML and turn Markdown ``code`` and **bold** into tags."""
    import re

    t = html.escape(str(text))
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)
