"""The workbench's URDF files, found wherever the project is installed or checked out."""
from __future__ import annotations

if __name__ != "workbench.urdf":     # reachable as a top-level `urdf` from the repository root too: one name only
    raise ImportError("this folder is the subpackage workbench.urdf: import it by that name")

from importlib import resources
from pathlib import Path

ARM = "so101_arm.urdf"


def urdf_dir() -> Path:
    """The folder that holds every URDF of the workbench."""
    return Path(str(resources.files(__name__)))


def urdf_path(name: str) -> Path:
    """Path of one URDF by file name (a task plugin's own: an absolute path); a clear error when it is not there."""
    path = Path(name) if Path(name).is_absolute() else urdf_dir() / name
    if not path.is_file():
        raise FileNotFoundError(f"no URDF named {name!r} in {urdf_dir()}")
    return path


def cup_urdf(cup: str, content: str | None = None) -> str:
    """File name of a cup variant, optionally holding powder, coffee or water."""
    return f"cup_{cup}.urdf" if content is None else f"cup_{cup}_{content}.urdf"


def spoon_urdf(spoon: str) -> str:
    return f"spoon_{spoon}.urdf"


SUGAR = "sugar.urdf"


def saucer_urdf(saucer: str) -> str:
    return f"saucer_{saucer}.urdf"


def distractor_urdf(kind: str) -> str:
    return f"distractor_{kind}.urdf"
