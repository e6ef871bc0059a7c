"""A small report document rendered to both Markdown and standalone HTML."""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

# a link is (text, href in the HTML page, href in the Markdown page)
Link = tuple[str, str, str]
INDEX_NAV: list[Link] = [("All papers: results index", "../index.html", "../index.md")]
THUMB_BOX = (240, 180)  # px, a figure thumbnail fits in this box
LONG_WORD = 24  # characters: a longer word in a table cell may be broken anywhere


def thumb_size(size: tuple[int, int] | None) -> tuple[int, int]:
    """The thumbnail size of an image of ``size`` (aspect kept, inside :data:`THUMB_BOX`)."""
    w, h = size or (4, 3)
    scale = min(THUMB_BOX[0] / w, THUMB_BOX[1] / h)
    return round(w * scale), round(h * scale)


def png_size(path: str | Path) -> tuple[int, int] | None:
    """(width, height) from a PNG's header, None if it is not a readable PNG."""
    try:
        head = Path(path).read_bytes()[:24]
    except OSError:
        return None
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n":
        return None
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


def _td(text: str) -> str:
    """A cell; one with a word longer than :data:`LONG_WORD` may break anywhere (only
    those, so short words keep whole while the table fits the page)."""
    long = any(len(w) > LONG_WORD for w in text.split())
    return f'<td class="long">{text}</td>' if long else f"<td>{text}</td>"


@dataclass
class Document:
    """Headings, paragraphs, lists, tables, images and links, in order; ``nav`` links go
    under the title."""

    title: str
    blocks: list[tuple[str, object]] = field(default_factory=list)
    nav: list[Link] = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(("h", (level, text)))

    def text(self, text: str) -> None:
        self.blocks.append(("p", text))

    def bullets(self, items: list[str]) -> None:
        self.blocks.append(("ul", items))

    def table(self, df: pd.DataFrame, floatfmt: str = ".4g") -> None:
        self.blocks.append(("table", (df, floatfmt)))

    def image(self, path: str, caption: str = "") -> None:
        self.blocks.append(("img", (path, caption)))

    def links(self, items: list[Link]) -> None:
        """A line of links, each (text, HTML href, Markdown href)."""
        self.blocks.append(("links", items))

    def thumbnails(self, items: list[tuple[str, str, tuple[int, int]]]) -> None:
        """Small images linking to the full ones: (path, caption, (width, height) in px)."""
        self.blocks.append(("thumbs", items))

    @staticmethod
    def _cell(v: object, floatfmt: str) -> str:
        if isinstance(v, float):
            return format(v, floatfmt)
        return str(v)

    def to_markdown(self) -> str:
        out = [f"# {self.title}", ""]
        if self.nav:
            out += [" | ".join(f"[{t}]({md})" for t, _, md in self.nav), ""]
        for kind, value in self.blocks:
            if kind == "h":
                level, text = value
                out += ["#" * level + " " + text, ""]
            elif kind == "p":
                out += [str(value), ""]
            elif kind == "ul":
                out += [f"- {item}" for item in value] + [""]
            elif kind == "table":
                df, fmt = value
                cols = [str(c) for c in df.columns]
                out.append("| " + " | ".join(cols) + " |")
                out.append("|" + "|".join("---" for _ in cols) + "|")
                for row in df.itertuples(index=False):
                    out.append("| " + " | ".join(self._cell(v, fmt) for v in row) + " |")
                out.append("")
            elif kind == "img":
                path, caption = value
                out += [f"![{caption}]({path})", "", f"*{caption}*" if caption else "", ""]
            elif kind == "links":
                out += [" | ".join(f"[{t}]({md})" for t, _, md in value), ""]
            elif kind == "thumbs":
                out += [" ".join(f"[![{c}]({p})]({p})" for p, c, _ in value), ""]
        return "\n".join(out).rstrip() + "\n"

    def to_html(self) -> str:
        e = html.escape
        body = [f"<h1>{e(self.title)}</h1>"]
        link = lambda t, href: f'<a href="{e(href)}">{e(t)}</a>'  # noqa: E731
        if self.nav:
            body.append("<nav>" + " | ".join(link(t, h) for t, h, _ in self.nav) + "</nav>")
        for kind, value in self.blocks:
            if kind == "h":
                level, text = value
                body.append(f"<h{level}>{e(text)}</h{level}>")
            elif kind == "p":
                body.append(f"<p>{e(str(value))}</p>")
            elif kind == "ul":
                body.append("<ul>" + "".join(f"<li>{e(i)}</li>" for i in value) + "</ul>")
            elif kind == "table":
                df, fmt = value
                head = "".join(f"<th>{e(str(c))}</th>" for c in df.columns)
                rows = "".join(
                    "<tr>" + "".join(_td(e(self._cell(v, fmt))) for v in r) + "</tr>"
                    for r in df.itertuples(index=False)
                )
                body.append(
                    f'<div class="table"><table><thead><tr>{head}</tr></thead>'
                    f"<tbody>{rows}</tbody></table></div>"
                )
            elif kind == "img":
                path, caption = value
                body.append(
                    f'<figure><img src="{e(path)}" alt="{e(caption)}">'
                    f"<figcaption>{e(caption)}</figcaption></figure>"
                )
            elif kind == "links":
                body.append("<p>" + " | ".join(link(t, h) for t, h, _ in value) + "</p>")
            elif kind == "thumbs":
                body.append(
                    '<div class="thumbs">'
                    + "".join(
                        f'<figure><a href="{e(p)}"><img src="{e(p)}" alt="{e(c)}" width="{w}" '
                        f'height="{h}"></a><figcaption>{e(c)}</figcaption></figure>'
                        for p, c, (w, h) in value
                    )
                    + "</div>"
                )
        style = (
            "body{font-family:sans-serif;max-width:66em;margin:2em auto;padding:0 1em;"
            "line-height:1.45}nav{margin-bottom:1em}"
            "div.table{overflow-x:auto;margin:1em 0}table{border-collapse:collapse;width:100%;"
            "table-layout:auto}td,th{border:1px solid #ccc;padding:.25em .5em;text-align:left;"
            "vertical-align:top}td.long{overflow-wrap:anywhere}"
            "th{background:#f3f3f3}img{max-width:100%;height:auto}"
            "div.thumbs{display:flex;flex-wrap:wrap;gap:.75em;align-items:flex-end}"
            "div.thumbs figure{margin:0;text-align:center;font-size:.85em}"
            "div.thumbs img{border:1px solid #ccc}"
        )
        return (
            f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(self.title)}</title>"
            f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n"
        )

    def write(self, out_dir: str | Path, stem: str = "report") -> tuple[Path, Path]:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        md, ht = out / f"{stem}.md", out / f"{stem}.html"
        md.write_text(self.to_markdown())
        ht.write_text(self.to_html())
        return md, ht
