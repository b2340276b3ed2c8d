"""The built documentation loads nothing from the network: MathJax and every asset are served by the site.

Uses the session's docs build (``docs_site`` in conftest.py, shared with tests/test_docs.py).
"""

from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path

#: Attributes that make a browser fetch something (plain links <a href> do not).
FETCHING = {"src", "href", "data", "srcset", "poster", "background"}
NETWORK = re.compile(r"^\s*(https?:)?//", re.IGNORECASE)
CSS_URL = re.compile(r"""(?:url\(\s*['"]?|@import\s+['"])\s*((?:https?:)?//[^'")\s]+)""", re.IGNORECASE)


class _Fetches(HTMLParser):
    """Collects (tag, attribute, value) of every network fetch a page would make."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.found: list[tuple[str, str, str]] = []
        self.inline_css: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        if tag == "style":
            self._in_style = True
        if tag == "a":
            return
        for name, value in attrs:
            if value is None:
                continue
            if name in FETCHING:
                for part in value.split(","):  # srcset lists several URLs
                    if NETWORK.match(part):
                        self.found.append((tag, name, value))
                        break
            if name == "style":
                self.inline_css.append(value)

    def handle_endtag(self, tag):
        if tag == "style":
            self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self.inline_css.append(data)


def network_fetches(page: Path) -> list[str]:
    parser = _Fetches()
    parser.feed(page.read_text(encoding="utf-8", errors="replace"))
    found = [f"<{tag} {name}={value!r}>" for tag, name, value in parser.found]
    found += [f"CSS url {url}" for css in parser.inline_css for url in CSS_URL.findall(css)]
    return found


def test_no_page_loads_anything_from_the_network(docs_site):
    pages = sorted(docs_site.rglob("*.html"))
    assert len(pages) >= 10, pages
    offending = {str(p.relative_to(docs_site)): f for p in pages if (f := network_fetches(p))}
    assert not offending, f"pages that fetch from the network: {offending}"


def test_stylesheets_load_nothing_from_the_network(docs_site):
    sheets = sorted(docs_site.rglob("*.css"))
    assert sheets
    offending = {str(s.relative_to(docs_site)): CSS_URL.findall(s.read_text(encoding="utf-8", errors="replace"))
                 for s in sheets}
    assert not {k: v for k, v in offending.items() if v}


def test_mathjax_is_served_by_the_site(docs_site):
    mathjax = docs_site / "_static" / "mathjax" / "tex-chtml.js"
    assert mathjax.is_file() and mathjax.stat().st_size > 100_000
    with_math = [p for p in docs_site.rglob("*.html") if "mathjax/tex-chtml.js" in p.read_text(encoding="utf-8")]
    assert with_math, "no page loads the local MathJax"
    for page in with_math:
        # the script is referenced relative to the page, and resolves to the file above
        src = re.search(r'<script[^>]*src="([^"]*mathjax/tex-chtml\.js)[^"]*"', page.read_text(encoding="utf-8"))
        assert src and (page.parent / src.group(1)).resolve() == mathjax.resolve(), page


def test_the_checker_catches_network_fetches(tmp_path):
    page = tmp_path / "p.html"
    page.write_text('<html><head><script src="https://cdn.example.org/x.js"></script>'
                    '<link rel="stylesheet" href="//fonts.example.org/f.css">'
                    '<style>@import "https://x.example.org/a.css"; body { background: url(http://x/y.png) }</style>'
                    '</head><body><a href="https://example.org">a plain link is fine</a>'
                    '<img src="_static/local.png"></body></html>')
    found = network_fetches(page)
    assert len(found) == 4, found
