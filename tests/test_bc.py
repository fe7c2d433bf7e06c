"""Behaviour cloning: the policy's shapes, its frames and chunks as recorded, a training step that lowers the loss,
the `train --variant bc` loop (deterministic, resumable), a rollout that writes eval_info.json, and BC and MSRnet
checkpoints never taken for each other."""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
from conftest import run_cli
from helpers import one_line_in_process

from workbench.arm import load_arm
from workbench.errors import WorkbenchError
from workbench.policies.bc.config import BCConfig
from workbench.policies.bc.data import BCFrames, chunk_targets
from workbench.policies.bc.model import BCNet
from workbench.policies.bc.rollout import temporal_ensemble
from workbench.policies.bc.training import chunk_l1
from workbench.tasks import PAPER_TASKS
from workbench.train.data import select_demos
from workbench.train.precision import autocast, native_bf16

REFERENCE = Path(__file__).parent / "reference"
SMOKE = ["--profile", "smoke", "--encoder", "conv4", "--scenes", "simple", "--quiet"]


@pytest.fixture(scope="module")
def demos(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bc") / "d.hdf5"
    run_cli("collect", "--simple", "3", "--complex", "0", "--seed", "5", "--workers", "2", "--out", str(out),
            "--resolution", "64x48", "--quiet", check=True)
    return out


@pytest.fixture(scope="module")
def trained(demos: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("bcrun") / "bc"
    run_cli("train", "--dataset", str(demos), "--variant", "bc", *SMOKE, "--epochs", "2", "--out", str(out), check=True)
    return out


def config(variant: str = "bc", encoder: str = "conv4") -> BCConfig:
    arm = load_arm()
    return BCConfig(variant=variant, encoder=encoder, width=0.125, input_size=(96, 80), joints=arm.names,
                    joint_low=tuple(arm.lower.tolist()), joint_high=tuple(arm.upper.tolist()), chunk=5)


def test_chunk_targets_start_at_the_next_action_and_hold_the_last():
    a = np.arange(4, dtype=np.float32)[:, None].repeat(6, axis=1)          # action t = t
    c = chunk_targets(a, 3)
    assert c.shape == (4, 3, 6)
    assert c[0, :, 0].tolist() == [1, 2, 3] and c[2, :, 0].tolist() == [3, 3, 3] and c[3, :, 0].tolist() == [3, 3, 3]


@pytest.mark.parametrize("encoder", ["conv4", "resnet18"])
def test_the_policy_maps_a_frame_and_joints_to_a_chunk(encoder: str):
    torch.manual_seed(0)
    x, pos = torch.randn(2, 3, 80, 96), torch.zeros(2, 6)
    out = BCNet(config("bc", encoder))(x, pos)
    assert out.shape == (2, 5, 6) and torch.isfinite(out).all()
    told = BCNet(config("bc-told", encoder))
    a, b = told(x, pos, torch.tensor([0, 0])), told(x, pos, torch.tensor([2, 2]))
    assert a.shape == (2, 5, 6) and not torch.allclose(a, b)               # the one-hot task changes the actions
    with pytest.raises(WorkbenchError, match="needs the task"):
        told(x, pos)


def test_a_narrow_resnet_never_runs_torchs_crashing_downsample():
    """torch 2.13's CPU backward of a channels-last 1x1 stride-2 convolution with under 16 input channels and an odd
    batch corrupts the heap (models/resnet.py); a narrow ResNet keeps 16, so an odd last batch trains."""
    from workbench.device import fast_layout

    net = fast_layout(BCNet(config("bc", "resnet18")))
    convs = [m for m in net.modules() if isinstance(m, torch.nn.Conv2d) and m.kernel_size == (1, 1) and m.stride == (2, 2)]
    assert convs and min(c.in_channels for c in convs) >= 16
    net(torch.randn(3, 3, 80, 96), torch.zeros(3, 6)).abs().mean().backward()


def test_resnet18_keeps_torchvisions_names():
    names = set(BCNet(config("bc", "resnet18")).encoder.state_dict())
    assert {"conv1.weight", "bn1.running_mean", "layer1.0.conv1.weight", "layer2.0.downsample.0.weight",
            "layer2.0.downsample.1.weight", "layer4.1.bn2.weight"} <= names
    assert not any(n.startswith("fc.") for n in names)


def test_a_frame_pairs_with_the_next_action_and_its_own_joint_angles(demos: Path):
    samples = select_demos(demos, "all", "simple")
    ds = BCFrames(demos, samples, PAPER_TASKS, (64, 48), chunk=4)
    arm = load_arm()
    with h5py.File(demos) as f:
        g = f["data"][samples[0].demo]
        actions, q = g["actions"][()], g["obs/joint_pos"][()]
    assert len(ds) == sum(len(ds.demo(d)[1]) for d in range(len(samples)))
    _, pos, task, chunk = ds[1]
    assert np.allclose(chunk.numpy()[0], actions[2]) and np.allclose(chunk.numpy()[3], actions[5])
    assert np.allclose(pos.numpy(), arm.normalize(q[1].astype(np.float64)), atol=1e-6)
    assert PAPER_TASKS[task] == samples[0].task


@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_a_training_step_lowers_the_loss(demos: Path, precision: str):
    if precision == "bf16" and not native_bf16(torch.device("cpu")):
        pytest.skip("this CPU has no AVX-512-BF16 or AMX: bf16 would be emulated (it runs where they exist)")
    samples = select_demos(demos, "all", "simple")
    ds = BCFrames(demos, samples, PAPER_TASKS, (96, 80), chunk=5)
    batch = [ds[i] for i in range(0, len(ds), max(1, len(ds) // 16))][:16]
    x, pos, task, target = (torch.stack([torch.as_tensor(b[k]) for b in batch]) for k in range(4))
    torch.manual_seed(0)
    net = BCNet(config("bc-told"))
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3)
    losses = []
    for _ in range(8):
        with autocast(precision, torch.device("cpu")):
            loss = chunk_l1(net(x, pos, task), target)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < 0.8 * losses[0], losses
    assert all(p.dtype == torch.float32 for p in net.parameters())          # fp32 master weights


def test_train_bc_writes_a_workbench_checkpoint(trained: Path):
    ck = torch.load(trained / "best.pt", weights_only=True)
    assert ck["format"] == "workbench-checkpoint" and ck["config"]["model"]["policy"] == "bc"
    assert ck["config"]["model"]["variant"] == "bc" and ck["config"]["recipe"]["epochs"] == 2
    lines = [json.loads(x) for x in (trained / "metrics.jsonl").read_text().splitlines()]
    assert [x["epoch"] for x in lines] == [1, 2]
    assert lines[-1]["train"]["chunk_l1"] < lines[0]["train"]["chunk_l1"]
    assert {"action_l1", "next_action_l1", "frames"} <= set(lines[0]["valid"])
    assert len(ck["seen"]["digests"]) > 0                                  # evaluation can tell seen demos


def test_a_run_cut_and_resumed_is_the_run_made_at_once(demos: Path, trained: Path, tmp_path: Path):
    """The same seed, in two sittings (--stop-after, --resume), gives the same weights bit for bit: deterministic,
    and the resume restores the optimiser, the schedule, the shuffle and the clutter."""
    parts = tmp_path / "parts"
    run_cli("train", "--dataset", str(demos), "--variant", "bc", *SMOKE, "--epochs", "2", "--stop-after", "1",
            "--out", str(parts), check=True)
    assert len((parts / "metrics.jsonl").read_text().splitlines()) == 1
    run_cli("train", "--dataset", str(demos), "--variant", "bc", *SMOKE, "--epochs", "2", "--resume",
            "--out", str(parts), check=True)
    ref = torch.load(trained / "last.pt", weights_only=True)["model"]
    got = torch.load(parts / "last.pt", weights_only=True)["model"]
    assert all(torch.equal(ref[k], got[k]) for k in ref)


def test_a_told_bc_policy_rolls_out_on_a_held_out_sets_scenes_into_eval_info(demos: Path, tmp_path: Path):
    ck = tmp_path / "told" / "best.pt"
    run_cli("train", "--dataset", str(demos), "--variant", "bc-told", *SMOKE, "--epochs", "1",
            "--out", str(ck.parent), check=True)
    out = tmp_path / "roll"
    run_cli("rollout", "--policy", "bc", "--checkpoint", str(ck), "--dataset", str(demos), "--episodes", "2",
            "--resolution", "64x48", "--max-episode-steps", "6", "--videos", "1", "--out", str(out), "--quiet",
            "--allow-seen", check=True)                   # its own training demos: the wiring, not a rate
    info = json.loads((out / "eval_info.json").read_text())
    assert info["policy"] == "bc" and info["overall"]["n_episodes"] == 2 and info["overall"]["policy_steps_per_s"] > 0
    assert all(1 <= e["steps"] <= 6 for e in info["per_episode"]) and (out / "videos" / "eval_episode_0.mp4").exists()
    with h5py.File(demos) as f:                                      # the episodes are the file's first demos
        first = sorted(f["data"], key=lambda n: int(n.split("_")[1]))[:2]
        seeds = [int(f["data"][n].attrs["seed"]) for n in first]
    assert [e["demo"] for e in info["per_episode"]] == first and [e["seed"] for e in info["per_episode"]] == seeds
    assert all(isinstance(e["seen"], bool) for e in info["per_episode"])          # each demo checked against the record
    assert info.get("seen_in_training", 0) == sum(e["seen"] for e in info["per_episode"])


def test_temporal_ensembling_weights_the_oldest_chunk_most():
    old, new = np.full((3, 6), 0.2, np.float32), np.full((3, 6), 0.6, np.float32)
    a = temporal_ensemble([(0, old), (1, new)], 1, m=0.5)
    w = np.exp(-0.5 * np.arange(2))
    assert np.allclose(a, (w[0] * 0.2 + w[1] * 0.6) / w.sum())
    assert np.allclose(temporal_ensemble([(0, old), (1, new)], 3, m=0.5), 0.6)   # the old chunk no longer reaches t=3
    assert temporal_ensemble([(0, np.full((2, 6), 5.0))], 0).max() == 1.0       # clipped to the action space


def test_bc_and_msrnet_checkpoints_are_not_taken_for_each_other(demos: Path, trained: Path, tmp_path: Path, capsys):
    line = one_line_in_process(capsys, "evaluate", "--checkpoint", str(trained / "best.pt"), "--dataset", str(demos),
                                  "--split", "all", "--out", str(tmp_path / "e"))
    assert "rollout --policy bc" in line
    line = one_line_in_process(capsys, "rollout", "--policy", "msrnet", "--checkpoint", str(trained / "best.pt"),
                                  "--episodes", "1", "--out", str(tmp_path / "r"))
    assert "behaviour-cloning" in line
    line = one_line_in_process(capsys, "rollout", "--policy", "bc", "--checkpoint",
                                  str(REFERENCE / "checkpoint_before_views.pt"), "--episodes", "1",
                                  "--out", str(tmp_path / "r2"))
    assert "--policy msrnet" in line


@pytest.mark.parametrize("args", [
    ["--variant", "bc", "--task", "pour"],
    ["--variant", "bc", "--chunk", "0"],
    ["--variant", "bc", "--encoder", "nope"],
    ["--variant", "bc-told", "--depth"],
    ["--variant", "bcx"],
])
def test_bad_bc_options_are_one_line(demos: Path, tmp_path: Path, capsys, args):
    one_line_in_process(capsys, "train", "--dataset", str(demos), *args, "--profile", "smoke", "--out", str(tmp_path / "o"))
