"""Which torch device a run uses: one home for the choice (train, evaluate and the benchmarks ask here)."""
from __future__ import annotations

import torch

from workbench.errors import WorkbenchError


def pick_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        dev = torch.device(name)
    except RuntimeError:
        raise WorkbenchError(f"unknown device {name!r}") from None
    if dev.type not in ("cpu", "cuda"):
        raise WorkbenchError(f"--device {name!r}: workbench runs on auto, cpu or cuda[:N]")
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise WorkbenchError("--device cuda asked for, but torch sees no CUDA device")
    if dev.type == "cuda" and dev.index is not None and dev.index >= torch.cuda.device_count():
        raise WorkbenchError(f"--device {name}: torch sees {torch.cuda.device_count()} CUDA devices")
    return dev
