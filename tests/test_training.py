"""`workbench train`: a smoke run learns, checkpoints round-trip and resume exactly, bad input is refused."""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from tests.helpers import one_line_error, one_line_in_process, run_cli
from workbench.atomic import leftovers
from workbench.errors import WorkbenchError
from workbench.models.inception import Inception3
from workbench.policies.msrnet.config import ModelConfig
from workbench.policies.msrnet.model import MSRnet
from workbench.policies.msrnet.training import model_config
from workbench.train.checkpoint import FORMAT, load_checkpoint
from workbench.train.config import TrainConfig
from workbench.train.optim import make_optimizer
from workbench.train.profiles import get_profile
from workbench.train.trainer import train

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out


def smoke(dataset: Path, out: Path, **kw) -> dict:
    cfg = TrainConfig(dataset=str(dataset), out=str(out), profile="smoke", **kw)
    return train(cfg, progress=False)


def same_weights(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_smoke_training_lowers_its_loss(train_dataset, tmp_path):
    result = smoke(train_dataset, tmp_path / "run", epochs=8)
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
    conv = ck["model"]["feature_branch.Conv2d_1a_3x3.conv.weight"]
    assert conv.is_contiguous(memory_format=torch.channels_last) and not conv.is_contiguous()   # trained fast
    model = MSRnet(mcfg)                                     # the default layout loads it as it is
    model.load_state_dict(ck["model"], strict=True)
    assert same_weights(model.state_dict(), ck["model"])
    assert not leftovers(tmp_path / "run")


def test_resume_gives_the_same_weights_and_same_seed_same_weights(train_dataset, tmp_path):
    smoke(train_dataset, tmp_path / "straight", epochs=3)
    smoke(train_dataset, tmp_path / "again", epochs=3)
    smoke(train_dataset, tmp_path / "sliced", epochs=3, stop_after=2)
    assert load_checkpoint(tmp_path / "sliced" / "last.pt")["epoch"] == 2
    first = load_checkpoint(tmp_path / "sliced" / "last.pt")["record"]["elapsed_s"]
    rest = smoke(train_dataset, tmp_path / "sliced", epochs=3, resume=True)
    # the resumed call's clock starts where the first call's kept epochs ended: wall_s is the whole training's
    log = [json.loads(line)["elapsed_s"] for line in (tmp_path / "sliced" / "metrics.jsonl").read_text().splitlines()]
    assert log == sorted(log) and log[1] == first and log[2] > first
    assert rest["wall_s"] >= log[2] > first
    straight = load_checkpoint(tmp_path / "straight" / "last.pt")["model"]
    assert same_weights(straight, load_checkpoint(tmp_path / "again" / "last.pt")["model"])
    assert same_weights(straight, load_checkpoint(tmp_path / "sliced" / "last.pt")["model"])
    smoke(train_dataset, tmp_path / "other", epochs=3, seed=1)
    assert not same_weights(straight, load_checkpoint(tmp_path / "other" / "last.pt")["model"])


def test_recipe_round_trips_through_checkpoint_config_and_resume(train_dataset, tmp_path):
    kw = dict(epochs=3, optimizer="sgd", schedule="cosine", warmup=0.2, lr=0.003, momentum=0.8,
              weight_decay=1e-3, batch_size=4, backbone_lr_scale=0.5, init_std=0.02, bn_recalibrate=True,
              clutter=0.5, select="last")
    smoke(train_dataset, tmp_path / "run", stop_after=1, **kw)
    ck = load_checkpoint(tmp_path / "run" / "last.pt")
    recipe = ck["config"]["recipe"]
    for k, v in kw.items():
        assert recipe[k] == v, k
    assert ck["config"]["model"]["init_std"] == 0.02
    assert json.loads((tmp_path / "run" / "config.json").read_text())["recipe"] == recipe
    groups = ck["optimizer"]["param_groups"]
    assert [g["name"] for g in groups] == ["new_layers", "backbone"]
    assert groups[0]["momentum"] == 0.8 and groups[0]["weight_decay"] == 1e-3
    # the second group runs at half the new layers' rate at every step of the schedule
    assert groups[1]["lr"] == pytest.approx(0.5 * groups[0]["lr"])
    smoke(train_dataset, tmp_path / "run", resume=True, **kw)
    assert load_checkpoint(tmp_path / "run" / "last.pt")["epoch"] == 3
    assert load_checkpoint(tmp_path / "run" / "best.pt")["epoch"] == 3          # select="last": whatever validation says
    straight = smoke(train_dataset, tmp_path / "straight", **kw)
    assert straight["epochs"] == 3
    assert same_weights(load_checkpoint(tmp_path / "straight" / "last.pt")["model"],
                        load_checkpoint(tmp_path / "run" / "last.pt")["model"])
    # a resume that asks for another recipe or model is refused in one line
    for change in ({"lr": 0.004}, {"optimizer": "adamw"}, {"variant": "msrnet-nossp"}, {"clutter": 0.0},
                   {"select": "best"}):
        with pytest.raises(WorkbenchError, match="cannot resume"):
            smoke(train_dataset, tmp_path / "run", resume=True, **(kw | change))
    proc = run_cli("train", "--dataset", str(train_dataset), "--profile", "smoke", "--out", str(tmp_path / "run"),
                   "--resume", "--backbone", "vgg16", "--quiet")
    assert "cannot resume" in one_line_error(proc)


def test_profiles_paper_keeps_the_papers_recipe_and_cpu_the_one_that_learns(train_dataset):
    paper = get_profile("paper").recipe
    assert (paper.optimizer, paper.lr, paper.momentum, paper.batch_size, paper.init_std) == ("sgd", 0.01, 0.9, 10, 0.01)
    model = MSRnet(model_config(TrainConfig(dataset="", out="", profile="paper")))
    opt = make_optimizer(model, paper)
    assert type(opt) is torch.optim.SGD and all(g["lr"] == 0.01 and g["momentum"] == 0.9 for g in opt.param_groups)
    control = model.control[0].weight.detach()
    assert abs(float(control.std()) - 0.01) < 0.001            # N(0, 0.01) for the new layers
    cpu = get_profile("cpu").recipe
    assert (cpu.optimizer, cpu.schedule, cpu.batch_size) == ("adamw", "onecycle", 32)
    assert type(make_optimizer(MSRnet(model_config(TrainConfig(dataset="", out="", profile="cpu"))), cpu)) \
        is torch.optim.AdamW


def test_a_last_batch_of_one_sample_trains(train_dataset, tmp_path):
    # 9 training demos at batch 4: 4 + 4 + 1; the single one is dropped, BatchNorm never sees a batch of 1
    r = smoke(train_dataset, tmp_path / "run", epochs=1, batch_size=4)
    assert r["train_demos"] == 9 and (tmp_path / "run" / "best.pt").exists()


def test_a_run_that_turns_non_finite_stops_and_keeps_the_last_good_checkpoint(train_dataset, tmp_path, monkeypatch):
    import workbench.policies.goal.training as goal
    import workbench.train.trainer as trainer

    calls = {"n": 0}
    real = goal.combined_loss

    def poisoned(*a, **kw):
        calls["n"] += 1
        terms = real(*a, **kw)
        if calls["n"] > 1:                                   # epoch 1 (one batch) is good, then NaN
            terms["total"] = terms["total"] * float("nan")
        return terms

    monkeypatch.setattr(goal, "combined_loss", poisoned)
    with pytest.raises(WorkbenchError, match="non-finite.*epoch 2.*keeps epoch 1"):
        smoke(train_dataset, tmp_path / "run", epochs=3)
    ck = load_checkpoint(tmp_path / "run" / "last.pt")
    assert ck["epoch"] == 1 and trainer.weights_finite_state(ck["model"])


def test_task_specific_and_fine_tuning(train_dataset, tmp_path):
    r = smoke(train_dataset, tmp_path / "ts", epochs=1, variant="task-specific", task="pour", scenes="simple")
    assert r["train_demos"] == 2 and r["best"]["rea_rate"] is None
    smoke(train_dataset, tmp_path / "simple", epochs=1, scenes="simple")
    r = smoke(train_dataset, tmp_path / "ft", epochs=1, scenes="complex",
              init_from=str(tmp_path / "simple" / "best.pt"))
    assert r["train_demos"] == 3
    assert r["recipe"]["select"] == "last" and load_checkpoint(tmp_path / "simple" / "best.pt")["config"]["recipe"][
        "select"] == "best"                                     # a fine-tune keeps its last epoch unless told
    r = smoke(train_dataset, tmp_path / "ft-best", epochs=1, scenes="complex", select="best",
              init_from=str(tmp_path / "simple" / "best.pt"))
    assert r["recipe"]["select"] == "best"




def test_bad_inputs(train_dataset, tmp_path, capsys):
    base = ["train", "--dataset", str(train_dataset), "--profile", "smoke", "--epochs", "1", "--quiet"]
    out = ["--out", str(tmp_path / "x")]
    assert "unknown variant" in one_line_in_process(capsys, *base, *out, "--variant", "resnet")
    assert "unknown backbone" in one_line_in_process(capsys, *base, *out, "--backbone", "alexnet")
    assert "--task" in one_line_in_process(capsys, *base, *out, "--variant", "task-specific")
    assert "gpu9000" in one_line_in_process(capsys, *base, *out, "--profile", "gpu9000")
    assert "adam9" in one_line_in_process(capsys, *base, *out, "--optimizer", "adam9")
    assert "linear9" in one_line_in_process(capsys, *base, *out, "--schedule", "linear9")
    for flag, value in (("--lr", "nan"), ("--lr", "inf"), ("--warmup", "-0.1"), ("--init-std", "nan"),
                        ("--l2", "nan"), ("--batch-size", "0")):
        assert flag in one_line_in_process(capsys, *base, *out, flag, value)
    assert "warmup" in one_line_in_process(capsys, *base, *out, "--warmup", "1.5")
    assert "batch-size" in one_line_in_process(capsys, *base, *out, "--batch-size", "1")
    assert "demos-per-task" in one_line_in_process(capsys, *base, *out, "--demos-per-task", "50")
    assert "no such file" in one_line_in_process(capsys, "train", "--dataset", str(tmp_path / "none.hdf5"), *out)

    nokeys = tmp_path / "nokeys.hdf5"
    with h5py.File(nokeys, "w") as f:
        f.create_group("data/demo_0").attrs["task_name"] = "pour"
        f["data"].attrs["env_args"] = "{}"
        for k in ("train", "valid"):
            f.create_dataset(f"mask/{k}", data=np.array([b"demo_0"]))
    assert "lacks" in one_line_in_process(capsys, "train", "--dataset", str(nokeys), "--profile", "smoke", *out)

    renamed = tmp_path / "renamed.pth"
    torch.save({k.replace("Mixed_5b", "Mixed_5x"): v for k, v in Inception3().state_dict().items()}, renamed)
    assert "do not fit" in one_line_in_process(capsys, *base, *out, "--pretrained", str(renamed))

    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"PK\x03\x04 truncated")
    assert "corrupt" in one_line_in_process(capsys, *base, *out, "--init-from", str(corrupt))
    pickled = tmp_path / "pickled.pt"
    torch.save({"format": "workbench-checkpoint", "thing": Path("/")}, pickled)   # an object: refused
    assert "corrupt or not" in one_line_in_process(capsys, *base, *out, "--init-from", str(pickled))


