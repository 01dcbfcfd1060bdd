"""Checks of a built report.html without a browser, and in headless Chromium where present.

Shared by the report tests and the experiments' end-to-end tests.
"""

from __future__ import annotations

import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MAX_BYTES = 3 * 1024 * 1024
BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.nav_links: list[str] = []
        self.links: list[str] = []
        self.images: list[str] = []
        self.urls: list[str] = []
        self.scripts = 0
        self._in_nav = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "nav":
            self._in_nav += 1
        if tag == "script":
            self.scripts += 1
        for key in ("href", "src"):
            value = a.get(key)
            if value and value.lower().startswith(("http://", "https://", "//")):
                self.urls.append(value)
        if tag == "a" and a.get("href"):
            (self.nav_links if self._in_nav else self.links).append(a["href"])
        if tag == "img":
            self.images.append(a.get("src", ""))

    def handle_endtag(self, tag):
        if tag == "nav":
            self._in_nav -= 1


def check_report(page: Path) -> _Page:
    """Assert what a reader needs: contents that resolve, PNGs that exist, < 3 MB, offline."""
    text = page.read_text(encoding="utf-8")
    parsed = _Page()
    parsed.feed(text)
    assert "<nav>" in text and parsed.nav_links, "no table of contents"
    for href in parsed.nav_links:
        assert href.startswith("#") and href[1:] in parsed.ids, f"contents link {href} is dead"
    total = page.stat().st_size
    for src in parsed.images:
        path = page.parent / src
        assert path.is_file(), f"<img src={src!r}> does not exist"
        data = path.read_bytes()
        assert data.startswith(PNG_SIGNATURE), f"{src} is not a PNG"
        total += len(data)
    for href in parsed.links:
        if not href.startswith("#"):
            assert (page.parent / href).is_file(), f"link {href!r} does not exist"
    assert not parsed.urls, f"external URLs: {parsed.urls}"
    assert parsed.scripts == 0
    assert total < MAX_BYTES, f"page and images take {total} bytes"
    assert "± nan" not in text and "+- nan" not in text
    return parsed


def browser() -> str | None:
    """A headless-capable Chromium on PATH, or None."""
    return next((shutil.which(b) for b in BROWSERS if shutil.which(b)), None)


HARNESS = """<!DOCTYPE html><html><body><pre id="result">pending</pre>
<iframe id="page" src="{page}" style="width:1200px;height:900px"></iframe>
<script>
document.getElementById("page").addEventListener("load", function () {{
  var doc = this.contentDocument;
  var lines = Array.prototype.map.call(doc.images, function (im) {{
    return (im.complete ? im.naturalWidth : -1) + " " + im.getAttribute("src");
  }});
  document.getElementById("result").textContent = "images " + doc.images.length + "\\n"
    + lines.join("\\n") + "\\nend";
}});
</script></body></html>
"""


def images_in_browser(page: Path, exe: str) -> list[tuple[int, str]]:
    """Open ``page`` in headless Chromium; (naturalWidth, src) of every image once loaded."""
    harness = page.parent / ".report_check.html"
    harness.write_text(HARNESS.format(page=page.name), encoding="utf-8")
    try:
        out = subprocess.run(
            [exe, "--headless", "--disable-gpu", "--no-sandbox", "--allow-file-access-from-files",
             "--virtual-time-budget=15000", "--dump-dom", harness.resolve().as_uri()],
            capture_output=True, text=True, timeout=120, check=False).stdout
    finally:
        harness.unlink(missing_ok=True)
    start, end = out.find("images "), out.find("\nend")
    assert start >= 0 and end > start, f"the harness did not report: {out[-500:]!r}"
    lines = out[start:end].splitlines()[1:]
    return [(int(w), src) for w, src in (line.split(" ", 1) for line in lines)]
