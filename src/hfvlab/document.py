"""A minimal report builder: one content model written as Markdown and as self-contained HTML.

Figures are saved as PNG files next to the Markdown and embedded as base64 in the HTML, which
references no external resource (no scripts, styles or images from elsewhere). A figure's caption is written
once, under it (its alternative text is a short name, not the caption again).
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

__all__ = ["Document"]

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


def _inline_html(text: str) -> str:
    out = html.escape(text)
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if v != v:  # NaN
            return "-"
        if v == 0 or 1e-3 <= abs(v) < 1e5:
            return f"{v:.4g}"
        return f"{v:.3e}"
    return str(v)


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
            Paragraph text (inline ``code`` and **bold** are rendered in HTML).
        """
        self.blocks.append(("p", text))

    def bullets(self, items: list[str]) -> None:
        """Add a bulleted list.

        Parameters
        ----------
        items : list of str
            One entry per bullet.
        """
        self.blocks.append(("ul", items))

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
        md: list[str] = [f"# {self.title}", ""]
        ht: list[str] = [f"<h1>{_inline_html(self.title)}</h1>"]
        for kind, val in self.blocks:
            if kind == "h":
                level, text = val
                md += ["#" * level + " " + text, ""]
                ht.append(f"<h{level}>{_inline_html(text)}</h{level}>")
            elif kind == "p":
                md += [val, ""]
                ht.append(f"<p>{_inline_html(val)}</p>")
            elif kind == "ul":
                md += [f"- {i}" for i in val] + [""]
                ht.append("<ul>" + "".join(f"<li>{_inline_html(i)}</li>" for i in val) + "</ul>")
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
