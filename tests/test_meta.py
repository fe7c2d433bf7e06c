"""DatasetMeta: one reading of a dataset's header (settings, job, plan, seed), one sort key for demo names, and the
fingerprint in both forms, so that a checkpoint made before the fingerprint covered the demos' digests resumes."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import h5py
import pytest
import torch

from workbench.collect import CollectConfig, config_from_header, header, plan_slots, split_masks
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import stored_digest
from workbench.recorders.meta import DatasetMeta, dataset_fingerprint, demo_order, read_header
from workbench.recorders.reading import mask_names
from workbench.scenes.catalogue import load_catalogue
from workbench.train.checkpoint import load_checkpoint
from workbench.train.config import TrainConfig
from workbench.train.trainer import train

CFG = CollectConfig(tasks=("pour", "stir"), counts=(("simple", 4), ("complex", 3)), seed=9, resolution=(64, 48),
                    record_hz=5.0, depth=True, cameras=("agentview", "sideview"))


def old_fingerprint(path: Path) -> str:
    """The fingerprint exactly as the trainer computed it before it covered the demos' digests."""
    with h5py.File(path, "r") as f:
        h = hashlib.sha256(json.dumps(read_header(f), sort_keys=True, default=str).encode())
        if "mask" in f:
            for k in sorted(f["mask"]):
                h.update(k.encode() + b"".join(f["mask"][k][()]))
    return h.hexdigest()[:16]


def test_a_header_answers_every_question_about_its_collection():
    meta = DatasetMeta(header(CFG, load_catalogue(), (1, 3)))
    assert meta.cameras == ("agentview", "sideview") and meta.depth is True
    assert meta.resolution == [64, 48] and meta.record_hz == 5.0 and meta.seed == 9
    assert meta.shard == [1, 3] and meta.job["tasks"] == ["pour", "stir"] and meta.schema_version == 1
    assert meta.workbench_version
    assert meta.planned == [f"demo_{i}" for i in range(14) if i % 3 == 1]
    assert config_from_header(meta.head) == CFG


def test_a_header_that_no_collect_wrote_reads_as_the_defaults():
    bare = DatasetMeta({"env_args": "{}"})
    assert bare.planned is None and bare.seed is None and bare.resolution is None
    assert bare.cameras == ("agentview",) and bare.depth is False and bare.env_kwargs == {}
    garbled = DatasetMeta({"env_args": "not json", "job": "[]"})
    assert garbled.cameras == ("agentview",) and garbled.seed is None     # readers take the defaults
    with pytest.raises(ValueError):
        garbled.env_kwargs                                              # verify calls it damaged
    with pytest.raises(WorkbenchError, match="records no depth"):
        bare.check_views("x.hdf5", ("agentview",), True)


def test_one_sort_key_for_demo_names():
    assert sorted(["demo_10", "mask", "demo_2", "demo_1"], key=demo_order) == ["demo_1", "demo_2", "demo_10", "mask"]
    masks = split_masks(CFG, plan_slots(CFG))
    assert all(names == sorted(names, key=demo_order) for names in masks.values())
    assert masks["pour"][-1] == "demo_6" and masks["stir"][:2] == ["demo_7", "demo_8"]


def test_the_fingerprint_in_both_forms(train_dataset):
    meta = DatasetMeta.read(train_dataset, fingerprints=True)
    assert meta.fingerprint == dataset_fingerprint(train_dataset) and len(meta.fingerprint) == 16
    assert meta.previous_fingerprint == old_fingerprint(train_dataset) != meta.fingerprint
    assert meta.fingerprint_matches(meta.fingerprint) and meta.fingerprint_matches(old_fingerprint(train_dataset))
    assert not meta.fingerprint_matches("0" * 16) and not meta.fingerprint_matches(None)
    with pytest.raises(ValueError, match="fingerprints"):
        DatasetMeta.read(train_dataset).fingerprint_matches(meta.fingerprint)


def relabel(path: Path) -> None:
    """Move one training demo's goal (its label) and store the digest that matches it: the file still verifies."""
    with h5py.File(path, "a") as f:
        g = f["data"][mask_names(f, "train")[0]]
        g["goal_joints"][0] = g["goal_joints"][0] + 0.01
        g.attrs["sha256"] = stored_digest(g)


@pytest.mark.slow
def test_a_checkpoint_with_the_old_fingerprint_resumes_and_relabelled_data_are_refused(train_dataset, tmp_path):
    data = tmp_path / "train.hdf5"
    data.write_bytes(train_dataset.read_bytes())
    run, last = tmp_path / "run", tmp_path / "run" / "last.pt"
    cfg = dict(dataset=str(data), out=str(run), profile="smoke", epochs=3, stop_after=1)
    train(TrainConfig(**cfg), progress=False)
    ck = torch.load(last, weights_only=True)
    ck["dataset"]["fingerprint"] = old_fingerprint(data)           # as a run made before the change recorded it
    torch.save(ck, last)
    train(TrainConfig(**cfg, resume=True), progress=False)
    ck = load_checkpoint(last)
    assert ck["epoch"] == 2 and ck["dataset"]["fingerprint"] == dataset_fingerprint(data)   # now the current form
    before, old_form = last.read_bytes(), old_fingerprint(data)
    relabel(data)
    assert old_fingerprint(data) == old_form                         # the old form cannot tell; the recorded one can
    with pytest.raises(WorkbenchError, match="other data; cannot resume"):
        train(TrainConfig(**cfg, resume=True), progress=False)
    assert last.read_bytes() == before
