"""workbench: the MSRnet coffee-maker study as runnable software.

The repository's top-level folders `analysis/`, `recorders/`, `scenes/` and `urdf/` are this package's
subpackages through the symbolic links `workbench/analysis -> ../analysis` (and so on): the one import name
is `workbench.analysis`, a static checker or an IDE resolves it from the files alone, and setuptools copies
the linked folders into the wheel as ordinary subpackages.
"""

__version__ = "0.1.0"
