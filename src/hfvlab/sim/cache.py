"""Keep Numba's on-disk cache of the compiled loop in step with every source file it is compiled from.

Numba keys its cache on the modification time of the file that defines the compiled function only,
so an edit to a building block (a plant coefficient function, the control law, a layout) would leave
stale machine code in use. :func:`ensure_fresh` discards the cached code when the hash of the sources
it is compiled from has changed.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

__all__ = ["SOURCES", "PRESENTATION", "source_fingerprint", "code_fingerprint", "ensure_fresh", "ensure_plant_fresh", "is_cached"]

_ROOT = Path(__file__).resolve().parents[1]
SOURCES = ("flat.py", "metrics.py", "reference.py", "plant", "control", "sim")
"""Files and folders (relative to the package) whose Python files the compiled loop is built from."""


def source_fingerprint() -> str:
    """Hash of every source file the compiled loop is built from.

    Returns
    -------
    str
        The first 16 hex digits of the SHA-256 of the files' names and contents.
    """
    h = hashlib.sha256()
    for rel in SOURCES:
        path = _ROOT / rel
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(str(f.relative_to(_ROOT)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


_CODE_FP: list[str] = []


PRESENTATION = ("cli.py", "reproduction", "document.py", "plotting", "campaigns/report.py")
"""Modules that only present results (the command line, the report, the figures): a change to them changes no
flight, so :func:`code_fingerprint` leaves them out and an edited report reuses the flights already made."""


def _presentation(rel: Path) -> bool:
    text = rel.as_posix()
    return any(text == p or text.startswith(p + "/") for p in PRESENTATION)


def code_fingerprint() -> str:
    """Hash of the package's Python sources and data that flights depend on: cached flights are reused only by
    the same code.

    Every ``.py`` and ``.toml`` file of the package counts except the presentation modules of
    :data:`PRESENTATION` (a new module counts until it is listed there). Computed once per process.

    Returns
    -------
    str
        16 hex digits of the SHA-256 over those files' names and contents.
    """
    if not _CODE_FP:
        root = _ROOT
        h = hashlib.sha256()
        for f in sorted(root.rglob("*")):
            if (f.suffix in (".py", ".toml") and "__pycache__" not in f.parts
                    and not _presentation(f.relative_to(root))):  # fmt: skip
                h.update(f.relative_to(root).as_posix().encode())
                h.update(f.read_bytes())
        _CODE_FP.append(h.hexdigest()[:16])
    return _CODE_FP[0]


def _locate(dispatcher: Any) -> tuple[Path, str] | None:
    try:
        impl = dispatcher._cache._impl
        return Path(impl.locator._cache_path), Path(dispatcher.py_func.__code__.co_filename).stem
    except Exception:  # pragma: no cover - numba internals moved
        return None


def is_cached(dispatcher: Any) -> bool:
    """Whether compiled code of ``dispatcher`` for the current sources is on disk (so no compilation is due).

    Parameters
    ----------
    dispatcher : numba dispatcher
        A function compiled with ``cache=True``.

    Returns
    -------
    bool
    """
    where = _locate(dispatcher)
    if where is None:  # pragma: no cover
        return False
    cache_dir, stem = where
    marker = cache_dir / f"hfvlab-{stem}.fingerprint"
    try:
        fresh = marker.exists() and marker.read_text() == source_fingerprint()
        return fresh and any(cache_dir.glob(f"{stem}.{dispatcher.__name__}-*.nbi"))
    except OSError:  # pragma: no cover
        return False


def ensure_fresh(dispatcher: Any) -> None:
    """Drop the on-disk cache of ``dispatcher`` (a cached Numba function) when its sources changed.

    Parameters
    ----------
    dispatcher : numba dispatcher
        A function compiled with ``cache=True``.
    """
    where = _locate(dispatcher)
    if where is None:  # pragma: no cover - nothing to do
        return
    cache_dir, stem = where
    stamp = source_fingerprint()
    marker = cache_dir / f"hfvlab-{stem}.fingerprint"
    try:
        if marker.exists() and marker.read_text() == stamp:
            return
        for f in cache_dir.glob(f"{stem}.*.nb[ic]"):
            f.unlink(missing_ok=True)
        cache_dir.mkdir(parents=True, exist_ok=True)
        marker.write_text(stamp)
    except OSError:  # pragma: no cover - read-only install: Numba falls back to its own locator
        return


_plant_checked = False
PLANT_COMPILE_S = 20
"""What compiling the plant's functions takes from cold on a 2-core machine [s] (quoted when it happens)."""


def ensure_plant_fresh(announce: bool = False) -> None:
    """:func:`ensure_fresh` for the plant's own compiled functions (the model and its Jacobian, the trim's Newton
    loop), once per process: they are cached apart from the closed loop and called before it (trims, the
    feasibility check).

    Parameters
    ----------
    announce : bool
        Say on stderr that they compile now, when they are not on disk (the command line's trim, linearize and
        feasibility do; a flight says so for its closed loop instead, and a campaign's workers stay silent).
    """
    global _plant_checked
    if _plant_checked:
        return
    import sys

    from ..plant.dynamics import derivatives
    from ..plant.trim import _newton

    for dispatcher in (derivatives, _newton):  # one per cached module: dynamics.*, trim.*
        ensure_fresh(dispatcher)
    if announce and not all(is_cached(d) for d in (derivatives, _newton)):
        print("hfvlab: compiling the plant model and its trim (once per installation and source change; about "
              f"{PLANT_COMPILE_S} s on a 2-core machine)", file=sys.stderr, flush=True)  # fmt: skip
    _plant_checked = True
