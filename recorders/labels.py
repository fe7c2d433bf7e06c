"""A demo's labels (the attributes scoring and training read: `ep_meta` with its target and height rule, `task_name`,
`task`, `scene`, `seed`, `slot`) under a digest of their own, and checked against each other where a fact is stored
twice. The data's checksum covers the arrays only; without this a script could write a model's predictions into
`target_xyz` or relabel a pour as a stir and `verify` would still say OK.

The digest is read from attributes alone (no data inflated), so every reader checks it, not only `verify`: `train`,
`evaluate`, `info` and `rollout --dataset` refuse a relabelled demo naming it and the field. Files written before it
carry no label digest: they are accepted, and `verify` says that their labels are not covered."""
from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from workbench.recorders.meta import LABELS_ATTR, _plain, labels_digest

TWICE = (("task_name", "task"), ("scene", "scene"), ("seed", "seed"))    # attribute, ep_meta key: the same fact


def label_problem(attrs: Mapping[str, Any]) -> str | None:
    """What is wrong with one demo's labels, naming the field; None when they agree with their digest and each
    other (a demo from before label digests: with each other only)."""
    if "ep_meta" not in attrs:
        return "lacks ep_meta"
    raw = _plain(attrs.get("ep_meta"))
    if not isinstance(raw, str):
        return f"ep_meta is not JSON text (a {type(raw).__name__})"
    try:
        meta = json.loads(raw)
    except json.JSONDecodeError:
        return "ep_meta is not valid JSON"
    if not isinstance(meta, dict):
        return "ep_meta is not a JSON object"
    for attr, key in TWICE:
        if attr in attrs and key in meta and _plain(attrs[attr]) != meta[key]:
            return f"{attr} {_plain(attrs[attr])!r} disagrees with its ep_meta {key} {meta[key]!r} (relabelled)"
    want = _plain(attrs.get(LABELS_ATTR))
    if want is not None and want != labels_digest(attrs):
        return "its labels (ep_meta, task_name, scene, seed, ...) fail their checksum: edited after collection"
    return None


def place_problem(attrs: Mapping[str, Any], place: tuple[str, str, int]) -> str | None:
    """A demo's task, scene and slot must be those the job's plan gives its index (DatasetMeta.planned_slots): a
    relabel that rewrote every field and its digest still sits in another task's place."""
    for attr, want in zip(("task_name", "scene", "slot"), place):
        if attr in attrs and (got := _plain(attrs[attr])) != want:
            return f"{attr} {got!r} where the job's plan puts {want!r} (relabelled)"
    return None
