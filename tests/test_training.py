"""`workbench train`: a smoke run learns, checkpoints round-trip and resume exactly, bad input is refused."""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import torch

from tests.conftest import one_line_error, run_cli
from workbench.models.inception import Inception3
from workbench.models.msrnet import MSRnet, ModelConfig
from workbench.train.checkpoint import FORMAT, load_checkpoint
from workbench.train.trainer import TrainConfig, train


def smoke(dataset: Path, out: Path, **kw) -> dict:
    cfg = TrainConfig(dataset=str(dataset), out=str(out), profile="smoke", **kw)
    return train(cfg, progress=False)


def same_weights(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_smoke_training_lowers_its_loss(train_dataset, tmp_path):
    result = smoke(train_dataset, tmp_path / "run", epochs=8, lr=0.05)
    lines = [json.loads(x) for x in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    assert len(lines) == 8
    first, last = lines[0]["train"], lines[-1]["train"]
    assert last["total"] < 0.8 * first["total"]
    assert last["prediction"] < first["prediction"]
    assert {"pre_rate_4.5", "pre_rate_2.25", "rea_rate", "n"} <= set(lines[-1]["valid"])
    assert result["valid_demos"] == lines[-1]["valid"]["n"] == 6


def test_checkpoint_round_trip(train_dataset, tmp_path):
    smoke(train_dataset, tmp_path / "run", epochs=1)
    ck = torch.load(tmp_path / "run" / "best.pt", weights_only=True)
    assert ck["format"] == FORMAT and ck["version"] == 1
    assert {"model", "config", "dataset", "epoch", "metrics", "optimizer"} <= set(ck)
    assert ck["dataset"]["path"] == str(train_dataset) and len(ck["dataset"]["fingerprint"]) == 16
    mcfg = ModelConfig.from_dict(ck["config"]["model"])
    assert mcfg.joints[0] == "shoulder_pan" and mcfg.tasks == ("pour", "take_spoon", "stir")
    model = MSRnet(mcfg)
    model.load_state_dict(ck["model"], strict=True)
    assert same_weights(model.state_dict(), ck["model"])
    assert not (tmp_path / "run" / "best.pt.tmp").exists()


def test_resume_gives_the_same_weights_and_same_seed_same_weights(train_dataset, tmp_path):
    smoke(train_dataset, tmp_path / "straight", epochs=3)
    smoke(train_dataset, tmp_path / "again", epochs=3)
    smoke(train_dataset, tmp_path / "sliced", epochs=3, stop_after=2)
    assert load_checkpoint(tmp_path / "sliced" / "last.pt")["epoch"] == 2
    smoke(train_dataset, tmp_path / "sliced", epochs=3, resume=True)
    straight = load_checkpoint(tmp_path / "straight" / "last.pt")["model"]
    assert same_weights(straight, load_checkpoint(tmp_path / "again" / "last.pt")["model"])
    assert same_weights(straight, load_checkpoint(tmp_path / "sliced" / "last.pt")["model"])
    smoke(train_dataset, tmp_path / "other", epochs=3, seed=1)
    assert not same_weights(straight, load_checkpoint(tmp_path / "other" / "last.pt")["model"])


def test_task_specific_and_fine_tuning(train_dataset, tmp_path):
    r = smoke(train_dataset, tmp_path / "ts", epochs=1, variant="task-specific", task="pour", scenes="simple")
    assert r["train_demos"] == 2 and r["best"]["rea_rate"] is None
    smoke(train_dataset, tmp_path / "simple", epochs=1, scenes="simple")
    r = smoke(train_dataset, tmp_path / "ft", epochs=1, scenes="complex",
              init_from=str(tmp_path / "simple" / "best.pt"))
    assert r["train_demos"] == 3




def test_bad_inputs(train_dataset, tmp_path):
    base = ["train", "--dataset", str(train_dataset), "--profile", "smoke", "--epochs", "1", "--quiet"]
    out = ["--out", str(tmp_path / "x")]
    assert "unknown variant" in one_line_error(run_cli(*base, *out, "--variant", "resnet"))
    assert "unknown backbone" in one_line_error(run_cli(*base, *out, "--backbone", "alexnet"))
    assert "--task" in one_line_error(run_cli(*base, *out, "--variant", "task-specific"))
    assert "unknown profile" in one_line_error(run_cli(*base, *out, "--profile", "gpu9000"))
    assert "no such file" in one_line_error(run_cli("train", "--dataset", str(tmp_path / "none.hdf5"), *out))

    nokeys = tmp_path / "nokeys.hdf5"
    with h5py.File(nokeys, "w") as f:
        f.create_group("data/demo_0").attrs["task_name"] = "pour"
        f["data"].attrs["env_args"] = "{}"
        for k in ("train", "valid"):
            f.create_dataset(f"mask/{k}", data=np.array([b"demo_0"]))
    assert "lacks" in one_line_error(run_cli("train", "--dataset", str(nokeys), "--profile", "smoke", *out))

    renamed = tmp_path / "renamed.pth"
    torch.save({k.replace("Mixed_5b", "Mixed_5x"): v for k, v in Inception3().state_dict().items()}, renamed)
    assert "do not fit" in one_line_error(run_cli(*base, *out, "--pretrained", str(renamed)))

    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"PK\x03\x04 truncated")
    assert "corrupt" in one_line_error(run_cli(*base, *out, "--init-from", str(corrupt)))
    pickled = tmp_path / "pickled.pt"
    torch.save({"format": "workbench-checkpoint", "thing": Path("/")}, pickled)   # an object: refused
    assert "corrupt or not" in one_line_error(run_cli(*base, *out, "--init-from", str(pickled)))