def test_a_run_from_before_a_recipe_field_existed_resumes_with_its_default(train_dataset, tmp_path):
    """A last.pt whose recipe lacks a field added since (here `select`) ran with that field's default."""
    smoke(train_dataset, tmp_path / "run", epochs=2, stop_after=1)
    path = tmp_path / "run" / "last.pt"
    ck = torch.load(path, weights_only=True)
    del ck["config"]["recipe"]["select"]
    torch.save(ck, path)
    assert smoke(train_dataset, tmp_path / "run", epochs=2, resume=True)["epochs"] == 2
    assert load_checkpoint(path)["epoch"] == 2
    ck = torch.load(path, weights_only=True)
    del ck["config"]["recipe"]["select"]
    torch.save(ck, path)
    with pytest.raises(WorkbenchError, match="select"):                      # but not as another value
        smoke(train_dataset, tmp_path / "run", epochs=2, resume=True, select="last")


def test_ema_weights_are_what_the_checkpoint_predicts_with_and_resume_keeps_the_average(train_dataset, tmp_path):
    from workbench.policies.goal.predict import predict
    from workbench.train.ema import ema_decay
    from workbench.train.trainer import build

    smoke(train_dataset, tmp_path / "straight", epochs=3, ema=0.9)
    smoke(train_dataset, tmp_path / "sliced", epochs=3, ema=0.9, stop_after=1)
    smoke(train_dataset, tmp_path / "sliced", epochs=3, ema=0.9, resume=True)
    straight, sliced = (load_checkpoint(tmp_path / r / "last.pt") for r in ("straight", "sliced"))
    assert same_weights(straight["model"], sliced["model"])              # the average, across the resume
    assert same_weights(straight["live_model"], sliced["live_model"])
    assert straight["ema"]["steps"] == sliced["ema"]["steps"] >= 3       # one update a step, counted across it
    assert not same_weights(straight["model"], straight["live_model"])   # the average is not the last step's weights
    # the average never touches the training: the live weights are a run's without it, so one run with --ema pairs
    # the average against the profile without it (docs/results.md, "The moving average at the cpu profile")
    smoke(train_dataset, tmp_path / "plain", epochs=3)
    assert same_weights(load_checkpoint(tmp_path / "plain" / "last.pt")["model"], straight["live_model"])
    # best.pt's `model` (what evaluate loads) is the average: its validation predictions are the recorded metrics
    best = load_checkpoint(tmp_path / "straight" / "best.pt")
    s = build(TrainConfig(dataset=str(train_dataset), out=str(tmp_path / "probe"), profile="smoke", ema=0.9))
    s.model.load_state_dict(best["model"])
    pred = predict(s.model, s.valid_dl, s.device)
    from workbench.policies.goal.training import validation_metrics
    assert validation_metrics(pred, s.valid_s, s.cfg.loss)["prediction_loss"] == pytest.approx(
        best["metrics"]["prediction_loss"], rel=1e-5)
    s.model.load_state_dict(best["live_model"])
    live = validation_metrics(predict(s.model, s.valid_dl, s.device), s.valid_s, s.cfg.loss)["prediction_loss"]
    assert live != pytest.approx(best["metrics"]["prediction_loss"], rel=1e-5)
    # the warm-up: the first steps follow the young model, later ones keep the recipe's decay
    assert ema_decay(0.9, 1) == pytest.approx(2 / 11) and ema_decay(0.9, 1000) == 0.9
    with pytest.raises(WorkbenchError, match="--ema"):
        smoke(train_dataset, tmp_path / "bad", ema=1.0)
