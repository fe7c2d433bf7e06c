"""`workbench info`: what a dataset holds, at a glance (counts, splits, resolution, size, schema)."""
from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from workbench.cameras import DEFAULT_CAMERAS
from workbench.recorders.hdf5 import IMAGE_KEY, SPLITS, require_structure
from workbench.recorders.meta import CHECKSUM_ATTR, PLANNED_ATTR, DatasetMeta
from workbench.recorders.reading import mask_names, open_dataset


def dataset_info(path: Path) -> dict:
    """The summary; a file missing a planned demo or with a damaged one is named in one line instead."""
    with open_dataset(path) as f:
        meta = DatasetMeta.of(f)
        require_structure(f, path)
        data = f["data"]
        demos = list(data)
        by = Counter((data[d].attrs["task_name"], data[d].attrs["scene"]) for d in demos)
        env = meta.env_kwargs
        first = data[demos[0]] if demos else None
        schema: dict[str, list] = {}
        if first is not None:
            first.visititems(lambda name, obj: schema.__setitem__(name, [list(obj.shape), str(obj.dtype)])
                             if hasattr(obj, "shape") else None)
        lengths = [int(data[d].attrs["num_samples"]) for d in demos]
        outcomes = expert_outcomes(data, demos)
        return {
            "file": str(path), "size_bytes": path.stat().st_size, "demos": len(demos),
            "transitions": int(data.attrs.get("total", sum(lengths))),
            "mean_length": (sum(lengths) / len(lengths)) if lengths else 0,
            "per_task_scene": {f"{t}/{s}": n for (t, s), n in sorted(by.items())},
            "expert_outcomes": outcomes,
            "splits": {k: len(mask_names(f, k)) for k in SPLITS},
            "masks": sorted(f["mask"]) if "mask" in f else [],
            "resolution": env["resolution"], "record_hz": meta.record_hz, "renderer": meta.renderer,
            "gl_renderer": env.get("gl_renderer"),
            "depth": env["depth"], "cameras": list(meta.cameras),
            "schema_version": meta.schema_version, "shard": meta.shard, "job": meta.job,
            "demo_schema": schema,
            "image_compression": first[IMAGE_KEY].compression if first is not None else None,
            # as `verify` decides: a file with any digest (or its num_demos) is checked, every demo against its own
            "checksums": PLANNED_ATTR in data.attrs or any(CHECKSUM_ATTR in data[d].attrs for d in demos),
        }


def expert_outcomes(data, demos: list[str]) -> dict[str, dict]:
    """Per task/scene: how many demos the expert physically completed, of those judged (ep_meta["outcome"]).

    Demos from before outcomes were recorded, and pours collected with --water none, are not judged."""
    out: dict[str, dict] = {}
    for d in demos:
        a = data[d].attrs
        outcome = json.loads(a["ep_meta"]).get("outcome") if "ep_meta" in a else None
        key = f"{_text(a['task_name'])}/{_text(a['scene'])}"
        row = out.setdefault(key, {"success": 0, "judged": 0, "demos": 0})
        row["demos"] += 1
        if outcome and outcome.get("success") is not None:
            row["judged"] += 1
            row["success"] += int(bool(outcome["success"]))
    return dict(sorted(out.items()))


def _text(v) -> str:
    return v.decode() if isinstance(v, bytes) else str(v)


def format_outcomes(outcomes: dict[str, dict]) -> str:
    judged = {k: v for k, v in outcomes.items() if v["judged"]}
    if not judged:
        return "  expert physical success: not recorded (collected before outcomes, or --water none for every pour)"
    return "  expert physical success: " + ", ".join(
        f"{k} {v['success']}/{v['judged']} ({100 * v['success'] / v['judged']:.1f}%)" for k, v in judged.items())


def format_looks(job: dict) -> str:
    """What the collection draws per demo (collect --perturb / --randomise), or that it is clean."""
    from workbench.perturb import describe

    said = [f"{what} {describe(job[key])}"
            for key, what in (("perturb", "perturbed (held-out ranges):"), ("randomise", "randomised (training ranges):"))
            if job.get(key)]
    return "  looks: " + ("; ".join(said) + " (each demo's draw in its ep_meta['perturb'])" if said
                          else "clean (the catalogue's light, colours and cameras)")


def format_info(info: dict) -> str:
    lines = [f"{info['file']}: {info['demos']} demos, {info['transitions']} frames "
             f"(mean {info['mean_length']:.1f}/demo), {info['size_bytes'] / 2**20:.1f} MiB",
             f"  images {info['resolution'][0]}x{info['resolution'][1]} at {info['record_hz']:g} Hz from "
             f"{', '.join(info.get('cameras', DEFAULT_CAMERAS))} drawn by {info.get('renderer', 'tiny')}"
             + (f" ({info['gl_renderer']})" if info.get("gl_renderer") else "") + ", "
             f"depth {'yes' if info['depth'] else 'no'}, compression {info['image_compression']}, "
             f"schema v{info['schema_version']}" + (f", shard {info['shard'][0]}/{info['shard'][1]}" if info['shard'] else "")
             + (", per-demo checksums (`workbench verify`)" if info.get("checksums") else ", no checksums (made before them)"),
             "  demos per task/scene: " + ", ".join(f"{k} {v}" for k, v in info["per_task_scene"].items()),
             format_outcomes(info.get("expert_outcomes", {})),
             format_looks(info.get("job") or {}),
             "  splits: " + ", ".join(f"{k} {v}" for k, v in info["splits"].items()),
             "  masks: " + " ".join(info["masks"]),
             "  per-demo datasets:"]
    lines += [f"    {k:24s} {tuple(shape)} {dtype}" for k, (shape, dtype) in sorted(info["demo_schema"].items())]
    return "\n".join(lines)
