"""Atomic output files: the one way the toolkit writes a file.

Everything is first written to a temporary file in the destination's own folder and then moved over
the destination with ``os.replace`` (atomic on POSIX and Windows within one file system): a reader —
or a rerun after a crash, a kill or a full disk — sees either the previous file or the complete new
one, never half a file. On any failure the temporary file is removed and the destination is left as
it was. The new file gets the permissions a normally created file would (``0666 & ~umask``, not
``mkstemp``'s 0600) and is flushed to disk (``fsync``) before the rename.

These primitives raise :class:`OSError` like the file operations they wrap; each caller turns it into
its own :class:`~upu_mb.errors.InputError` message (which file, what for).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, Literal


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], mkdir: bool = False) -> Iterator[Path]:
    """A temporary path to write by name (for libraries that take a file name); moved onto ``path`` on success.

    The temporary file exists (empty) when the block starts; its name keeps ``path``'s suffix last
    (``.name.XXXX.png``) so writers that infer a format from the name still do.

    Args:
        path: the destination file.
        mkdir: create missing parent folders first.

    Raises:
        OSError: the folder or the file cannot be written (the destination is then unchanged).
    """
    dest = Path(path)
    if mkdir:
        dest.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=f".tmp{dest.suffix}", dir=dest.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        yield tmp
        with open(tmp, "rb") as fh:  # the bytes are on disk before the name points at them
            os.fsync(fh.fileno())
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: Literal["w", "wb"] = "w", newline: str | None = None,
                mkdir: bool = False) -> Iterator[IO[Any]]:
    """Open ``path`` for writing (text, UTF-8, or binary); the file appears only when the block ends normally.

    Raises:
        OSError: as :func:`atomic_path`.
    """
    with atomic_path(path, mkdir) as tmp:
        if mode == "wb":
            with open(tmp, "wb") as fb:
                yield fb
        else:
            with open(tmp, "w", encoding="utf-8", newline=newline) as ft:
                yield ft


def write_text(path: str | os.PathLike[str], text: str, mkdir: bool = False) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path.

    Raises:
        OSError: as :func:`atomic_path`.
    """
    with atomic_open(path, "w", mkdir=mkdir) as fh:
        fh.write(text)
    return Path(path)


def write_bytes(path: str | os.PathLike[str], data: bytes, mkdir: bool = False) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path.

    Raises:
        OSError: as :func:`atomic_path`.
    """
    with atomic_open(path, "wb", mkdir=mkdir) as fh:
        fh.write(data)
    return Path(path)


__all__ = ["atomic_open", "atomic_path", "write_bytes", "write_text"]
