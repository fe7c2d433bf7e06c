"""The arithmetic a run computes in: fp32, or mixed precision through `torch.autocast` (bfloat16 on a CPU's
AVX-512-BF16/AMX units or a GPU that has it; float16 with a gradient scaler on a GPU without bfloat16).

Only the model's forward pass (and so its backward) runs in the low precision: the weights, the optimiser's
state, the loss and the FK stay fp32, and a checkpoint is fp32 whatever trained it, so it loads at any
precision. `auto` is bf16 where the device computes it natively (it is emulated, and slower than fp32, on a
CPU without AVX-512-BF16) and fp32 elsewhere; a run records the precision it resolved to."""
from __future__ import annotations

import contextlib
from typing import TYPE_CHECKING, Any

from workbench.errors import WorkbenchError

if TYPE_CHECKING:
    import torch

PRECISIONS = ("auto", "fp32", "bf16", "fp16")


def native_bf16(device: torch.device) -> bool:
    """Whether `device` computes bfloat16 in hardware: AVX-512-BF16 (or AMX) on a CPU, bf16 support on a GPU."""
    import torch

    if device.type == "cuda":
        return bool(torch.cuda.is_bf16_supported())
    return bool(torch.cpu._is_avx512_bf16_supported() or torch.cpu._is_amx_tile_supported())


def resolve_precision(name: str, device: torch.device) -> str:
    """fp32, bf16 or fp16: `name` made concrete for `device`, refused in one line where the device cannot run it."""
    if name not in PRECISIONS:
        raise WorkbenchError(f"unknown precision {name!r} (choose from {', '.join(PRECISIONS)})")
    if name == "auto":
        return "bf16" if native_bf16(device) else "fp32"
    if name == "fp16" and device.type != "cuda":
        raise WorkbenchError("--precision fp16 needs a GPU (its gradient scaler is CUDA's); on a CPU use bf16")
    if name == "bf16" and device.type == "cuda" and not native_bf16(device):
        raise WorkbenchError("--precision bf16: this GPU has no bfloat16; use fp16")
    return name


def low_dtype(name: str) -> torch.dtype | None:
    """The dtype autocast computes in, None at fp32."""
    import torch

    return {"bf16": torch.bfloat16, "fp16": torch.float16}.get(name)


def autocast(name: str, device: torch.device) -> contextlib.AbstractContextManager:
    """The context a forward pass runs under: autocast at bf16/fp16, nothing at fp32."""
    import torch

    dtype = low_dtype(name)
    return torch.autocast(device.type, dtype=dtype) if dtype is not None else contextlib.nullcontext()


def grad_scaler(name: str, device: torch.device) -> Any:
    """float16's gradients underflow without loss scaling; bfloat16 has fp32's range and needs none."""
    import torch

    return torch.amp.GradScaler(device.type) if name == "fp16" else None


def as_fp32(out: dict) -> dict:
    """A model's outputs in fp32 (None kept): the loss, the FK and the metrics read them at full precision."""
    import torch

    return {k: v.float() if isinstance(v, torch.Tensor) and v.is_floating_point() else v for k, v in out.items()}
