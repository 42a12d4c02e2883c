"""A known-sign cascaded PI controller as an hfvlab plug-in file (compiled with Numba).

The law and its plug-in class live in the package, ``src/hfvlab/control/pi.py`` (the worked example of
docs/plugins.md: a ``step`` compiled with ``@njit``, ``parameters`` from the scenario's set-up, the
gains as ``options``); this file makes it loadable as a file spec, the way your own plug-in is:

    hfvlab simulate paper-nominal-v1 --controller examples/pi_baseline.py:PIBaseline
    hfvlab simulate paper-repro-v1 --controller examples/pi_baseline.py:PIKnown   # told the faulted directions
    python examples/compare_with_pca.py
"""

from hfvlab.control.pi import GAINS, PIBaseline, PIKnown

__all__ = ["GAINS", "PIBaseline", "PIKnown"]
