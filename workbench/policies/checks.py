"""What loading any policy's checkpoint checks, in one place: a model made for this arm and these tasks, at the input
size its profile trained at, with finite weights; and the precision it trained at."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from workbench.arm import load_arm
from workbench.errors import WorkbenchError
from workbench.tasks import TASKS

INPUT_SIDE = (16, 4096)              # pixels, as `collect --resolution` bounds a frame


def check_arm_and_tasks(mcfg, path: Path) -> None:
    """A model's config (any policy's) made for this arm, limits and all, and this task set."""
    arm = load_arm()
    if tuple(mcfg.joints) != arm.names or not np.allclose(mcfg.joint_low, arm.lower) \
            or not np.allclose(mcfg.joint_high, arm.upper):
        raise WorkbenchError(f"{path}: made for another arm (joints {list(mcfg.joints)})")
    unknown = [t for t in mcfg.tasks if t not in TASKS]
    if not mcfg.tasks or unknown:
        raise WorkbenchError(f"{path}: made for another task set ({list(mcfg.tasks)}): {unknown[0] if unknown else '(none)'!r} "
                             f"is no registered task (registered: {', '.join(TASKS)}; install the package that provides it)")


def check_input_size(ck: dict, path: Path) -> None:
    """The input size is in the config only, not in the weights (the backbones pool any size): an edited one would
    score resized frames the model never saw. It must be a width and height, and the one its profile trained at."""
    size = ck["config"]["model"].get("input_size")
    lo, hi = INPUT_SIDE
    if not (isinstance(size, (list, tuple)) and len(size) == 2
            and all(isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi for v in size)):
        raise WorkbenchError(f"{path}: its config input_size {size!r} is not a width and height of {lo} to {hi} pixels "
                             "(edited?)")
    profile = ck["config"].get("profile")
    trained = profile.get("input_size") if isinstance(profile, dict) else None
    if trained is not None and list(trained) != list(size):
        raise WorkbenchError(f"{path}: its config input_size {list(size)} is not the {list(trained)} its profile "
                             f"{profile.get('name', '?')!r} trained at (edited?); the model would see frames it never saw")


def check_finite_weights(state: dict, path: Path) -> None:
    """A diverged or damaged model predicts NaN for every demo: refused before the work, naming a tensor."""
    bad = [k for k, v in state.items() if torch.is_tensor(v) and v.is_floating_point() and not bool(torch.isfinite(v).all())]
    if bad:
        more = f" and {len(bad) - 1} more" if len(bad) > 1 else ""
        raise WorkbenchError(f"{path}: its weights hold NaN or infinity ({bad[0]}{more}); the training diverged or "
                             "the file was damaged: retrain, or evaluate another checkpoint")


def trained_precision(ck: dict) -> str:
    """The precision a checkpoint trained at; runs from before precisions were recorded trained at fp32."""
    return ck["config"].get("train", {}).get("precision") or "fp32"
