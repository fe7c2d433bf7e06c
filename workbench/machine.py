"""The machine a run ran on, recorded (key "machine") beside what it measured: a results.json, a rollout's
eval_info.json, a training run's config.json, a study's plan.json. A rate or a time is read against the CPU, its
vector units and the torch that made it (bf16 is native on AVX512-BF16/AMX, emulated and slower elsewhere).

A record, never a setting: nothing compares it, so a run resumed on another machine goes on (its record then names
the machine of the latest call). Linux's /proc/cpuinfo names the CPU; elsewhere `platform` does, and torch's own
checks say what the CPU has."""
from __future__ import annotations

import os
import platform
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import torch

CPUINFO = Path("/proc/cpuinfo")
# what the record asks of the CPU: its key, its name in the one line, its /proc/cpuinfo flag, torch's check
UNITS = (("avx512", "AVX-512", "avx512f", "_is_avx512_supported"),
         ("avx512_bf16", "AVX512-BF16", "avx512_bf16", "_is_avx512_bf16_supported"),
         ("amx", "AMX", "amx_tile", "_is_amx_tile_supported"))


def _cpuinfo() -> dict[str, str]:
    """The first processor's fields of /proc/cpuinfo (empty where there is none: not Linux, or unreadable)."""
    try:
        text = CPUINFO.read_text()
    except OSError:
        return {}
    fields: dict[str, str] = {}
    for line in text.splitlines():
        if not line.strip():
            if fields:
                break                   # the first processor's block is enough
            continue
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    return fields


def cpu_model(info: dict[str, str] | None = None) -> str:
    """The CPU's name ("AMD EPYC 7B13"), else what `platform` knows ("x86_64"), else "unknown"."""
    info = _cpuinfo() if info is None else info
    return info.get("model name") or info.get("Model") or platform.processor() or platform.machine() or "unknown"


def cpu_units(info: dict[str, str] | None = None) -> dict[str, bool]:
    """Whether the CPU has AVX-512, AVX512-BF16 and AMX: torch's checks (what its kernels will use), else the
    /proc/cpuinfo flags, else no."""
    info = _cpuinfo() if info is None else info
    flags = set(info.get("flags", "").split())
    try:
        import torch

        checks: dict[str, Callable[[], bool] | None] = {key: getattr(torch.cpu, name, None) for key, _, _, name in UNITS}
    except ImportError:
        checks = {}
    out = {}
    for key, _, flag, _ in UNITS:
        check = checks.get(key)
        out[key] = bool(check()) if check is not None else flag in flags
    return out


def _torch_version() -> str | None:
    try:
        import torch
    except ImportError:
        return None
    return str(torch.__version__)


def cuda_name(device: str | torch.device | None) -> str | None:
    """The GPU's name where `device` is a CUDA one torch can see (auto: where it would pick one), else None."""
    if device is None:
        return None
    try:
        import torch

        from workbench.device import pick_device

        dev = pick_device(device) if isinstance(device, str) else device
        return str(torch.cuda.get_device_name(dev)) if dev.type == "cuda" else None
    except Exception:                   # no torch, no CUDA, a device the run refuses itself: nothing to record
        return None


def machine_record(device: str | torch.device | None = None, precision: str | None = None) -> dict[str, Any]:
    """The record: CPU name, logical cores, AVX-512 / AVX512-BF16 / AMX (booleans), torch's version, the CUDA
    device's name where `device` is one (else None), and the precision the run resolved to (else None)."""
    info = _cpuinfo()
    return {"cpu": cpu_model(info), "logical_cores": os.cpu_count() or 1, **cpu_units(info),
            "torch": _torch_version(), "cuda_device": cuda_name(device), "precision": precision}


def machine_line(record: dict[str, Any] | None = None) -> str:
    """The record in one line: "AMD EPYC 7B13, 2 cores, AVX-512 no, AVX512-BF16 no, AMX no, torch 2.13.0+cpu,
    fp32" (the GPU's name, and the precision, where there are)."""
    r = machine_record() if record is None else record
    parts = [str(r.get("cpu")), f"{r.get('logical_cores')} cores",
             *(f"{name} {'yes' if r.get(key) else 'no'}" for key, name, _, _ in UNITS),
             f"torch {r.get('torch') or 'not installed'}"]
    return ", ".join(parts + [str(r[k]) for k in ("cuda_device", "precision") if r.get(k)])
