"""Mixed precision: a bf16 step learns, its weights and checkpoint stay fp32, a bf16 checkpoint predicts
at fp32 what it predicts at bf16 within bf16's rounding, and the compiled step runs the same model."""
from __future__ import annotations

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from workbench.analysis.eval.evaluate import evaluate
from workbench.errors import WorkbenchError
from workbench.policies.goal import training as goal
from workbench.policies.goal.predict import predict
from workbench.policies.loading import load_policy_model
from workbench.train import trainer
from workbench.train.checkpoint import load_checkpoint
from workbench.train.config import TrainConfig
from workbench.train.data import CMDataset, select_demos
from workbench.train.precision import as_fp32, resolve_precision
from workbench.train.trainer import train

pytestmark = pytest.mark.slow          # trainings: `make test-fast` leaves them out

# bf16 keeps 8 bits of mantissa (a relative rounding of 2^-9 per operation): after ~90 layers the normalised joints
# (range [-1, 1]) of the two precisions differ by a few hundredths; 0.05 is 1.4 degrees of a joint's 2.1-rad range
JOINT_TOLERANCE = 0.05


def session(dataset, out, **kw) -> trainer.Session:
    return trainer.build(TrainConfig(dataset=str(dataset), out=str(out), profile="smoke", **kw))


def test_a_bf16_step_lowers_the_loss_and_keeps_fp32_weights(train_dataset, tmp_path):
    s = session(train_dataset, tmp_path / "run", precision="bf16", lr=3e-3)
    assert s.precision == "bf16" and s.config["train"]["precision"] == "bf16"
    x, j, t = next(iter(s.train_dl))
    losses = [goal.train_on_batch(s, x, j, t)["total"] for _ in range(12)]
    assert losses[-1] < 0.7 * losses[0], losses
    assert all(p.dtype == torch.float32 for p in s.model.parameters())
    state = s.opt.state_dict()["state"]
    assert state and all(v.dtype == torch.float32 for st in state.values() for k, v in st.items() if k != "step")


def test_autocast_runs_the_convolutions_in_bf16_and_returns_fp32(train_dataset, tmp_path):
    """Not a no-op: under bf16 the forward's outputs differ from fp32's by bf16's rounding, and as_fp32 makes the
    loss's inputs fp32."""
    s = session(train_dataset, tmp_path / "run", precision="bf16")
    x, _, _ = next(iter(s.train_dl))
    s.model.eval()
    with torch.no_grad():
        full = s.model(x)["joints"]
        with torch.autocast("cpu", dtype=torch.bfloat16):
            low = s.model(x)
    assert low["joints"].dtype == torch.bfloat16
    out = as_fp32(low)
    assert out["joints"].dtype == torch.float32 and out.get("aux_logits") is None
    diff = (out["joints"] - full).abs().max().item()
    assert 0 < diff < JOINT_TOLERANCE


def test_a_bf16_checkpoint_predicts_at_fp32_within_tolerance(train_dataset, tmp_path):
    run = tmp_path / "run"
    train(TrainConfig(dataset=str(train_dataset), out=str(run), profile="smoke", epochs=2, precision="bf16"),
          progress=False)
    ck = load_checkpoint(run / "best.pt")
    assert ck["config"]["train"]["precision"] == "bf16"
    assert all(v.dtype == torch.float32 for v in ck["model"].values() if v.is_floating_point())
    model = load_policy_model(ck, run / "best.pt")
    samples = select_demos(train_dataset, "test")
    ds = CMDataset(train_dataset, samples, model.cfg.tasks, model.cfg.input_size)
    at = {p: predict(model, DataLoader(ds, batch_size=8), torch.device("cpu"), p) for p in ("fp32", "bf16")}
    diff = np.abs(at["fp32"]["joints"] - at["bf16"]["joints"]).max()
    assert 0 < diff < JOINT_TOLERANCE, diff
    assert (at["fp32"]["logits"].argmax(1) == at["bf16"]["logits"].argmax(1)).mean() >= 0.8
    # evaluate's default is the precision the checkpoint trained at, and results.json says which it used
    default = evaluate(run / "best.pt", train_dataset, "test")
    full = evaluate(run / "best.pt", train_dataset, "test", precision="fp32")
    assert default["model"]["precision"] == "bf16" and full["model"]["precision"] == "fp32"
    assert default["model"]["trained_precision"] == full["model"]["trained_precision"] == "bf16"


def test_the_compiled_step_trains_the_same_weights(train_dataset, tmp_path, monkeypatch):
    """--compile goes through torch.compile; here with the aot_eager backend (the same graph capture and autograd,
    without inductor's minutes of C++ codegen), whose step must match the eager one."""
    real = torch.compile
    monkeypatch.setattr(torch, "compile", lambda m, **kw: real(m, backend="aot_eager"))
    eager = session(train_dataset, tmp_path / "eager", seed=3, precision="fp32")
    compiled = session(train_dataset, tmp_path / "compiled", seed=3, compile=True, precision="fp32")
    assert compiled.config["train"]["compile"] is True and eager.config["train"]["compile"] is False
    assert compiled.step_net is not compiled.net
    x, j, t = next(iter(eager.train_dl))
    a = [goal.train_on_batch(eager, x, j, t)["total"] for _ in range(3)]
    b = [goal.train_on_batch(compiled, x, j, t)["total"] for _ in range(3)]
    assert np.allclose(a[:2], b[:2], rtol=1e-4), (a, b)      # the initial weights and one update; later steps drift


def test_precisions_the_device_cannot_run_are_refused():
    cpu = torch.device("cpu")
    assert resolve_precision("fp32", cpu) == "fp32"
    assert resolve_precision("auto", cpu) in ("fp32", "bf16")
    with pytest.raises(WorkbenchError, match="needs a GPU"):
        resolve_precision("fp16", cpu)
    with pytest.raises(WorkbenchError, match="unknown precision"):
        resolve_precision("fp8", cpu)
