"""The documentation's pages and their fenced code blocks, for the tests that check them
(test_docs.py runs the blocks, test_typing.py type-checks the Python ones)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def blocks(page: Path, language: str):
    """(first line, code) of each ```LANGUAGE block of a page."""
    text = page.read_text(encoding="utf-8")
    fence = re.compile(rf"^```{language}\n(.*?)^```", re.MULTILINE | re.DOTALL)
    return [(text[:m.start()].count("\n") + 2, m.group(1)) for m in fence.finditer(text)]


def python_blocks(page: Path):
    return blocks(page, "python")
