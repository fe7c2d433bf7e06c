"""Data-parallel training with 2 gloo processes on CPU: a checkpoint in the fixed format, resumable, and the
first epoch's loss that one process gives (to a stated tolerance: on CPU each rank's BatchNorm sees its share)."""
import json

import pytest

from tests.helpers import one_line_error, run_cli
from workbench.policies.msrnet.model import MSRnet
from workbench.policies.msrnet.training import model_config
from workbench.train.checkpoint import load_checkpoint
from workbench.train.config import TrainConfig
from workbench.train.distributed import Ranks, RankShare, spawn
from workbench.train.trainer import train

pytestmark = pytest.mark.slow          # collections, trainings or whole studies: `make test-fast` leaves them out

# one process against two: the same samples in every global step, BatchNorm over 2 samples a rank instead of 4
FIRST_EPOCH_LOSS_RTOL = 0.10


def test_two_gloo_processes_train_a_checkpoint_that_evaluates_and_resumes(train_dataset, tmp_path):
    out = tmp_path / "ddp"
    base = ["train", "--dataset", str(train_dataset), "--profile", "smoke", "--batch-size", "4", "--out", str(out),
            "--nproc", "2", "--quiet"]
    proc = run_cli(*base, "--epochs", "3", "--stop-after", "2", check=True)
    assert proc.stdout.count("trained msrnet") == 1                     # rank 0 speaks for the job
    ck = load_checkpoint(out / "last.pt")
    assert ck["epoch"] == 2 and ck["config"]["processes"] == 2
    single = MSRnet(model_config(TrainConfig(dataset="", out="", profile="smoke"))).state_dict()
    assert list(ck["model"]) == list(single)                            # no DDP "module." prefix: the fixed format
    assert len((out / "metrics.jsonl").read_text().splitlines()) == 2   # written by rank 0 alone
    run_cli(*base, "--epochs", "3", "--resume", check=True)
    assert load_checkpoint(out / "last.pt")["epoch"] == 3
    run_cli("evaluate", "--checkpoint", str(out / "best.pt"), "--out", str(tmp_path / "eval"), check=True)
    res = json.loads((tmp_path / "eval" / "results.json").read_text())
    assert res["overall"]["n"] > 0 and res["model"]["variant"] == "msrnet"


def test_one_and_two_processes_give_the_same_first_epoch_loss(train_dataset, tmp_path):
    kw = dict(dataset=str(train_dataset), profile="smoke", epochs=1, batch_size=4, clutter=0.0)
    one = train(TrainConfig(out=str(tmp_path / "one"), **kw), progress=False)
    two = spawn(2, train, TrainConfig(out=str(tmp_path / "two"), **kw), False)
    a, b = one["history"][0]["train"]["total"], two["history"][0]["train"]["total"]
    assert b == pytest.approx(a, rel=FIRST_EPOCH_LOSS_RTOL), (a, b)
    assert two["train_demos"] == one["train_demos"]


def test_rank_shares_cut_the_single_process_batches():
    import torch

    n, batch = 23, 6                        # 3 full batches and a short one of 5: shares of 2, one sample left out
    perms = [list(RankShare(n, torch.Generator().manual_seed(5), batch, Ranks(r, 2, r))) for r in range(2)]
    order = torch.randperm(n, generator=torch.Generator().manual_seed(5)).tolist()
    for i in range(3):
        assert sorted(perms[0][3 * i:3 * i + 3] + perms[1][3 * i:3 * i + 3]) == sorted(order[6 * i:6 * i + 6])
    assert sorted(perms[0][9:] + perms[1][9:]) == sorted(order[18:22])
    assert not set(perms[0]) & set(perms[1])


def test_a_batch_that_does_not_share_out_is_one_line(train_dataset, tmp_path):
    line = one_line_error(run_cli("train", "--dataset", str(train_dataset), "--profile", "smoke", "--batch-size",
                                  "5", "--nproc", "2", "--out", str(tmp_path / "r"), "--quiet"))
    assert "does not share out among 2 processes" in line
