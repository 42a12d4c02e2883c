"""A minimal report builder: one content model written as Markdown and as self-contained HTML.

Figures are saved as PNG files next to the Markdown and embedded as base64 in the HTML, which
references no external resource (no scripts, styles or images from elsewhere). A figure's caption is written
once, under it (its alternative text is a short name, not the caption again).

Every heading has an anchor: the identifier GitHub gives it (:func:`slug`), written as the ``id`` of the HTML
heading, so that a link ``[text](#anchor)`` in the text, and the table of contents (:meth:`Document.contents`),
lead to the same heading in both files. A link to a Markdown file of the same folder (``[text](other.md#anchor)``)
leads to its HTML twin in the HTML.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

from .files import atomic_write, atomic_write_text

__all__ = ["Document", "slug"]

_CSS = """
body{font-family:-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;
color:#222;line-height:1.45}
h1{font-size:1.6em}h2{font-size:1.3em;margin-top:1.6em;border-bottom:1px solid #ddd}h3{font-size:1.1em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}th,td{border:1px solid #ccc;padding:.25em .5em;
text-align:right}th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}
code{background:#f5f5f5;padding:0 .2em}pre{background:#f5f5f5;padding:.6em;overflow-x:auto}
img{max-width:100%}.verdict-reproduced{color:#1a7f37;font-weight:bold}.verdict-partly{color:#9a6700;font-weight:bold}
.verdict-not{color:#cf222e;font-weight:bold}
"""


_LINK = re.compile(r"\[([^\]\n]+)\]\(([^()\s]+)\)")


def _href(target: str) -> str:
    """A link's target in the HTML: an anchor as written, a Markdown file of the same folder as its HTML twin."""
    path, sep, anchor = target.partition("#")
    if path.endswith(".md") and "/" not in path and ":" not in path:
        path = path[: -len(".md")] + ".html"
    return path + sep + anchor


def _inline_html(text: str) -> str:
    out = html.escape(text)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)
    out = re.sub(r"(?<![\w*])\*(?=\S)([^*\n]+?)(?<=\S)\*(?![\w*])", r"<em>\1</em>", out)
    return _LINK.sub(lambda m: f'<a href="{_href(m.group(2))}">{m.group(1)}</a>', out)  # both parts escaped above


def slug(text: str) -> str:
    """The anchor GitHub gives a heading: its text as rendered (inline code and bold marks dropped), lower case, every
    character that is not a letter, digit, space, hyphen or underscore removed, each space a hyphen.

    Parameters
    ----------
    text : str
        The heading as written.

    Returns
    -------
    str
        The anchor, without ``#`` (a second heading of the same anchor gets ``-1``, a third ``-2``: :class:`Document`
        numbers them).

    Examples
    --------
    >>> slug("Tracking: the floor, `pca-track` and its mechanisms (beyond the paper)")
    'tracking-the-floor-pca-track-and-its-mechanisms-beyond-the-paper'
    """
    plain = _LINK.sub(r"\1", text).replace("`", "").replace("**", "")
    return re.sub(r"[^\w\- ]", "", plain.strip().lower()).replace(" ", "-")


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if v != v:  # NaN
            return "-"
        if v == 0 or 1e-3 <= abs(v) < 1e5:
            return f"{v:.4g}"
        return f"{v:.3e}"
    return str(v)


def _md_list(items: list[Any]) -> list[str]:
    out = []
    for item in items:
        text, sub = item if isinstance(item, tuple) else (item, [])
        out.append(f"- {text}")
        out += [f"  - {t}" for t in sub]
    return out


def _html_list(items: list[Any]) -> str:
    out = []
    for item in items:
        text, sub = item if isinstance(item, tuple) else (item, [])
        inner = "<ul>" + "".join(f"<li>{_inline_html(t)}</li>" for t in sub) + "</ul>" if sub else ""
        out.append(f"<li>{_inline_html(text)}{inner}</li>")
    return "<ul>" + "".join(out) + "</ul>"


@dataclass
class Document:
    """Collects headings, paragraphs, tables, code and figures; writes ``.md`` and ``.html``.

    Attributes
    ----------
    title : str
        Document title (the top heading).
    blocks : list of (str, Any)
        The content, in order.
    """

    title: str
    blocks: list[tuple[str, Any]] = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        """Add a heading.

        Parameters
        ----------
        text : str
            Heading text (inline ``code`` and **bold** are rendered in HTML).
        level : int
            1..6 (``#`` count in Markdown, ``<hN>`` in HTML).
        """
        self.blocks.append(("h", (level, text)))

    def para(self, text: str) -> None:
        """Add a paragraph.

        Parameters
        ----------
        text : str
            Paragraph text (inline ``code``, **bold**, *italic* and ``[links](#anchor)`` are rendered in HTML).
        """
        self.blocks.append(("p", text))

    def bullets(self, items: list[Any]) -> None:
        """Add a bulleted list.

        Parameters
        ----------
        items : list of str or (str, list of str)
            One entry per bullet; a pair is a bullet with a list of its own under it.
        """
        self.blocks.append(("ul", items))

    def contents(self, levels: int = 3, extra: list[str] | None = None) -> None:
        """Add a table of contents: a link to every heading of levels 2 to ``levels`` that follows it (nested by
        level), and ``extra`` entries (Markdown links, say to another file) after them.

        Parameters
        ----------
        levels : int
            The deepest heading level listed.
        extra : list of str, optional
            Further entries, as written.
        """
        self.blocks.append(("toc", (levels, list(extra or []))))

    def anchors(self) -> list[str]:
        """The anchor of every heading, in order (the title's first), as :meth:`write` writes them.

        Returns
        -------
        list of str
        """
        return [a for _, _, a in self._headings()]

    def _headings(self) -> list[tuple[int, str, str]]:
        """(level, text, anchor) of the title and every heading, anchors numbered as GitHub numbers repeats."""
        seen: dict[str, int] = {}
        out = []
        for level, text in [(1, self.title)] + [v for k, v in self.blocks if k == "h"]:
            base = slug(text)
            n = seen.get(base, 0)
            seen[base] = n + 1
            out.append((level, text, base if n == 0 else f"{base}-{n}"))
        return out

    def code(self, text: str) -> None:
        """Add a preformatted block.

        Parameters
        ----------
        text : str
            Written verbatim (escaped in HTML).
        """
        self.blocks.append(("pre", text))

    def table(self, header: list[str], rows: list[list[Any]]) -> None:
        """Add a table.

        Parameters
        ----------
        header : list of str
            Column titles.
        rows : list of list
            One list per row, as long as ``header``; floats are written with 4 significant digits (NaN as ``-``).
        """
        self.blocks.append(("table", (header, rows)))

    def dataframe(self, df: Any, index: bool = True) -> None:
        """Add a pandas DataFrame as a table.

        Parameters
        ----------
        df : pandas.DataFrame
            The table.
        index : bool
            Include the index as the first column.
        """
        header = ([df.index.name or ""] if index else []) + [str(c) for c in df.columns]
        rows = [([idx] if index else []) + list(r) for idx, r in zip(df.index, df.itertuples(index=False), strict=True)]
        self.table(header, rows)

    def figure(self, fig: Any, name: str, caption: str = "", alt: str = "") -> None:
        """Add a matplotlib figure (written to ``name.png`` next to the Markdown).

        Parameters
        ----------
        fig : matplotlib.figure.Figure
            The figure (rendered to PNG now, saved to file by :meth:`write`).
        name : str
            File stem of the PNG.
        caption : str
            Caption, written once, under the figure.
        alt : str
            Alternative text of the image (default: ``name``); the caption is not repeated in it.
        """
        from .plotting.style import png_base64

        self.blocks.append(("fig", (fig, name, caption, png_base64(fig), alt or name)))

    def image(self, path: str, b64: str | None, caption: str = "", alt: str = "") -> None:
        """Add a saved PNG (``path`` relative to the Markdown) with its base64 content.

        Parameters
        ----------
        path : str
            Path of the PNG relative to the Markdown file.
        b64 : str or None
            Base64 PNG content, embedded in the HTML; None: read from ``path`` when the document is written
            (a figure still being saved when it is added).
        caption : str
            Caption, written once, under the figure.
        alt : str
            Alternative text of the image (default: the file stem of ``path``); the caption is not repeated in it.
        """
        self.blocks.append(("img", (path, caption, b64, alt or Path(path).stem)))

    @staticmethod
    def _toc(heads: list[tuple[int, str, str]], levels: int, extra: list[str]) -> list[Any]:
        """The entries of a table of contents over ``heads`` (nested: a level-3 heading under its level-2 one)."""
        items: list[Any] = []
        for level, text, anchor in heads:
            if not 2 <= level <= levels:
                continue
            plain = _LINK.sub(r"\1", text)
            entry = f"[{plain}](#{anchor})"
            if level == 2 or not items:
                items.append((entry, []))
            else:
                items[-1][1].append(entry)
        return [(e, sub) if sub else e for e, sub in items] + extra

    # ---- writers ---------------------------------------------------------------------------------
    def write(self, out_dir: str | Path, stem: str = "report") -> tuple[Path, Path]:
        """Write ``stem.md`` (figures as PNG files beside it) and a self-contained ``stem.html``.

        Parameters
        ----------
        out_dir : str or Path
            Folder (created if needed).
        stem : str
            File stem of both files.

        Returns
        -------
        md_path, html_path : Path
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        heads = self._headings()
        md: list[str] = [f"# {self.title}", ""]
        ht: list[str] = [f'<h1 id="{heads[0][2]}">{_inline_html(self.title)}</h1>']
        n_head = 0
        for kind, val in self.blocks:
            if kind == "h":
                n_head += 1
                level, text, anchor = heads[n_head]
                md += ["#" * level + " " + text, ""]
                ht.append(f'<h{level} id="{anchor}">{_inline_html(text)}</h{level}>')
            elif kind == "p":
                md += [val, ""]
                ht.append(f"<p>{_inline_html(val)}</p>")
            elif kind in ("ul", "toc"):
                items = val if kind == "ul" else self._toc(heads[n_head + 1 :], *val)
                md += _md_list(items) + [""]
                ht.append(_html_list(items))
            elif kind == "pre":
                md += ["```", val, "```", ""]
                ht.append(f"<pre>{html.escape(val)}</pre>")
            elif kind == "table":
                header, rows = val
                md.append("| " + " | ".join(header) + " |")
                md.append("|" + "|".join("---" for _ in header) + "|")
                for r in rows:
                    md.append("| " + " | ".join(_fmt(c).replace("|", "\\|") for c in r) + " |")
                md.append("")
                th = "".join(f"<th>{_inline_html(h)}</th>" for h in header)
                trs = "".join("<tr>" + "".join(f"<td>{_inline_html(_fmt(c))}</td>" for c in r) + "</tr>" for r in rows)
                ht.append(f"<table><thead><tr>{th}</tr></thead><tbody>{trs}</tbody></table>")
            elif kind in ("fig", "img"):
                if kind == "fig":
                    fig, name, caption, b64, alt = val
                    atomic_write(out / f"{name}.png", partial(fig.savefig, format="png", bbox_inches="tight"))
                    path = f"{name}.png"
                else:
                    path, caption, b64, alt = val
                    if b64 is None:
                        b64 = base64.b64encode((out / path).read_bytes()).decode("ascii")
                md += [f"![{alt}]({path})", "", *([f"*{caption}*", ""] if caption else [])]
                ht.append(f'<figure><img alt="{html.escape(alt)}" src="data:image/png;base64,{b64}"/>'
                          + (f"<figcaption>{_inline_html(caption)}</figcaption>" if caption else "")
                          + "</figure>")  # fmt: skip
        md_path = out / f"{stem}.md"
        html_path = out / f"{stem}.html"
        atomic_write_text(md_path, "\n".join(md).rstrip() + "\n")
        page = (
            "<!DOCTYPE html><html><head><meta charset='utf-8'>"
            f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>"
            + "\n".join(ht)
            + "</body></html>\n"
        )
        atomic_write_text(html_path, page)
        return md_path, html_path
