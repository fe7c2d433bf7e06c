"""The goal policies' algorithm in the trainer's loop (robomimic's Algo.train_on_batch): paper eq. 3's loss on the
first frame's goal joints and task, validated by the paper's rates through FK, and the session that runs it.

Validation reports the paper's rates: Rea-rate (task accuracy) and Pre-rate(4.5) (TCP through FK within 4.5 cm of
the target, with the task's height rule); the kept epoch is the best Pre-rate(4.5), ties broken by the prediction
loss. `goal_session` builds a run of any goal model: a policy gives it its config and how to make its model.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any, cast

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader

from workbench.device import pick_device
from workbench.errors import WorkbenchError
from workbench.metrics import pre_hits, rea_hits, score_joints, share
from workbench.policies.goal.config import GoalConfig
from workbench.policies.goal.predict import predict
from workbench.tasks import PAPER_RADII_CM, PAPER_RADIUS_KEYS
from workbench.train import distributed
from workbench.train.augment import epoch_generator, paste_clutter
from workbench.train.config import TrainConfig
from workbench.train.data import CMDataset, Sample
from workbench.train.loss import LossConfig, combined_loss, denormalise
from workbench.train.precision import as_fp32, autocast
from workbench.train.profiles import Recipe, get_profile
from workbench.train.trainer import (
    Algorithm,
    NonFinite,
    Session,
    choose_demos,
    claim_out,
    dataset_path,
    loader,
    open_session,
    parallel,
    run_tasks,
)

# (run, its model's config, device) -> (the model on the device, the record of demos it inherits or None)
MakeModel = Callable[[TrainConfig, Any, torch.device], tuple[nn.Module, dict | None]]


def goal_session(cfg: TrainConfig, mcfg: GoalConfig, make_model: MakeModel) -> Session:
    """Check the --out and every demo to be read, select the demos, make the model (its classes: the dataset's tasks),
    the loaders (under DDP each rank's share), the optimiser and schedule."""
    claim_out(Path(cfg.out), cfg.resume, cfg.overwrite)
    recipe = cfg.recipe()
    cfg.loss.validate()
    precision = cfg.resolved_precision()
    dataset = dataset_path(cfg)
    mcfg = replace(mcfg, tasks=run_tasks(cfg, dataset))
    mcfg.validate()
    train_s, valid_s = choose_demos(cfg, mcfg, dataset)
    ranks = distributed.from_environment()
    if recipe.batch_size % ranks.world or recipe.batch_size // ranks.world < 2:
        raise WorkbenchError(f"--batch-size {recipe.batch_size} does not share out among {ranks.world} processes "
                             "(a multiple of the process count, at least 2 each)")
    device = distributed.start(ranks, pick_device(cfg.device))
    model, inherited = make_model(cfg, mcfg, device)
    gen = torch.Generator().manual_seed(cfg.seed)         # the shuffle order; saved so a resume sees the same batches
    train_dl, valid_dl, sampler = make_loaders(cfg, mcfg, recipe, dataset, (train_s, valid_s), ranks, gen)
    model, net = parallel(model, ranks, device)
    return open_session(cfg, recipe, mcfg, GOAL, model, dataset, (train_s, valid_s), (train_dl, valid_dl), gen,
                        precision, device, net=net, inherited=inherited, ranks=ranks, sampler=sampler)


def make_loaders(cfg: TrainConfig, mcfg: GoalConfig, recipe: Recipe, dataset: Path,
                 demos: tuple[list[Sample], list[Sample]], ranks: distributed.Ranks,
                 gen: torch.Generator) -> tuple[DataLoader, DataLoader, distributed.RankShare | None]:
    """Training batches in `gen`'s order and validation batches; under DDP each rank's share of the first and
    its slice of the validation demos."""
    train_s, valid_s = demos
    cache = get_profile(cfg.profile).cache_images

    def frames(samples: list[Sample]) -> CMDataset:
        return CMDataset(dataset, samples, mcfg.tasks, mcfg.input_size, cache=cache, cameras=mcfg.cameras, depth=mcfg.depth)

    train_ds = frames(train_s)
    valid_ds = frames(valid_s[ranks.rank::ranks.world] if ranks.active else valid_s)
    sampler = distributed.RankShare(len(train_ds), gen, recipe.batch_size, ranks) if ranks.active else None
    train_dl = loader(train_ds, recipe.batch_size // ranks.world, cfg.loader_workers, gen, sampler)
    valid_dl = loader(valid_ds, max(recipe.batch_size, 16), cfg.loader_workers)
    return train_dl, valid_dl, sampler


def train_on_batch(s: Session, x: torch.Tensor, j: torch.Tensor, t: torch.Tensor) -> dict[str, float]:
    """One optimiser step; the loss terms as numbers. Raises NonFinite before a non-finite step is taken."""
    x, j, t = x.to(s.device), j.to(s.device), t.to(s.device)
    with autocast(s.precision, s.device):                      # the forward (and so its backward) at the precision
        out = (s.net if s.step_net is None else s.step_net)(x)
    terms = combined_loss(as_fp32(out), j, t, s.cfg.loss)      # the loss, and its FK, in fp32
    if not distributed.all_finite(terms["total"], s.ranks):
        raise NonFinite(f"loss {float(terms['total'].detach())}")
    s.opt.zero_grad(set_to_none=True)
    if s.scaler is None:
        terms["total"].backward()
        s.opt.step()
    else:                                                      # fp16: scaled, and a step with inf gradients skipped
        s.scaler.scale(terms["total"]).backward()
        s.scaler.step(s.opt)
        s.scaler.update()
    s.stepped()
    return {k: float(v.detach()) for k, v in terms.items()}


def run_epoch(s: Session, bar=None, epoch: int = 0) -> dict[str, float]:
    """One pass over the training demos (with the recipe's clutter); the sample-weighted mean of every loss term."""
    s.net.train()
    sums: dict[str, float] = {}
    n = 0
    clutter = epoch_generator(s.cfg.seed, epoch, s.ranks.rank) if s.recipe.clutter > 0 else None
    for x, j, t in s.train_dl:
        if clutter is not None:
            x = paste_clutter(x, s.recipe.clutter, clutter)
        terms = train_on_batch(s, x, j, t)
        for k, v in terms.items():
            sums[k] = sums.get(k, 0.0) + v * len(x)
        n += len(x)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{terms['total']:.3f}")
    return distributed.mean_over_ranks(sums, n, s.ranks)


@torch.no_grad()
def recalibrate_batchnorm(model: nn.Module, batches: DataLoader, device: torch.device, precision: str = "fp32") -> None:
    """Precise BatchNorm: replace the running statistics by their average over the training set, so that
    eval-mode statistics match the final weights (they lag behind under a fast schedule on small data)."""
    bns = [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    if not bns:
        return
    saved = [m.momentum for m in bns]
    for m in bns:
        m.reset_running_stats()
        m.momentum = None                      # cumulative average over the batches below
    model.train()
    for x, _, _ in batches:
        with autocast(precision, device):
            model(x.to(device))
    for m, mom in zip(bns, saved):
        m.momentum = mom


def validation_metrics(pred: dict, samples: list[Sample], loss_cfg: LossConfig) -> dict:
    """Pre-rate(4.5) and Pre-rate(2.25) (through FK), Rea-rate (workbench/metrics.py, as `evaluate` scores), and
    the prediction loss."""
    q = denormalise(torch.from_numpy(pred["joints"]).double()).numpy()
    success = [x.success for x in score_joints(samples, q, PAPER_RADII_CM)]
    rea = rea_hits(None if pred["logits"] is None else pred["logits"].argmax(axis=1), pred["true_task"])
    mu = np.asarray(loss_cfg.mu)
    pred_loss = float((((pred["joints"] - pred["true_joints"]) ** 2) * mu).sum(axis=1).mean())
    return {"n": len(samples), **{f"pre_rate_{k}": float(share(pre_hits(success, k))) for k in PAPER_RADIUS_KEYS},
            "rea_rate": None if rea is None else float(share(rea)), "prediction_loss": pred_loss}


def validate(s: Session) -> dict:
    if s.recipe.bn_recalibrate:
        ds = cast(CMDataset, s.train_dl.dataset)
        batches = DataLoader(ds, batch_size=min(s.recipe.batch_size, len(ds)), shuffle=False,
                             drop_last=len(ds) > s.recipe.batch_size)   # equal batches: each counts the same
        recalibrate_batchnorm(s.eval_model, batches, s.device, s.precision)
    pred = distributed.gather_predictions(predict(s.eval_model, s.valid_dl, s.device, s.precision), s.ranks)
    return validation_metrics(pred, s.valid_s, s.cfg.loss)


def better(m: dict, best: dict | None) -> bool:
    """Validation Pre-rate(4.5), ties broken by the prediction loss (the recipe's select="best")."""
    if best is None:
        return True
    return (m["pre_rate_4.5"], -m["prediction_loss"]) > (best["pre_rate_4.5"], -best["prediction_loss"])


def postfix(m: dict) -> dict[str, str]:
    return {"pre45": f"{m['pre_rate_4.5']:.2f}", "rea": "-" if m["rea_rate"] is None else f"{m['rea_rate']:.2f}"}


GOAL = Algorithm(run_epoch, validate, better, postfix)


def describe(result: dict, variant: str, out: Path) -> str:
    """`workbench train`'s closing line for a goal policy."""
    b = result["best"]
    rea = "n/a" if b["rea_rate"] is None else f"{b['rea_rate']:.3f}"
    model = result.get("model") or {}
    name = f"{variant}/{model['backbone']}" if model.get("backbone") else variant
    return (f"trained {name} at {result['precision']} in {result['wall_s']:.1f} s ({result['epochs']} epochs, "
            f"{result['train_demos']} train demos): kept epoch's valid Pre-rate(4.5) {b['pre_rate_4.5']:.3f}, "
            f"Pre-rate(2.25) {b['pre_rate_2.25']:.3f}, Rea-rate {rea} (n={b['n']}); wrote {out}/best.pt")
