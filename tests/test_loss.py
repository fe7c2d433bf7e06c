"""The combined loss against a hand computation; the FK term's gradient reaches the joints."""
from __future__ import annotations

import math

import pytest
import torch

from workbench.errors import WorkbenchError
from workbench.train.loss import LossConfig, combined_loss


def test_against_hand_computation():
    pred = torch.tensor([[0.1, 0.2, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0, 0.5]])
    true = torch.zeros(2, 6)
    logits = torch.tensor([[2.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    aux = torch.tensor([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    task = torch.tensor([0, 1])
    mu = (0.5, 0.1, 0.1, 0.1, 0.1, 0.1)
    cfg = LossConfig(l1=2.0, l2=3.0, l_aux=0.5, mu=mu)
    terms = combined_loss({"joints": pred, "task_logits": logits, "aux_logits": aux}, true, task, cfg)
    pred_hand = ((0.5 * 0.01 + 0.1 * 0.04) + (0.1 * 0.25)) / 2
    ce0 = -math.log(math.exp(2) / (math.exp(2) + 2))
    ce1 = -math.log(1 / (2 + math.e))
    reasoning = (ce0 + ce1) / 2
    aux_hand = math.log(3)
    assert float(terms["prediction"]) == pytest.approx(pred_hand, rel=1e-6)
    assert float(terms["reasoning"]) == pytest.approx(reasoning, rel=1e-6)
    assert float(terms["aux"]) == pytest.approx(aux_hand, rel=1e-6)
    assert float(terms["total"]) == pytest.approx(3 * pred_hand + 2 * reasoning + 0.5 * aux_hand, rel=1e-6)
    assert "fk" not in terms                                   # off by default, as in the paper


def test_fk_loss_gradient_reaches_the_joints():
    torch.manual_seed(0)
    pred = (torch.rand(4, 6) * 0.6 - 0.3).requires_grad_()
    true = torch.rand(4, 6) * 0.6 - 0.3
    terms = combined_loss({"joints": pred, "task_logits": None, "aux_logits": None}, true, torch.zeros(4, dtype=torch.long),
                          LossConfig(l2=0.0, l_fk=100.0))
    assert float(terms["fk"].detach()) > 0
    terms["total"].backward()
    g = pred.grad
    assert g is not None and torch.isfinite(g).all()
    assert g[:, :5].abs().sum(dim=1).min() > 0                 # the five arm joints move the TCP
    assert torch.all(g[:, 5] == 0)                              # the gripper does not


def test_fk_loss_is_zero_at_the_label():
    q = torch.rand(3, 6) - 0.5
    terms = combined_loss({"joints": q.clone(), "task_logits": None, "aux_logits": None}, q, torch.zeros(3, dtype=torch.long),
                          LossConfig(l_fk=1.0))
    assert float(terms["fk"]) == pytest.approx(0.0, abs=1e-12)


def test_mu_must_sum_to_one():
    with pytest.raises(WorkbenchError):
        LossConfig(mu=(0.5,) * 6).validate()
