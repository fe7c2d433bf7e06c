"""`workbench train --variant bc | bc-told`: behaviour cloning on every recorded frame, in the trainer's shared loop.

The same demos (mask/train, mask/valid; --scenes, --demos-per-task), the same recipe (the profile's, with its own
epoch count `Profile.bc_epochs`: a BC epoch is every frame, some forty times an MSRnet epoch's images), the same
precision options, checkpoint format, --resume and --out rules (train/trainer.py). The loss is ACT's: L1 between the
predicted chunk of normalised joint targets and the recorded one. Validation is the chunk's L1 on mask/valid's
frames (lower is better); how well the policy *does the task* is a closed-loop question, `workbench rollout
--policy bc` (a rollout per epoch would cost more than the epoch).
"""
from __future__ import annotations

from dataclasses import fields, replace
from pathlib import Path
from typing import Any, cast

import torch
from torch import nn

from workbench.arm import load_arm
from workbench.device import fast_layout, pick_device
from workbench.errors import WorkbenchError
from workbench.policies.bc.config import BCConfig, BCOptions
from workbench.policies.bc.data import BCFrames
from workbench.policies.bc.model import BCNet
from workbench.tasks import TASKS
from workbench.train import distributed
from workbench.train.augment import epoch_generator, paste_clutter
from workbench.train.config import TrainConfig
from workbench.train.precision import autocast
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
    run_tasks,
)

VALID_BATCH = 64


def bc_recipe(cfg: TrainConfig) -> Recipe:
    """The profile's recipe with BC's epochs (unless --epochs) and the run's overrides, checked."""
    return cfg.recipe(epochs=get_profile(cfg.profile).bc_epochs)


def bc_options(cfg: TrainConfig) -> BCOptions:
    known = {f.name for f in fields(BCOptions)}
    unknown = [k for k in cfg.options if k not in known]
    if unknown:
        raise WorkbenchError(f"--{unknown[0].replace('_', '-')} is not for --variant {cfg.variant}")
    return BCOptions(**{k: v for k, v in cfg.options.items() if v is not None})


def bc_config(cfg: TrainConfig) -> BCConfig:
    prof = get_profile(cfg.profile)
    arm = load_arm()
    opts = bc_options(cfg)
    return BCConfig(variant=cfg.variant, encoder=opts.encoder, width=prof.width, input_size=prof.input_size,
                    tasks=TASKS.ordered(cfg.tasks or TASKS), joints=arm.names, joint_low=tuple(arm.lower.tolist()),
                    joint_high=tuple(arm.upper.tolist()), chunk=opts.chunk, cameras=tuple(cfg.cameras))


def refuse_options(cfg: TrainConfig) -> None:
    """Options of MSRnet's training that a BC policy has no use for, refused in one line rather than ignored."""
    given = [(cfg.task is not None, "--task (a BC policy learns every task)"),
             (cfg.depth, "--depth"), (cfg.fusion != "concat", "--fusion"),
             (cfg.pretrained is not None, "--pretrained"), (cfg.init_from is not None, "--init-from")]
    for on, what in given:
        if on:
            raise WorkbenchError(f"{what} is not for --variant {cfg.variant}")


def session(cfg: TrainConfig) -> Session:
    """A BC run's session: its demos checked, its frames' loaders, the policy, optimiser and schedule."""
    claim_out(Path(cfg.out), cfg.resume, cfg.overwrite)
    refuse_options(cfg)
    recipe, mcfg = bc_recipe(cfg), bc_config(cfg)
    if recipe.bn_recalibrate:
        raise WorkbenchError(f"--bn-recalibrate is not for --variant {cfg.variant} (its validation is the chunk's L1)")
    mcfg.validate()
    device = pick_device(cfg.device)
    precision = cfg.resolved_precision()
    if distributed.from_environment().active:
        raise WorkbenchError("--variant bc trains in one process (drop --nproc / torchrun)")
    dataset = dataset_path(cfg)
    mcfg = replace(mcfg, tasks=run_tasks(cfg, dataset))
    mcfg.validate()
    train_s, valid_s = choose_demos(cfg, cast(Any, mcfg), dataset)
    torch.manual_seed(cfg.seed)
    model = cast(BCNet, fast_layout(BCNet(mcfg).to(device)))
    gen = torch.Generator().manual_seed(cfg.seed)
    cache = get_profile(cfg.profile).cache_images
    train_ds = BCFrames(dataset, train_s, mcfg.tasks, mcfg.input_size, mcfg.chunk, cache)
    valid_ds = BCFrames(dataset, valid_s, mcfg.tasks, mcfg.input_size, mcfg.chunk, cache)
    train_dl = loader(train_ds, recipe.batch_size, cfg.loader_workers, gen)
    valid_dl = loader(valid_ds, max(recipe.batch_size, VALID_BATCH), cfg.loader_workers)
    return open_session(cfg, recipe, mcfg, BC, model, dataset, (train_s, valid_s), (train_dl, valid_dl), gen, precision,
                        device)


