"""An HTML report holds together: every image decodes, every link resolves, every figure is captioned.

A figure holds one embedded image (a whole PNG, or SVG that parses as XML) or, for a PDF
figure, one link to a file that is there and starts as a PDF does."""

from __future__ import annotations

import base64
from html.parser import HTMLParser
from pathlib import Path

__all__ = ["check_report", "section_headings"]


class _Walk(HTMLParser):
    def __init__(self):
        super().__init__()
        self.images, self.links, self.figures, self.headings = [], [], [], []
        self._fig, self._h2 = None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.images.append(a)
            if self._fig is not None:
                self._fig["images"] += 1
        elif tag == "a" and "href" in a:
            self.links.append(a["href"])
            if self._fig is not None and a["href"].lower().endswith(".pdf"):
                self._fig["pdfs"] += 1
        elif tag == "figure":
            self._fig = {"images": 0, "pdfs": 0, "caption": ""}
        elif tag == "figcaption" and self._fig is not None:
            self._fig["in_caption"] = True
        elif tag == "h2":
            self._h2 = ""

    def handle_endtag(self, tag):
        if tag == "figure" and self._fig is not None:
            self.figures.append(self._fig)
            self._fig = None
        elif tag == "figcaption" and self._fig is not None:
            self._fig["in_caption"] = False
        elif tag == "h2" and self._h2 is not None:
            self.headings.append(self._h2)
            self._h2 = None

    def handle_data(self, data):
        if self._fig is not None and self._fig.get("in_caption"):
            self._fig["caption"] += data
        if self._h2 is not None:
            self._h2 += data


def _walk(html: str) -> _Walk:
    w = _Walk()
    w.feed(html)
    w.close()
    return w


def section_headings(html: str) -> list[str]:
    return _walk(html).headings


def check_report(html: str, folder: Path) -> list[str]:
    """Every defect found (empty: none): an image that is not an embedded PNG or SVG that
    decodes (and parses), a link to a PDF that is none, a link to a file that is not there, a figure without an image or a caption,
    an image outside a figure."""
    w = _walk(html)
    bad = []
    for img in w.images:
        src = img.get("src", "")
        if src.startswith("data:image/png;base64,"):
            data = base64.b64decode(src.split(",", 1)[1], validate=True)
            if not (data.startswith(b"\x89PNG\r\n\x1a\n") and data.endswith(b"IEND\xaeB`\x82")):
                bad.append(f"image {img.get('alt')!r}: not a whole PNG")
        elif src.startswith("data:image/svg+xml;base64,"):
            import xml.etree.ElementTree as ET

            try:
                root = ET.fromstring(base64.b64decode(src.split(",", 1)[1], validate=True))
            except ET.ParseError as exc:
                bad.append(f"image {img.get('alt')!r}: SVG that does not parse ({exc})")
            else:
                if not root.tag.endswith("svg"):
                    bad.append(f"image {img.get('alt')!r}: XML whose root is {root.tag}, not svg")
        elif not (Path(folder) / src).is_file():
            bad.append(f"image {src!r} does not resolve")
        if not img.get("alt"):
            bad.append(f"image {src[:40]!r} has no alt text")
    from urllib.parse import unquote

    for href in w.links:
        if href.startswith(("http://", "https://", "#", "mailto:")):
            continue
        target = Path(folder) / unquote(href)
        if not target.is_file():
            bad.append(f"link {href!r} does not resolve")
        elif href.lower().endswith(".pdf") and not target.read_bytes()[:5] == b"%PDF-":
            bad.append(f"link {href!r}: not a PDF")
    for f in w.figures:
        if f["images"] + f["pdfs"] != 1:
            bad.append(f"a figure with {f['images']} images and {f['pdfs']} PDF links")
        if not f["caption"].strip():
            bad.append("a figure without a caption")
    if len(w.images) != sum(f["images"] for f in w.figures):
        bad.append("an image outside a figure")
    return bad
