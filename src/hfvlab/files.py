"""Writing files so that a reader never sees half of one: a temporary name in the same folder, then a rename.

Files that belong together (a run's time series and the metadata that describes it) are written all to temporary
names first and renamed only once every one is whole (:func:`atomic_write_all`): a full disk changes none of them.
A folder is tried with a small write before a long computation whose first output comes late
(:func:`check_writable`).
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path

__all__ = ["atomic_write", "atomic_write_all", "atomic_write_text", "check_writable", "remove_stale_temporaries",
           "local_copy", "PROBE_BYTES"]  # fmt: skip

PROBE_BYTES = 4096
"""Size of the write :func:`check_writable` tries [bytes]: one block of a disk (a full disk refuses it)."""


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
    atomic_write_all({path: write})


def _temporary(path: Path) -> Path:
    return path.with_name(f".{path.name}.tmp-{os.getpid()}")


def atomic_write_all(files: Mapping[Path, Callable[[Path], object]]) -> None:
    """Write every file of ``files`` to a temporary name beside it, then rename them into place, in their order.

    A write that fails (a full disk, a folder in a file's place) leaves every file as it was and no temporary
    behind; the renames come only once every file is whole, and a rename needs no room on the disk. A process
    killed during the renames (a moment of microseconds) may leave the first files new and the last ones old: a
    reader that must never pair them writes the one it keys on last, holding a hash of the others (as
    :meth:`hfvlab.sim.result.SimulationResult.write` does).

    Parameters
    ----------
    files : mapping of Path to callable
        Each file to (re)place, and what writes the whole file at the path it is given.

    Raises
    ------
    OSError
        A file could not be written; its ``filename`` is that file (not its temporary name).
    """
    tmps = {path: _temporary(path) for path in files}
    try:
        for path, write in files.items():
            with _named(path, tmps[path]):
                write(tmps[path])
        for path, tmp in tmps.items():
            with _named(path, tmp):  # a folder in the file's place is found here
                os.replace(tmp, path)
    finally:
        for tmp in tmps.values():
            if tmp.exists() and not tmp.is_dir():
                tmp.unlink()


@contextlib.contextmanager
def _named(path: Path, tmp: Path) -> Iterator[None]:
    """An OSError inside names ``path``, the file meant, not its temporary ``tmp``."""
    try:
        yield
    except OSError as exc:
        if exc.filename is None or str(exc.filename) == str(tmp):
            why = exc.strerror or str(exc).rsplit("Detail: ", 1)[-1]
            raise type(exc)(exc.errno, why, str(path)) from None
        raise


def remove_stale_temporaries(folder: Path, names: Iterable[str]) -> None:
    """Remove the temporaries of files ``names`` in ``folder`` that a killed process left (``.NAME.tmp-PID`` of a
    process that no longer runs); those of a live process are its own and stay.

    Parameters
    ----------
    folder : Path
    names : iterable of str
        File names whose temporaries are looked for.
    """
    for name in names:
        for tmp in folder.glob(f".{name}.tmp-*"):
            pid = tmp.name.rsplit("-", 1)[-1]
            if not pid.isdigit() or int(pid) == os.getpid():
                continue
            try:
                os.kill(int(pid), 0)
                continue  # a process of that number runs: it may be writing it
            except ProcessLookupError:
                pass
            except (PermissionError, OverflowError):  # another user's process (or no such number): left alone
                continue
            with contextlib.suppress(OSError):
                tmp.unlink()


def check_writable(folder: Path, size: int = PROBE_BYTES) -> None:
    """Write ``size`` bytes into a temporary file of ``folder`` (to its disk) and remove it: a folder that cannot
    be written, or a full disk, is said before a long computation whose first output comes late.

    Parameters
    ----------
    folder : Path
        An existing folder.
    size : int
        Bytes written [bytes].

    Raises
    ------
    OSError
        The write failed; its ``filename`` is ``folder`` and its message says that a test write failed.
    """
    probe = folder / f".hfvlab-write-test.tmp-{os.getpid()}"
    try:
        with probe.open("wb") as fh:
            fh.write(b"\0" * size)
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        why = f"{exc.strerror or type(exc).__name__} (a test write of {size} bytes failed before any work)"
        raise type(exc)(exc.errno, why, str(folder)) from None
    finally:
        with contextlib.suppress(OSError):
            probe.unlink()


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
