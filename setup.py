"""Packages found automatically, nothing listed by hand: `workbench` and every package below it, the
symlinked sibling folders (workbench/analysis -> ../analysis, ...) included. Everything else lives in
pyproject.toml."""
from setuptools import find_packages, setup

setup(packages=find_packages(include=["workbench", "workbench.*"]))
