"""The code blocks of README.md and docs/*.md work as written (issue 16, item 6).

- Python blocks run: a page's blocks in order in one namespace, as a reader copies them one
  after the other, in an empty folder (they write results/, dmp.json). A block that fails
  names its page and first line.
- TOML blocks parse; the task-file reference of docs/tasks.md loads as a task.
- Shell blocks: every `pi2kcca ...` command is accepted by the command line's parser (they are
  not run: `reproduce` alone is half a minute; `scripts/*.sh` are run by CI itself).
- C++ blocks are compiled and run by CTest (`docs.cpp_examples`, tests/cpp/docs_examples.py).
"""

import shlex

import matplotlib
import pytest

import pi2kcca
from pi2kcca import cli

from doc_pages import PAGES, ROOT, blocks, python_blocks

try:
    import tomllib
except ImportError:  # Python < 3.11
    import tomli as tomllib


def test_the_pages_have_python_blocks():
    # The extraction finds what is there (a changed fence would otherwise test nothing).
    counts = {p.name: len(python_blocks(p)) for p in PAGES}
    assert counts["README.md"] == 2 and counts["tasks.md"] == 4, counts
    assert sum(counts.values()) == 14, counts


@pytest.mark.parametrize("page", [p for p in PAGES if python_blocks(p)],
                         ids=lambda p: str(p.relative_to(ROOT)))
def test_every_python_block_runs_as_written(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    matplotlib.use("Agg")
    namespace = {"__name__": "__docs__"}
    for line, code in python_blocks(page):
        where = f"{page.relative_to(ROOT)}:{line}"
        try:
            exec(compile(code, where, "exec"), namespace)  # noqa: S102 - our own docs
        except Exception as error:  # noqa: BLE001 - any failure is the block's
            pytest.fail(f"the block at {where} failed: {type(error).__name__}: {error}")


def test_every_toml_block_parses_and_the_task_reference_loads():
    found = 0
    for page in PAGES:
        for line, code in blocks(page, "toml"):
            where = f"{page.relative_to(ROOT)}:{line}"
            try:
                document = tomllib.loads(code)
            except tomllib.TOMLDecodeError as error:
                pytest.fail(f"the TOML block at {where} does not parse: {error}")
            if document.get("format") == "pi2kcca.task":
                pi2kcca.Task.from_toml(code, base_dir=str(ROOT))
                found += 1
    assert found == 1  # docs/tasks.md's reference of the task file


def pi2kcca_commands(code: str):
    """The `pi2kcca ...` commands of a shell block, continuation lines joined, comments and
    redirections cut off."""
    for command in code.replace("\\\n", " ").splitlines():
        words = shlex.split(command, comments=True)
        if words[:1] == ["pi2kcca"]:
            cut = [i for i, w in enumerate(words) if w in (">", "|", "&&", ";")]
            yield words[1:cut[0] if cut else None]


def test_every_command_of_the_shell_blocks_is_accepted():
    parser = cli.build_parser()
    commands = [(page, line, words) for page in PAGES for line, code in blocks(page, "sh")
                for words in pi2kcca_commands(code)]
    assert len(commands) >= 10, commands
    for page, line, words in commands:
        try:
            parser.parse_args(words)
        except SystemExit:
            pytest.fail(f"{page.relative_to(ROOT)}:{line}: `pi2kcca {shlex.join(words)}` is "
                        "refused by the parser")
