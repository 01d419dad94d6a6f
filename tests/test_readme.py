"""The README is a front page: under 12 kB, and every file it links to or shows exists."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_is_under_12_kb():
    size = (ROOT / "README.md").stat().st_size
    assert size < 12_000, f"README.md is {size} bytes: move detail to docs/"


def test_every_relative_link_and_image_of_the_readme_exists():
    text = (ROOT / "README.md").read_text()
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [t for t in targets if not re.match(r"[a-z]+://", t)]
    assert "docs/demo.gif" in local and "docs/RESULTS.md" in local  # the parse finds links
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, f"README.md links to files that do not exist: {missing}"
