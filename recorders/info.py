"""`workbench info`: what a dataset holds, at a glance (counts, splits, resolution, size, schema)."""
from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from workbench.cameras import recorded_views
from workbench.recorders.hdf5 import (
    CHECKSUM_ATTR,
    IMAGE_KEY,
    PLANNED_ATTR,
    SPLITS,
    mask_names,
    open_dataset,
    read_header,
    require_structure,
)


def dataset_info(path: Path) -> dict:
    """The summary; a file missing a planned demo or with a damaged one is named in one line instead."""
    with open_dataset(path) as f:
        head = read_header(f)
        require_structure(f, path)
        data = f["data"]
        demos = list(data)
        by = Counter((data[d].attrs["task_name"], data[d].attrs["scene"]) for d in demos)
        env = json.loads(head["env_args"])
        first = data[demos[0]] if demos else None
        schema = {}
        if first is not None:
            first.visititems(lambda name, obj: schema.__setitem__(name, [list(obj.shape), str(obj.dtype)])
                             if hasattr(obj, "shape") else None)
        lengths = [int(data[d].attrs["num_samples"]) for d in demos]
        return {
            "file": str(path), "size_bytes": path.stat().st_size, "demos": len(demos),
            "transitions": int(data.attrs.get("total", sum(lengths))),
            "mean_length": (sum(lengths) / len(lengths)) if lengths else 0,
            "per_task_scene": {f"{t}/{s}": n for (t, s), n in sorted(by.items())},
            "splits": {k: len(mask_names(f, k)) for k in SPLITS},
            "masks": sorted(f["mask"]) if "mask" in f else [],
            "resolution": env["env_kwargs"]["resolution"], "record_hz": env["env_kwargs"]["record_hz"],
            "depth": env["env_kwargs"]["depth"], "cameras": list(recorded_views(env["env_kwargs"])[0]),
            "schema_version": int(head.get("schema_version", 0)),
            "shard": json.loads(head.get("shard", "null")),
            "job": json.loads(head["job"]),
            "demo_schema": schema,
            "image_compression": first[IMAGE_KEY].compression if first is not None else None,
            # as `verify` decides: a file with any digest (or its num_demos) is checked, every demo against its own
            "checksums": PLANNED_ATTR in data.attrs or any(CHECKSUM_ATTR in data[d].attrs for d in demos),
        }


def format_info(info: dict) -> str:
    lines = [f"{info['file']}: {info['demos']} demos, {info['transitions']} frames "
             f"(mean {info['mean_length']:.1f}/demo), {info['size_bytes'] / 2**20:.1f} MiB",
             f"  images {info['resolution'][0]}x{info['resolution'][1]} at {info['record_hz']:g} Hz from "
             f"{', '.join(info.get('cameras', ['agentview']))}, "
             f"depth {'yes' if info['depth'] else 'no'}, compression {info['image_compression']}, "
             f"schema v{info['schema_version']}" + (f", shard {info['shard'][0]}/{info['shard'][1]}" if info['shard'] else "")
             + (", per-demo checksums (`workbench verify`)" if info.get("checksums") else ", no checksums (made before them)"),
             "  demos per task/scene: " + ", ".join(f"{k} {v}" for k, v in info["per_task_scene"].items()),
             "  splits: " + ", ".join(f"{k} {v}" for k, v in info["splits"].items()),
             "  masks: " + " ".join(info["masks"]),
             "  per-demo datasets:"]
    lines += [f"    {k:24s} {tuple(shape)} {dtype}" for k, (shape, dtype) in sorted(info["demo_schema"].items())]
    return "\n".join(lines)
