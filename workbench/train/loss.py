"""The combined loss of paper eq. 3, plus an optional FK term on the TCP position.

    L = l1 CE(reasoning) + l2 sum_i mu_i (a_i - a~_i)^2 + l_aux CE(aux) [+ l_fk ||FK(a~) - FK(a)||^2]

Joint angles are compared normalised to [-1, 1] by the URDF limits; the FK term is in metres^2, through
the arm's differentiable pytorch-kinematics chain.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F

from workbench.arm import load_arm, tcp_positions
from workbench.cli_args import finite, flag
from workbench.errors import WorkbenchError


@dataclass
class LossConfig:
    """The paper's lambda weights (eq. 3) and ours; their flags are `train`'s (--l1/--l2 stay as aliases: in
    robomimic those names mean L1/L2 losses)."""
    l1: float = flag(1.0, "lambda_1: weight of the reasoning (cla-embedding) cross-entropy",
                     names=("--lambda-reasoning", "--l1"), rule="nonneg")
    l2: float = flag(10.0, "lambda_2: weight of the prediction loss (weighted squared error of normalised joints)",
                     names=("--lambda-prediction", "--l2"), rule="nonneg")
    l_aux: float = flag(0.4, "weight of Inception's auxiliary loss (its head predicts the task)",
                        names=("--lambda-aux", "--l-aux"), rule="nonneg")
    l_fk: float = flag(0.0, "beyond the paper: weight of the TCP position error through FK", names=("--fk-loss",),
                       metavar="WEIGHT", rule="nonneg")
    mu: tuple[float, ...] = flag((1 / 6,) * 6, "per-joint weights of the prediction loss (sum 1)", parse=finite, nargs=6)

    def validate(self) -> None:
        if abs(sum(self.mu) - 1.0) > 1e-6 or len(self.mu) != 6 or min(self.mu) < 0:
            raise WorkbenchError(f"mu must be six non-negative weights summing to 1, got {list(self.mu)}")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["mu"] = list(self.mu)
        return d


def denormalise(a: torch.Tensor) -> torch.Tensor:
    """Normalised joints back to radians (the arm's own mapping, kept differentiable)."""
    return load_arm().denormalize(a)


def combined_loss(out: dict, joints: torch.Tensor, task: torch.Tensor, cfg: LossConfig) -> dict[str, torch.Tensor]:
    """Every term (batch means) and their weighted sum under `total`."""
    mu = torch.as_tensor(cfg.mu, dtype=joints.dtype, device=joints.device)
    terms = {"prediction": ((out["joints"] - joints) ** 2 * mu).sum(dim=1).mean()}
    total = cfg.l2 * terms["prediction"]
    if out.get("task_logits") is not None:
        terms["reasoning"] = F.cross_entropy(out["task_logits"], task)
        total = total + cfg.l1 * terms["reasoning"]
    if out.get("aux_logits") is not None:
        terms["aux"] = F.cross_entropy(out["aux_logits"], task)
        total = total + cfg.l_aux * terms["aux"]
    if cfg.l_fk > 0:
        pred = tcp_positions(denormalise(out["joints"].double()))
        true = tcp_positions(denormalise(joints.double()))
        terms["fk"] = ((pred - true) ** 2).sum(dim=1).mean().to(joints.dtype)
        total = total + cfg.l_fk * terms["fk"]
    terms["total"] = total
    return terms
