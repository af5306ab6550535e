"""Writing files: values made JSON-able (``to_jsonable``) and files that appear whole or not at
all (``atomic_file``: written to a temporary file beside them, then renamed); and the package's
one way to a TOML reader (``toml_module``)."""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

# --- JSON ------------------------------------------------------------------------------------


def to_jsonable(value: Any) -> Any:
    """Plain JSON values: arrays become lists, NaN and infinities None (JSON has neither)."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if value is None or isinstance(value, (bool, int, str)):
        return value
    return str(value)


def _default_file_mode() -> int:
    # mkstemp creates files readable by their owner only; results are ordinary files, so they
    # get the mode open() would give them (0666 less the umask).
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_FILE_MODE = _default_file_mode()


@contextlib.contextmanager
def atomic_file(path: str | os.PathLike, binary: bool = False):
    """A file to write that appears at ``path`` only when complete: written to a temporary file
    in the same folder, then renamed over ``path``. A reader, or a run interrupted by Ctrl-C,
    never sees half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, _FILE_MODE)
        with os.fdopen(fd, "wb" if binary else "w",
                       **({} if binary else {"encoding": "utf-8", "newline": ""})) as stream:
            yield stream
        os.replace(tmp, path)
    except BaseException as error:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(error, OSError) and error.filename is None:
            # A write that fails (a full disk: "[Errno 28] No space left on device") names no
            # file; the error then names the one that was being written.
            raise OSError(error.errno, error.strerror, str(path)) from error
        raise


# List items per piece of compact JSON text (see _json_pieces).
_PIECE_ITEMS = 1000


def _json_pieces(value: Any) -> Iterator[str]:
    """The compact JSON text of ``value``, json.dumps's byte for byte (shortest repr of every
    float, so that the numbers read back exactly), in pieces each made by json's C encoder.
    json.dump would use the pure-Python encoder, which takes twice as long (the 8 MB
    results.json of the default reproduce: 1.0 s against 0.5 s), and one json.dumps of a large
    document (the trajectory of a 1,000,000-step task) would hold all of its text in memory at
    once. So dictionaries are taken apart key by key and long lists in slices."""
    if isinstance(value, dict) and value and all(isinstance(k, str) for k in value):
        for i, (key, item) in enumerate(value.items()):
            yield ("{" if i == 0 else ", ") + json.dumps(key) + ": "
            yield from _json_pieces(item)
        yield "}"
    elif isinstance(value, list) and len(value) > _PIECE_ITEMS:
        for i in range(0, len(value), _PIECE_ITEMS):
            text = json.dumps(value[i:i + _PIECE_ITEMS], allow_nan=False)
            yield ("[" if i == 0 else ", ") + text[1:-1]
        yield "]"
    else:
        yield json.dumps(value, allow_nan=False)


def write_json_atomic(path: Path, data: Any, indent: int | None = None) -> None:
    """``data`` as JSON (compact, or indented by ``indent``), atomically; ValueError for a NaN
    or an infinity, which JSON does not have (``to_jsonable`` makes them None)."""
    with atomic_file(path) as stream:
        if indent is None:
            stream.writelines(_json_pieces(data))
        else:
            json.dump(data, stream, indent=indent, allow_nan=False)
        stream.write("\n")


def write_text_atomic(path: Path, text: str) -> None:
    with atomic_file(path) as stream:
        stream.write(text)


# --- TOML -----------------------------------------------------------------------------------


def toml_module():
    """The TOML reader: ``tomllib`` (Python >= 3.11), else ``tomli`` if it is installed, else
    None (each caller says what it needs the reader for)."""
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        try:
            import tomli as tomllib
        except ImportError:
            return None
    return tomllib
