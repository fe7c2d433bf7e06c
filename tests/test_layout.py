"""One import name for every module: the design's top-level folders are `workbench`'s subpackages (through
symbolic links, so that static tools see them) and are never importable under a second, top-level name, which
would load every module twice and give two copies of each class."""
from __future__ import annotations

import importlib
import pkgutil
import sys
from pathlib import Path

import pytest

import workbench
from tests.helpers import ROOT

SIBLINGS = ("analysis", "recorders", "scenes", "urdf")


@pytest.mark.parametrize("name", SIBLINGS)
def test_a_sibling_folder_does_not_import_as_a_top_level_name(name):
    sys.modules.pop(name, None)
    with pytest.raises(ImportError, match=f"workbench.{name}"):
        importlib.import_module(name)
    assert name not in sys.modules


@pytest.mark.parametrize("name", SIBLINGS)
def test_each_subpackage_is_the_folder_beside_the_package(name):
    link = ROOT / "workbench" / name
    assert link.is_symlink() and link.resolve() == (ROOT / name).resolve()
    module = importlib.import_module(f"workbench.{name}")
    assert Path(module.__file__).resolve() == (ROOT / name / "__init__.py").resolve()


def test_no_file_is_loaded_as_two_modules():
    for info in pkgutil.walk_packages(workbench.__path__, "workbench."):
        importlib.import_module(info.name)
    files: dict[Path, str] = {}
    for name, module in list(sys.modules.items()):
        where = getattr(module, "__file__", None)
        if not where or not (name == "workbench" or name.startswith("workbench.")):
            continue
        real = Path(where).resolve()
        assert real not in files, f"{real} is loaded as both {files[real]} and {name}"
        files[real] = name
    assert len(files) > 40
