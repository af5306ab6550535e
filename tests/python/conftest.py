"""What the Python tests share (tests/README.md): fixtures that several files need, and the
``slow`` marker with the ``--fast`` option.

- ``png_size``: (width, height) of a PNG, failing unless the file is one;
- ``cli``: the ``pi2kcca`` command line in this process, as (exit status, stdout, stderr);
- ``preset``: a preset task by name, built once per session (the tasks are read-only).

``pytest`` runs every test, as .ci/run and scripts/test.sh do; ``pytest --fast`` leaves out
the modules in SLOW_MODULES (each starts processes, runs whole experiments or fuzzes: the
larger part of the suite's time), for a quick check while working.
"""

from __future__ import annotations

import functools
import struct
from pathlib import Path

import pytest

# The test files whose tests start `pi2kcca` processes, worker pools or Ray, run experiments of
# many runs, or fuzz (their durations dominate `pytest --durations=0`).
SLOW_MODULES = frozenset({
    "test_comparison", "test_crash_safety", "test_determinism", "test_executor",
    "test_experiment", "test_fuzz", "test_gap_learning", "test_reproduce_baselines",
    "test_sweep",
})


def pytest_addoption(parser):
    parser.addoption("--fast", action="store_true",
                     help="leave out the slow tests (marker 'slow': " +
                     ", ".join(sorted(SLOW_MODULES)) + ")")


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: a slow test, left out by --fast")


def pytest_collection_modifyitems(config, items):
    for item in items:
        if Path(str(item.fspath)).stem in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
    if config.getoption("--fast"):
        kept = [i for i in items if i.get_closest_marker("slow") is None]
        config.hook.pytest_deselected(items=[i for i in items if i not in kept])
        items[:] = kept


def _png_size(path) -> tuple[int, int]:
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


@pytest.fixture
def png_size():
    """(width, height) from a PNG's IHDR chunk; fails unless the file is a PNG."""
    return _png_size


@pytest.fixture
def cli(capsys):
    """cli(argv) -> (status, stdout, stderr) of `pi2kcca ARGV` run in this process (argparse's
    refusals included, which exit)."""
    from pi2kcca import cli as command_line

    def run(argv):
        capsys.readouterr()
        try:
            status = command_line.main(list(argv))
        except SystemExit as stop:
            status = stop.code
        out, err = capsys.readouterr()
        return status, out, err

    return run


@functools.lru_cache(maxsize=None)
def _preset(name: str):
    import pi2kcca

    return pi2kcca.load_task(name)


@pytest.fixture
def preset():
    """preset(name): the preset task, built once per session."""
    return _preset
