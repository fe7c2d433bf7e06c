"""One home for each concept: the recipe's flags and TrainConfig's overrides come from Recipe's
declaration, backbones, variants and fusions from their registries, the paper's metrics from one module, and the
"can this folder take a file" probe from one helper (evaluate, heatmap and show ask it before they write)."""
from __future__ import annotations

import argparse
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from workbench.cli import build_parser
from workbench.errors import WorkbenchError


def _train_parser() -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["train"]


def test_every_recipe_field_is_a_train_flag_defaulting_to_the_profile_and_a_train_config_override():
    from workbench.train.config import TrainConfig
    from workbench.train.profiles import Recipe, recipe_overrides

    flags = {a.dest: a for a in _train_parser()._actions}
    names = [f.name for f in fields(Recipe)]
    assert all(flags[n].default is None for n in names)
    assert {f.name for f in fields(TrainConfig)} >= set(names)
    args = _train_parser().parse_args(["--dataset", "d", "--epochs", "3", "--no-bn-recalibrate", "--clutter", "0"])
    assert recipe_overrides(args) == {n: None for n in names} | {"epochs": 3, "bn_recalibrate": False, "clutter": 0.0}
    cfg = TrainConfig(dataset="d", out="o", profile="smoke", **recipe_overrides(args))
    assert (cfg.recipe().epochs, cfg.recipe().bn_recalibrate, cfg.recipe().clutter) == (3, False, 0.0)
    with pytest.raises(SystemExit):
        _train_parser().parse_args(["--dataset", "d", "--warmup", "-1"])


def test_the_aliases_of_the_loss_weights_still_parse():
    args = _train_parser().parse_args(["--dataset", "d", "--l1", "2", "--l2", "3", "--l-aux", "0.5"])
    assert (args.l1, args.l2, args.l_aux) == (2.0, 3.0, 0.5)


def test_the_cli_choices_are_the_registries_and_an_unknown_name_is_the_registrys_line():
    from workbench.models.backbones import BACKBONES
    from workbench.models.encoders import ENCODERS
    from workbench.models.fusion import FUSIONS
    from workbench.policies.bc.config import BC_VARIANTS
    from workbench.policies.msrnet.config import VARIANTS

    flags = {a.dest: a for a in _train_parser()._actions}
    assert list(flags["backbone"].choices) == list(BACKBONES) == ["inception_v3", "vgg16", "vgg16_bn", "darknet53"]
    assert list(flags["variant"].choices) == list(VARIANTS) + list(BC_VARIANTS) == [
        "msrnet", "msrnet-nossp", "task-specific", "bc", "bc-told"]
    assert list(flags["encoder"].choices) == list(ENCODERS) == ["resnet18", "conv4"]
    assert list(flags["fusion"].choices) == list(FUSIONS) == ["concat", "attention"]
    with pytest.raises(WorkbenchError, match=r"unknown backbone 'alexnet' \(choose from inception_v3, vgg16"):
        BACKBONES.get("alexnet")


def test_a_backbone_is_known_by_its_registration_alone():
    from workbench.models.backbones import get_backbone, stem_prefixes

    vgg, bn, inc = get_backbone("vgg16"), get_backbone("vgg16_bn"), get_backbone("inception_v3")
    assert (vgg.head_prefix, bn.head_prefix, inc.head_prefix) == ("classifier.6.", "fc.", "fc.")
    assert inc.aux and not vgg.aux and not bn.aux and not get_backbone("darknet53").aux
    assert stem_prefixes("vgg16")[-1] == "features.9." and stem_prefixes("vgg16_bn")[-1] == "features.13."
    assert vgg.imagenet_file == "vgg16-397923af.pth" and get_backbone("darknet53").imagenet_file is None


def test_validation_and_evaluation_score_the_same_predictions_alike():
    """The trainer's validation_metrics and evaluate's rows and aggregate count one scoring (workbench/metrics.py)."""
    import torch

    from workbench.analysis.eval.scoring import aggregate, scored_rows
    from workbench.arm import load_arm, tcp_positions
    from workbench.policies.goal.training import validation_metrics
    from workbench.tasks import PAPER_RADII_CM, PAPER_TASKS, TASKS
    from workbench.train.data import Sample
    from workbench.train.loss import LossConfig, denormalise

    rng = np.random.default_rng(0)
    arm = load_arm()
    joints = arm.normalize(torch.as_tensor(rng.uniform(arm.lower, arm.upper, size=(12, 6)))).numpy()
    q = denormalise(torch.from_numpy(joints).double()).numpy()          # what both read from a prediction
    tcp = tcp_positions(torch.as_tensor(q)).numpy()
    tasks = [PAPER_TASKS[i % 3] for i in range(12)]
    # targets near the predicted TCP for half the samples, so that both outcomes occur
    samples = [Sample(f"demo_{i}", t, "simple", tuple(tcp[i] + (rng.normal(0, 0.01, 3) if i % 2 else 1.0)),
                      float(tcp[i][2] - 0.05 if TASKS[t].tcp_above else tcp[i][2] + 0.05))
               for i, t in enumerate(tasks)]
    logits = rng.normal(size=(12, 3))
    true_task = np.array([PAPER_TASKS.index(t) for t in tasks])
    pred = {"joints": joints, "true_joints": joints, "logits": logits, "true_task": true_task}
    valid = validation_metrics(pred, samples, LossConfig())
    rows = scored_rows(samples, q, [PAPER_TASKS[i] for i in logits.argmax(axis=1)], list(PAPER_RADII_CM))
    agg = aggregate(rows, list(PAPER_RADII_CM))
    assert 0 < valid["pre_rate_4.5"] < 1
    assert valid["pre_rate_4.5"] == pytest.approx(agg["pre_rate"]["4.5"]["rate"], abs=1e-12)
    assert valid["pre_rate_2.25"] == pytest.approx(agg["pre_rate"]["2.25"]["rate"], abs=1e-12)
    assert valid["rea_rate"] == agg["rea_rate"]["rate"]
    assert validation_metrics(pred | {"logits": None}, samples, LossConfig())["rea_rate"] is None
    assert aggregate([r | {"pred_task": None} for r in rows], list(PAPER_RADII_CM))["rea_rate"] is None


def test_one_probe_tells_whether_a_folder_takes_a_file(tmp_path):
    from workbench.cli_args import image_path
    from workbench.paths import require_writable, write_refusal

    assert write_refusal(tmp_path) is None and not list(tmp_path.iterdir())     # the probe is removed at once
    refused = Path("/proc")                                                   # refuses a new file, even root's
    assert write_refusal(refused) is not None
    with pytest.raises(WorkbenchError, match="cannot write there"):
        require_writable(refused, refused / "x.json")
    # the argument's type checks the path's shape only; the probe runs where the image is written
    assert image_path(".png")(str(refused / "sheet.png")) == refused / "sheet.png"
