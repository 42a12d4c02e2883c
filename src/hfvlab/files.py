"""Writing files so that a reader never sees half of one: a temporary name in the same folder, then a rename."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_text", "local_copy"]


def atomic_write(path: Path, write: Callable[[Path], object]) -> None:
    """Call ``write(tmp)`` on a temporary name beside ``path``, then rename it to ``path``.

    Parameters
    ----------
    path : Path
        The file to (re)place.
    write : callable
        Writes the whole file at the path it is given.

    Raises
    ------
    OSError
        The file could not be written (a full disk, a folder in its place); its ``filename`` is ``path`` and
        nothing is left behind.
    """
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        if exc.filename is None or str(exc.filename) == str(tmp):  # name the file meant, not the temporary one
            why = exc.strerror or str(exc).rsplit("Detail: ", 1)[-1]
            raise type(exc)(exc.errno, why, str(path)) from None
        raise
    finally:
        if tmp.exists() and not tmp.is_dir():
            tmp.unlink()


def atomic_write_text(path: Path, text: str) -> None:
    """:func:`atomic_write` of a text (UTF-8)."""
    atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def local_copy(path: str, text: str) -> str:
    """``path`` when it holds ``text`` on this machine, else a copy of ``text`` in the local cache, same file name.

    A worker of a cluster without a shared filesystem reads the files of a plan (a vehicle, a plug-in) from the
    copy the plan carried: ``TMPDIR/hfvlab-files/<sha256 of text>/<name>``, written once, atomically.

    Parameters
    ----------
    path : str
        Where the file was read when the plan was made.
    text : str
        Its contents.

    Returns
    -------
    str
        A path holding ``text``.
    """
    import hashlib
    import tempfile

    p = Path(path)
    try:
        if p.is_file() and p.read_text(encoding="utf-8") == text:
            return path
    except (OSError, UnicodeDecodeError):
        pass
    cached = Path(tempfile.gettempdir()) / "hfvlab-files" / hashlib.sha256(text.encode()).hexdigest()[:16] / p.name
    if not cached.is_file():
        cached.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(cached, text)
    return str(cached)
