"""The benchmarks' documented commands (issue 27, item 18): `PYTHONPATH=python .venv/bin/python
benchmarks/X.py` failed in the environment scripts/setup.sh builds (python/pi2kcca has no
compiled module), so the one documented way is the environment's own interpreter,
`.venv/bin/python benchmarks/X.py`, and every benchmark with options starts that way."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", ROOT / "benchmarks" / "README.md", ROOT / "benchmarks" / "run.sh",
         *sorted((ROOT / "docs").glob("*.md")), *sorted((ROOT / "benchmarks").glob("*.py"))]
WITH_OPTIONS = sorted(p for p in (ROOT / "benchmarks").glob("bench_*.py")
                      if "argparse" in p.read_text(encoding="utf-8"))


def test_no_page_documents_the_broken_way():
    found = [f"{p.relative_to(ROOT)}:{i + 1}" for p in PAGES
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines())
             if re.search(r"PYTHONPATH=python\b", line)]
    assert not found, found


@pytest.mark.parametrize("bench", WITH_OPTIONS, ids=lambda p: p.name)
def test_every_benchmark_with_options_starts_in_the_environment(bench):
    out = subprocess.run([sys.executable, str(bench), "--help"], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert "usage:" in out.stdout
