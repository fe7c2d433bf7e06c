"""workbench: the MSRnet coffee-maker study as runnable software.

The repository's top-level folders `analysis/`, `recorders/`, `scenes/` and `urdf/` are this package's
subpackages (`workbench.analysis`, ...): a wheel installs them there (pyproject's package-dir), so a user's
environment gains the one import name `workbench`. In a source checkout the same names resolve to the
folders beside this one.
"""
from pathlib import Path as _Path

__version__ = "0.1.0"
SUBPACKAGES = ("analysis", "recorders", "scenes", "urdf")

_root = _Path(__file__).resolve().parent.parent
if (_root / "pyproject.toml").is_file() and all((_root / s / "__init__.py").is_file() for s in SUBPACKAGES):
    __path__.append(str(_root))          # a source checkout: workbench.analysis is ../analysis
