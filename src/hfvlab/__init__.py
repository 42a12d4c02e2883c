"""hfvlab: longitudinal hypersonic flight vehicle simulation and tracking-controller laboratory.

The package implements the plant, controllers and scenario of Lv, De Schutter, Wang and Shen,
"Fuzzy adaptive zero-error-constrained tracking control for HFVs in the presence of multiple
unknown control directions", and the instruments to test its claims.
"""

import os
import re
import signal
import sys


def _is_the_command() -> bool:
    """Whether this process is the ``hfvlab`` command itself (its console script named on the interpreter's command
    line), not a program importing the package nor a worker process it started (whose ``sys.argv`` is the parent's
    but whose interpreter ran another command line)."""
    argv = getattr(sys, "argv", None) or [""]
    name = re.sub(r"(-script\.pyw?|\.exe)?$", "", os.path.basename(argv[0]))
    return name == "hfvlab" and argv[0] in getattr(sys, "orig_argv", ())


def _interrupted_at_launch(signum: int, frame: object) -> None:
    """A Ctrl-C while the command's modules load, before it runs (nothing to keep or clean up yet): one line."""
    os.write(2, b"hfvlab: interrupted\n")
    os._exit(130)


if _is_the_command() and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
    # first, before the imports that take the command's first ~50 ms (hfvlab.campaigns.interrupts takes over)
    signal.signal(signal.SIGINT, _interrupted_at_launch)

from importlib.metadata import PackageNotFoundError, version  # noqa: E402

try:
    __version__ = version("hfvlab")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
