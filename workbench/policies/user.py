"""A user's own policy for `workbench rollout --policy module:factory` or `--policy path/to/file.py:factory`: the
factory's object, with reset() and act(obs). A module is looked up from the current folder too (as `python -m`
does), so a policy file beside the user imports as they wrote it."""
from __future__ import annotations

import importlib
import importlib.util
import inspect
import os
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from workbench.errors import WorkbenchError, first_line
from workbench.policies.registry import POLICIES


def load_factory(spec: str) -> Any:
    """`module:factory` or `file.py:factory` -> the factory; one line for anything that does not load (a missing
    module or file, a syntax error, an import that raises, no such name)."""
    where, _, name = spec.rpartition(":")
    if not where or not name:
        raise WorkbenchError(f"--policy {spec!r}: one of {', '.join(POLICIES)}, module:factory or file.py:factory")
    try:
        module = _from_file(Path(where)) if where.endswith(".py") else _from_module(where)
        return getattr(module, name)
    except WorkbenchError:
        raise
    except SyntaxError as exc:
        raise WorkbenchError(f"--policy {spec}: {exc.filename}:{exc.lineno}: syntax error ({exc.msg})") from None
    except Exception as exc:
        raise WorkbenchError(f"--policy {spec}: cannot load it ({type(exc).__name__}: {first_line(exc)})") from None


def _from_module(name: str) -> ModuleType:
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.insert(0, os.getcwd())
    return importlib.import_module(name)


def _from_file(path: Path) -> ModuleType:
    if not path.is_file():
        raise WorkbenchError(f"--policy {path}: no such file")
    mod_name = f"workbench_user_policy_{path.resolve().stem}"
    spec = importlib.util.spec_from_file_location(mod_name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module             # a dataclass or pickle inside it looks its module up by name
    spec.loader.exec_module(module)
    return module


def user_policy(spec: str, env) -> Any:
    """The factory's policy (called with the environment if it takes an argument)."""
    factory = load_factory(spec)
    if not callable(factory):
        raise WorkbenchError(f"--policy {spec}: {spec.rpartition(':')[2]} is not callable")
    try:
        takes_env = bool(inspect.signature(factory).parameters)
    except (TypeError, ValueError):
        takes_env = False
    try:
        policy = factory(env) if takes_env else factory()
    except Exception as exc:
        raise WorkbenchError(f"--policy {spec}: the factory raised {type(exc).__name__}: {first_line(exc)}") from None
    if not (callable(getattr(policy, "reset", None)) and callable(getattr(policy, "act", None))):
        raise WorkbenchError(f"--policy {spec}: the factory's object needs reset() and act(obs) methods")
    return policy