def chunk_l1(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """ACT's loss: the mean absolute error over the chunk's steps and joints (normalised units)."""
    return (pred.float() - target).abs().mean()


def _forward(s: Session, net: nn.Module, x, pos, task) -> torch.Tensor:
    told = cast(BCConfig, s.mcfg).told
    with autocast(s.precision, s.device):
        return net(x.to(s.device), pos.to(s.device), task.to(s.device) if told else None)


def run_epoch(s: Session, bar=None, epoch: int = 0) -> dict[str, float]:
    """One pass over every training frame (with the recipe's clutter); the frame-weighted mean loss."""
    s.net.train()
    total, n = 0.0, 0
    clutter = epoch_generator(s.cfg.seed, epoch) if s.recipe.clutter > 0 else None
    for x, pos, task, target in s.train_dl:
        if clutter is not None:
            x = paste_clutter(x, s.recipe.clutter, clutter)
        loss = chunk_l1(_forward(s, s.step_net or s.net, x, pos, task), target.to(s.device))
        if not torch.isfinite(loss):
            raise NonFinite(f"loss {float(loss.detach())}")
        s.opt.zero_grad(set_to_none=True)
        if s.scaler is None:
            loss.backward()
            s.opt.step()
        else:
            s.scaler.scale(loss).backward()
            s.scaler.step(s.opt)
            s.scaler.update()
        s.stepped()
        total += float(loss.detach()) * len(x)
        n += len(x)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{float(loss.detach()):.4f}")
    return {"total": total / max(1, n), "chunk_l1": total / max(1, n)}


@torch.no_grad()
def validate(s: Session) -> dict:
    """The chunk's L1 over mask/valid's frames, and the next action's alone (what the policy sends first)."""
    s.eval_model.eval()
    chunk, first, n = 0.0, 0.0, 0
    for x, pos, task, target in s.valid_dl:
        err = (_forward(s, s.eval_model, x, pos, task).float().cpu() - target).abs()
        chunk += float(err.mean(dim=(1, 2)).sum())
        first += float(err[:, 0].mean(dim=1).sum())
        n += len(x)
    return {"n": len(s.valid_s), "frames": n, "action_l1": chunk / max(1, n), "next_action_l1": first / max(1, n)}


def better(m: dict, best: dict | None) -> bool:
    return best is None or m["action_l1"] < best["action_l1"]


def postfix(m: dict) -> dict[str, str]:
    return {"valid_l1": f"{m['action_l1']:.4f}"}


BC = Algorithm(run_epoch, validate, better, postfix)


def describe(result: dict, variant: str, out: Path) -> str:
    """`workbench train`'s closing line for a BC run."""
    b = result["best"]
    return (f"trained {variant}/{result['recipe'].get('optimizer')} at {result['precision']} in {result['wall_s']:.1f} s "
            f"({result['epochs']} epochs, {result['train_demos']} train demos): kept epoch's valid action L1 "
            f"{b['action_l1']:.4f} (next action {b['next_action_l1']:.4f}; n={b['n']} demos, {b['frames']} frames); "
            f"wrote {out}/best.pt; score it with `workbench rollout --policy bc --checkpoint {out}/best.pt`")
