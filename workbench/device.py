"""What a run computes on: the CPU cores it may use and its torch device (one home for both choices; collect,
train, evaluate and the benchmarks ask here). torch is imported only for the device, so a collection worker
that asks for cores does not load it."""
from __future__ import annotations

import os
from typing import TYPE_CHECKING

from workbench.errors import WorkbenchError

if TYPE_CHECKING:
    import torch


def available_cores() -> int:
    """The CPUs this process may run on (its affinity, not the machine's count): collection workers, threads."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def pick_device(name: str) -> torch.device:
    import torch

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


def fast_layout(model: torch.nn.Module) -> torch.nn.Module:
    """The model with channels-last convolution weights (its activations follow): the same fp32 arithmetic, and
    on an x86 CPU with oneDNN about 1.5x the training images/s of the default layout on one thread, 1.2x on two
    (benchmarks/memory_layout.py). Parameter names and values are untouched, so checkpoints load either way."""
    import torch

    return model.to(memory_format=torch.channels_last)  # type: ignore[call-overload]  # torch's stubs lack the memory_format overload
