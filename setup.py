"""Packages found automatically, nothing listed by hand: `workbench` and every package below it, and the
repository's sibling folders installed as its subpackages (workbench.analysis, .recorders, .scenes, .urdf).
Everything else lives in pyproject.toml."""
from setuptools import find_packages, setup

SIBLINGS = ("analysis", "recorders", "scenes", "urdf")

packages = find_packages(include=["workbench", "workbench.*"])
package_dir = {}
for name in SIBLINGS:
    for pkg in [name, *(f"{name}.{p}" for p in find_packages(name))]:
        packages.append(f"workbench.{pkg}")
    package_dir[f"workbench.{name}"] = name

setup(packages=packages, package_dir=package_dir)
