"""Every relative link of README.md, docs/ and records/ names a file or folder that
exists (records/ left docs/ once, and every link into it moved with it)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = sorted(
    [ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "records").rglob("*.md")]
)
LINK = re.compile(r"\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def relative_links(text: str) -> list[str]:
    """The link targets of a page outside its code blocks, less URLs and in-page anchors."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    targets = (m.group(1) for m in LINK.finditer(text))
    return [t for t in targets if not re.match(r"[a-z]+:", t) and not t.startswith("#")]


def test_every_relative_link_of_the_pages_exists():
    missing = [
        f"{page.relative_to(ROOT)}: {link}"
        for page in PAGES
        for link in relative_links(page.read_text(encoding="utf-8"))
        if not (page.parent / link.split("#")[0]).exists()
    ]
    assert len(PAGES) > 20 and not missing, f"links to missing files: {missing}"


def test_the_link_check_sees_links():
    assert relative_links("[a](b.md) [c](../d/e.md#f) [g](https://x.org) [h](#i)") == [
        "b.md",
        "../d/e.md#f",
    ]
