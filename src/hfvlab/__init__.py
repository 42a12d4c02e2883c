"""hfvlab: longitudinal hypersonic flight vehicle simulation and tracking-controller laboratory.

The package implements the plant, controllers and scenario of Lv, De Schutter, Wang and Shen,
"Fuzzy adaptive zero-error-constrained tracking control for HFVs in the presence of multiple
unknown control directions", and the instruments to test its claims.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("hfvlab")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
