"""Type information (issue 16, item 25): the installed package ships py.typed and the stubs of
the compiled module, pi2kcca/_core.pyi (made at build time by bindings/make_stubs.py), they
cover the module's whole API, and mypy accepts the Python examples of README.md and docs/*.md
against them.

These tests look at the *installed* package (what `pip install .` put into the environment),
not at python/ of the source tree: the stubs exist only in a build. They run mypy and Python
in child processes without PYTHONPATH, so that a source tree put first on the path (a
developer's PYTHONPATH=python) does not stand in for it.
"""

import ast
import os
import subprocess
import sys
from pathlib import Path

import pytest

from doc_pages import PAGES, python_blocks


def installed_env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    return env


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The folder of the installed package pi2kcca."""
    out = subprocess.run(
        [sys.executable, "-c", "import os, pi2kcca; print(os.path.dirname(pi2kcca.__file__))"],
        capture_output=True, text=True, env=installed_env(),
        cwd=tmp_path_factory.mktemp("anywhere"), check=True)
    return Path(out.stdout.strip())


@pytest.fixture(scope="module")
def stub(installed) -> ast.Module:
    path = installed / "_core.pyi"
    assert path.is_file(), f"{path} is missing: the package was not built with its type stubs"
    return ast.parse(path.read_text(encoding="utf-8"))


def test_the_installed_package_is_marked_typed(installed):
    assert (installed / "py.typed").is_file()


def names_defined(body: list[ast.stmt]) -> set[str]:
    """The classes, functions and assigned names of a module's or a class's body."""
    names = {n.name for n in body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    names |= {t.id for n in body if isinstance(n, ast.Assign)
              for t in n.targets if isinstance(t, ast.Name)}
    names |= {n.target.id for n in body
              if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
    return names


def test_the_stubs_name_every_public_name_of_the_module(stub):
    import pi2kcca._core as core

    public = {name for name in dir(core) if not name.startswith("_")}
    assert public - names_defined(stub.body) == set()
    # Every class's public methods and properties, too.
    classes = {node.name: node for node in stub.body if isinstance(node, ast.ClassDef)}
    missing = []
    for name in sorted(public & classes.keys()):
        ours = {a for a in vars(getattr(core, name)) if not a.startswith("_")}
        missing += [f"{name}.{a}" for a in sorted(ours - names_defined(classes[name].body))]
    assert missing == []


def test_the_stubs_show_no_raw_cpp_types(installed):
    # A C++ type in a signature (a class bound after the function that uses it, a default
    # argument without a Python repr) becomes an unusable annotation.
    text = (installed / "_core.pyi").read_text(encoding="utf-8")
    assert "pi2kcca::" not in text and "std::" not in text and " object at 0x" not in text


def page_module(page: Path) -> str:
    """A page's Python blocks in order, as one module (they run in one namespace)."""
    return "\n".join(code for _, code in python_blocks(page))


def mypy(paths: list[Path], folder: Path) -> subprocess.CompletedProcess:
    """mypy on these files, against the installed package, with a cache in ``folder``."""
    return subprocess.run(
        [sys.executable, "-m", "mypy", "--cache-dir", str(folder / "cache"),
         "--no-color-output", *map(str, paths)],
        capture_output=True, text=True, env=installed_env(), cwd=folder, check=False)


def test_mypy_accepts_the_documentation_examples(installed, tmp_path):
    files = []
    for page in PAGES:
        code = page_module(page)
        if code:
            files.append(tmp_path / f"{page.stem.lower()}_examples.py")
            files[-1].write_text(code, encoding="utf-8")
    assert len(files) >= 2  # README.md and docs/tasks.md at least
    result = mypy(files, tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr


def test_mypy_sees_a_wrong_call_in_an_example(installed, tmp_path):
    # The check above can fail: mypy knows the module's signatures through the stubs (without
    # them it would see pi2kcca._core as Any and accept this).
    bad = tmp_path / "bad.py"
    bad.write_text("import pi2kcca\n"
                   "task = pi2kcca.load_task('scara-two-via')\n"
                   "task.no_such_attribute\n"
                   "pi2kcca.TimeGrid('five seconds', 0.01)\n", encoding="utf-8")
    result = mypy([bad], tmp_path)
    assert result.returncode == 1, result.stdout + result.stderr
    assert '"Task" has no attribute "no_such_attribute"' in result.stdout
    assert 'Argument 1 to "TimeGrid" has incompatible type "str"' in result.stdout
