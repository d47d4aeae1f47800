"""Files on disk: atomic writes, and results folders that mdo owns.

A results folder carries a marker file (``MARKER``) that says mdo wrote it;
only such a folder (or a new or empty one) is ever written into, replaced or
cleaned, so ``--out`` can never move or delete a user's file or folder.
Writers of one folder are serialised by a lock file beside it
(``results_lock``, from the maintained ``filelock`` package).
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

import numpy as np

#: File that marks a folder as written by mdo.
MARKER = ".mdo-results"

#: Seconds a writer waits for another one writing the same folder.
LOCK_TIMEOUT = 900.0


def json_number(value: float | None) -> float | None:
    """A number for JSON: a float, or None for None, NaN and infinity (JSON has neither)."""
    return None if value is None or not math.isfinite(value) else float(value)


def jsonable(obj: Any) -> Any:
    """``obj`` with NumPy scalars made Python ones and every float through ``json_number``
    (dicts, lists and tuples recursively), ready for ``json.dumps``."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return json_number(float(obj))
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


class OutputError(ValueError):
    """An output path that mdo must not write to (one-line message)."""


def write_atomic(path: Path, write: Callable[[IO[bytes]], Any]) -> None:
    """Write through a temporary file in the same folder, fsync it, then ``os.replace``.

    ``write`` receives the binary file object. On any error the temporary file
    is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.fchmod(fd, 0o644)  # mkstemp's 0600 would make results private
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def check_output_dir(path: Path) -> Path:
    """``path`` if mdo may write a results folder there, else an ``OutputError``.

    Allowed: a path that does not exist yet (under folders), an empty folder,
    or a folder that carries ``MARKER``.
    """
    path = Path(path)
    for p in (path, *path.parents):
        if p.exists() and not p.is_dir():
            what = "is a file" if p == path else f"lies under the file {p}"
            raise OutputError(f"output folder {path} {what}: choose a folder")
    if path.is_dir() and not (path / MARKER).exists() and any(path.iterdir()):
        raise OutputError(
            f"output folder {path} exists and was not written by mdo (no {MARKER} in it):"
            " choose a new or empty folder"
        )
    return path


def mark(folder: Path) -> None:
    """Create ``folder`` (readable by all, mode 0755) and its ``MARKER``."""
    folder.mkdir(parents=True, exist_ok=True)
    folder.chmod(0o755)
    (folder / MARKER).write_text("written by mdo\n", encoding="utf-8")


def claim_output_dir(path: Path) -> Path:
    """``check_output_dir``, then create the folder with its marker."""
    path = check_output_dir(path)
    mark(path)
    return path


def stale_temporaries(folder: Path) -> list[Path]:
    """Hidden work folders of ``folder`` left by an interrupted writer
    (``.NAME.XXXX`` from ``replace_folder``, and ``.NAME.old``)."""
    parent = folder.parent
    if not parent.is_dir():
        return []
    return [p for p in parent.glob(f".{folder.name}.*") if p.is_dir() and (p / MARKER).exists()]


@contextmanager
def results_lock(folder: Path) -> Iterator[None]:
    """Hold the lock of ``folder`` (``.NAME.lock`` beside it) while writing it."""
    from filelock import FileLock, Timeout  # only writers need it (40 ms of asyncio at import)

    folder.parent.mkdir(parents=True, exist_ok=True)
    lock = FileLock(str(folder.parent / f".{folder.name}.lock"), timeout=LOCK_TIMEOUT)
    try:
        with lock:
            yield
    except Timeout as exc:
        raise OutputError(
            f"output folder {folder} is being written by another mdo process"
            f" (waited {LOCK_TIMEOUT:g} s for {exc.lock_file})"
        ) from exc


@contextmanager
def replace_folder(folder: Path) -> Iterator[Path]:
    """A new version of the results folder ``folder``, swapped in whole on success.

    Yields a marked work folder beside ``folder``; when the block ends without
    error the old folder (only ever one that ``check_output_dir`` allows) is
    replaced by it, so a reader sees either the old folder or the new one.
    Under ``results_lock``: concurrent writers take turns, and work folders
    left by a killed writer are removed first.
    """
    folder = check_output_dir(folder)
    with results_lock(folder):
        for stale in stale_temporaries(folder):
            shutil.rmtree(stale)
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", dir=folder.parent))
        try:
            mark(tmp)
            yield tmp
            old = None
            if folder.exists():
                old = folder.with_name(f".{folder.name}.old")
                os.replace(folder, old)
            os.replace(tmp, folder)
            if old is not None:
                shutil.rmtree(old)
        finally:
            if tmp.exists():
                shutil.rmtree(tmp)
