"""`workbench train`: SGD on mask/train, model selection on mask/valid (mask/test is never read).

Validation reports the paper's rates: Rea-rate (task accuracy) and Pre-rate(4.5) (TCP through FK
within 4.5 cm of the target, with the task's height rule). The checkpoint is written at the end of every
epoch (`last.pt`, for --resume) and at every new best validation (`best.pt`; every epoch under select="last",
a fine-tune's default), then the epoch's line of metrics.jsonl. Every checkpoint records the demos it was
trained and selected on (`seen`). An --out that holds a run is refused unless --resume or --overwrite.
"""
from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader

from workbench.arm import load_arm
from workbench.cameras import DEFAULT_CAMERAS
from workbench.device import fast_layout, pick_device
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.lock import hold_folder
from workbench.metrics import pre_hits, rea_hits, score_joints, share
from workbench.models.backbones import load_imagenet, transfer
from workbench.models.bc import CHUNK, is_bc
from workbench.models.msrnet import ModelConfig, MSRnet, one_task
from workbench.recorders.meta import DatasetMeta, collection_seed, data_resolution, dataset_fingerprint
from workbench.tasks import PAPER_RADII_CM, PAPER_RADIUS_KEYS, TASKS
from workbench.train import distributed
from workbench.train.augment import epoch_generator, paste_clutter
from workbench.train.checkpoint import SEEN, load_checkpoint, save_checkpoint, seen_record
from workbench.train.ema import WeightAverage
from workbench.train.data import (
    CMDataset,
    Sample,
    check_demos,
    first_slots,
    refuse_leaks,
    require_views,
    select_demos,
    slots_per_stratum,
)
from workbench.train.loss import LossConfig, combined_loss, denormalise
from workbench.train.optim import make_optimizer, make_scheduler
from workbench.train.precision import as_fp32, autocast, grad_scaler, resolve_precision
from workbench.train.predict import predict
from workbench.train.profiles import Recipe, get_profile, recipe_overrides, with_recipe_overrides

# what a run leaves in its --out that a new run would lose (metrics.jsonl once it holds a line; done.json is
# reproduce's record of a finished run); config.json and an empty log alone are a run killed in its first epoch
RESULTS = ("last.pt", "best.pt", "metrics.jsonl", "done.json")
REPLACED = RESULTS + ("config.json", "last.pt.tmp", "best.pt.tmp", "config.json.tmp", "metrics.jsonl.tmp")


@dataclass
@with_recipe_overrides
class TrainConfig:
    """One training run. Besides the fields below it has one per Recipe field (epochs, lr, ...: the recipe's
    declaration, profiles.with_recipe_overrides), each None to take the profile's value."""
    dataset: str
    out: str
    variant: str = "msrnet"
    backbone: str = "inception_v3"
    cameras: tuple[str, ...] = DEFAULT_CAMERAS       # the views the model fuses (PAPER_CAMERA: the paper's)
    depth: bool = False                              # RGB-D views
    fusion: str = "concat"                           # how several views are joined (models/fusion.py)
    task: str | None = None
    tasks: tuple[str, ...] | None = None     # the model's tasks (None: every task the training demos hold)
    scenes: str = "all"
    profile: str = "cpu"
    seed: int = 0
    pretrained: str | None = None
    init_from: str | None = None
    resume: bool = False
    overwrite: bool = False           # replace the run in `out` (its RESULTS and config) instead of refusing
    device: str = "auto"
    loader_workers: int = 0
    precision: str | None = None      # fp32, bf16, fp16 or auto (train/precision.py); None = the profile's
    compile: bool | None = None       # torch.compile the training step's model; None = the profile's
    stop_after: int | None = None     # end this run after N more epochs (time-sliced jobs; --resume goes on)
    demos_per_task: int | None = None  # train on the first N slots of each (task, scene) only (data scaling)
    loss: LossConfig = field(default_factory=LossConfig)
    encoder: str = "resnet18"         # a BC policy's image encoder (models/encoders.py)
    chunk: int = CHUNK                # the actions a BC policy predicts a step (models/bc.py)

    if TYPE_CHECKING:        # what the type checker cannot see: the recipe's fields, added by the decorator
        def __init__(self, dataset: str, out: str, **options: Any) -> None: ...

    def recipe(self) -> Recipe:
        """The profile's recipe with this run's overrides, checked."""
        given = recipe_overrides(self)
        given["select"] = given["select"] or ("last" if self.init_from else None)   # a fine-tune: see FINETUNE_LR_SCALE
        r = get_profile(self.profile).recipe.override(**given)
        r.validate()
        return r

    def to_dict(self) -> dict:
        d = asdict(self)
        d["loss"] = self.loss.to_dict()
        return d


def run_files(out: Path) -> list[str]:
    """The files of a run in `out` that a new run would destroy (see RESULTS)."""
    return [n for n in RESULTS if (out / n).exists() and not (n == "metrics.jsonl" and (out / n).stat().st_size == 0)]


def claim_out(out: Path, resume: bool, overwrite: bool, remove: bool = False) -> None:
    """Refuse, in one line and before any work, an --out that holds a run unless --resume (from its last.pt) or
    --overwrite; with `remove` (inside the folder's lock) clear the run that --overwrite replaces."""
    if resume and overwrite:
        raise WorkbenchError("--resume continues the run in --out and --overwrite replaces it: give one of them")
    found = run_files(out)
    if resume:
        if "last.pt" not in found:
            what = f"it holds {', '.join(found)} (a finished or damaged run)" if found else "no run was saved there"
            fix = "pass --overwrite to replace it" if found else "drop --resume to start one"
            raise WorkbenchError(f"{out}: has no last.pt to resume from: {what}; {fix} or pick another --out")
        return
    if found and not overwrite:
        fix = "pass --resume to continue it or --overwrite" if "last.pt" in found else "it has no last.pt to resume; pass --overwrite"
        raise WorkbenchError(f"{out}: holds a training run already ({', '.join(found)}); {fix} to replace it, or pick "
                             "another --out")
    if overwrite and remove:
        for n in REPLACED:
            try:
                (out / n).unlink(missing_ok=True)
            except OSError as exc:                   # a folder of that name, a read-only file system
                raise WorkbenchError(f"{out / n}: cannot replace it ({exc.strerror or exc})") from None


def refuse_task_option(cfg: TrainConfig) -> None:
    """--task picks a task-specific model's task; a multi-task model ignoring it would train on every task."""
    if cfg.task is not None and not one_task(cfg.variant):
        raise WorkbenchError(f"--task {cfg.task} is for --variant task-specific; {cfg.variant} learns every task "
                             f"(pass --variant task-specific --task {cfg.task} for a model of that task alone)")


def seen_demos(samples: list[Sample], fingerprint: str, seed: int | None, inherited: dict | None) -> dict:
    """The checkpoint's `seen`: every demo trained or selected on, and a fine-tune's source model's too (its
    weights learnt from them), each once."""
    pairs = [(d, k) for d, k in zip(inherited["digests"], inherited["keys"])] if inherited else []
    pairs += [(x.digest, x.key) for x in samples]
    return seen_record(fingerprint, seed, list(dict.fromkeys(pairs)))


def model_config(cfg: TrainConfig, recipe: Recipe | None = None, tasks: tuple[str, ...] | None = None) -> ModelConfig:
    """The model of a run; `tasks` its classes (run_tasks: the dataset's), every registered task until they are read."""
    prof = get_profile(cfg.profile)
    recipe = recipe or cfg.recipe()
    arm = load_arm()
    return ModelConfig(variant=cfg.variant, backbone=cfg.backbone, width=prof.width, input_size=prof.input_size,
                       tasks=tasks or TASKS.ordered(cfg.tasks or TASKS), joints=arm.names, joint_low=tuple(arm.lower.tolist()),
                       joint_high=tuple(arm.upper.tolist()), task=cfg.task if one_task(cfg.variant) else None,
                       init_std=recipe.init_std, cameras=tuple(cfg.cameras), depth=bool(cfg.depth),
                       fusion=cfg.fusion)


def load_pretrained(model: MSRnet, path: Path) -> int:
    """ImageNet weights (a torchvision file, checked strictly) into every branch of the model."""
    state = load_imagenet(model.cfg.backbone, path)
    if model.cfg.width != 1.0:
        raise WorkbenchError(f"--pretrained needs width 1 (the paper profile); this profile has width {model.cfg.width}")
    n = transfer(model.feature_branch, state)
    if model.reasoning:
        n += transfer(model.reasoning_branch, state)
    return n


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


def _better(m: dict, best: dict | None) -> bool:
    """Validation Pre-rate(4.5), ties broken by the prediction loss (the recipe's select="best")."""
    if best is None:
        return True
    return (m["pre_rate_4.5"], -m["prediction_loss"]) > (best["pre_rate_4.5"], -best["prediction_loss"])


class NonFinite(Exception):
    """The loss or the weights stopped being finite numbers."""


@dataclass(frozen=True)
class Algorithm:
    """What one kind of model does in the shared loop (robomimic's Algo, LeRobot's policy): an epoch of training
    steps, the validation metrics, which of two validations is better, and the progress bar's figures. Building,
    resuming, checkpoints, the log and the folder's lock are the loop's (`train`), the same for every kind."""
    run_epoch: Callable[["Session", Any, int], dict[str, float]]
    validate: Callable[["Session"], dict]
    better: Callable[[dict, dict | None], bool]
    postfix: Callable[[dict], dict[str, str]]


@dataclass
class Session:
    """Everything one training run holds between its steps (build, restore, epochs, save)."""
    cfg: TrainConfig
    recipe: Recipe
    mcfg: Any                                        # ModelConfig (MSRnet) or BCConfig (models/bc.py)
    device: torch.device
    model: nn.Module
    net: nn.Module                                   # what the batches go through: the model, or its DDP wrapper
    opt: torch.optim.Optimizer
    sched: torch.optim.lr_scheduler.LRScheduler
    train_s: list
    valid_s: list
    train_dl: DataLoader
    valid_dl: DataLoader
    gen: torch.Generator
    fingerprint: str
    out: Path
    config: dict
    seen: dict = field(default_factory=dict)         # the checkpoints' `seen` (checkpoint.seen_record)
    start_epoch: int = 0
    best: dict | None = None
    ranks: distributed.Ranks = field(default_factory=distributed.Ranks)
    sampler: distributed.RankShare | None = None
    precision: str = "fp32"                          # resolved: fp32, bf16 or fp16 (train/precision.py)
    scaler: Any = None                               # fp16's gradient scaler, else None
    step_net: nn.Module | None = None                # what training batches go through: `net`, compiled or not
    algo: Algorithm | None = None                    # None: MSRnet's (MSRNET)
    trained_s: float = 0.0                           # seconds of training behind last.pt's epoch (restore)
    ema: WeightAverage | None = None                 # the weights' moving average (recipe.ema > 0), else None

    def __post_init__(self) -> None:
        if self.ema is None and self.recipe.ema > 0:
            self.ema = WeightAverage(self.model, self.recipe.ema)

    @property
    def eval_model(self) -> nn.Module:
        """What validation, best.pt and prediction use: the moving average where the recipe keeps one."""
        return self.model if self.ema is None else self.ema.model

    def stepped(self) -> None:
        """After every optimiser step (and its schedule's): the moving average follows."""
        self.sched.step()
        if self.ema is not None:
            self.ema.update(self.model)


def _loader(ds: CMDataset, batch: int, workers: int, gen: torch.Generator | None = None,
            sampler: distributed.RankShare | None = None) -> DataLoader:
    """Training order from `gen` (or a rank's share from `sampler`); a last batch of one sample is dropped in
    training (BatchNorm needs two)."""
    shuffled = gen is not None and sampler is None                 # RankShare orders (and drops) on its own
    drop = shuffled and len(ds) > batch and len(ds) % batch == 1
    return DataLoader(ds, batch_size=batch, shuffle=shuffled, generator=gen if shuffled else None, sampler=sampler,
                      drop_last=drop, num_workers=workers, persistent_workers=workers > 0)


def build(cfg: TrainConfig) -> Session:
    """Resolve the configuration, check the --out and every demo to be read, select the demos, make the model,
    optimiser, schedule and loaders."""
    claim_out(Path(cfg.out), cfg.resume, cfg.overwrite)
    recipe, mcfg, precision = resolve(cfg)
    dataset = Path(cfg.dataset).resolve() if Path(cfg.dataset).exists() else Path(cfg.dataset)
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
    opt = make_optimizer(model, recipe)
    sched = make_scheduler(opt, recipe, recipe.epochs * len(train_dl))
    compiled = get_profile(cfg.profile).compile if cfg.compile is None else cfg.compile
    config = run_config(cfg, mcfg, recipe, dataset, precision, compiled, ranks.world)
    fingerprint = dataset_fingerprint(dataset)
    seen = seen_demos(train_s + valid_s, fingerprint, collection_seed(dataset), inherited)
    return Session(cfg, recipe, mcfg, device, model, net, opt, sched, train_s, valid_s, train_dl, valid_dl, gen,
                   fingerprint, Path(cfg.out), config, seen, ranks=ranks, sampler=sampler, precision=precision,
                   scaler=grad_scaler(precision, device), step_net=compile_model(net) if compiled else net)


def run_config(cfg: TrainConfig, mcfg: Any, recipe: Recipe, dataset: Path, precision: str, compiled: bool,
               processes: int) -> dict:
    """What a run records of itself (config.json, every checkpoint's `config`): the model's config, the run's options
    as resolved, the recipe and the profile; `restore` compares a resume against it."""
    return {"model": mcfg.to_dict(),
            "train": cfg.to_dict() | {"dataset": str(dataset), "data_resolution": data_resolution(dataset),
                                      "precision": precision, "compile": compiled},
            "recipe": recipe.to_dict(), "profile": get_profile(cfg.profile).to_dict(), "processes": processes}


def compile_model(net: nn.Module) -> nn.Module:
    """The training step's model through torch.compile (inductor): BatchNorm, ReLU and the casts fused around each
    convolution. Validation runs the eager model (one graph to compile, not two), on the same weights."""
    return cast(nn.Module, torch.compile(net))


def resolve(cfg: TrainConfig) -> tuple[Recipe, ModelConfig, str]:
    """The run's recipe, model and precision (resolved for its device), every option checked before anything is
    read."""
    recipe = cfg.recipe()
    cfg.loss.validate()
    mcfg = model_config(cfg, recipe)
    mcfg.validate()
    refuse_task_option(cfg)
    precision = resolve_precision(cfg.precision or get_profile(cfg.profile).precision, pick_device(cfg.device))
    if not 0 <= cfg.seed < 2**63:
        raise WorkbenchError(f"--seed must be in [0, 2**63), got {cfg.seed}")
    return recipe, mcfg, precision


def run_tasks(cfg: TrainConfig, dataset: Path) -> tuple[str, ...]:
    """A model's tasks (its reasoning branch's classes, in the registry's order): every task of the dataset's training
    demos of the run's scenes, or those of --tasks. The paper's file gives the paper's three, a six-task file six."""
    samples = select_demos(dataset, "train", cfg.scenes)
    foreign = next((s for s in samples if s.task not in TASKS), None)
    if foreign is not None:                  # named as check_demos names a damaged demo, before the model is made
        raise WorkbenchError(f"{dataset}: {foreign.demo} has task_name {foreign.task!r}, which no installed task is "
                             f"(registered: {', '.join(TASKS)}); a damaged or foreign demo, or a task whose package is "
                             "not installed here")
    present = {s.task for s in samples}
    if cfg.tasks:
        missing = [t for t in cfg.tasks if t not in present]
        if missing:
            raise WorkbenchError(f"{dataset}: has no training demos of {missing[0]} in scenes={cfg.scenes} (--tasks)")
        present = set(cfg.tasks)
    return TASKS.ordered(present)


def choose_demos(cfg: TrainConfig, mcfg: ModelConfig, dataset: Path) -> tuple[list[Sample], list[Sample]]:
    """The training and validation demos of the run's scenes and the model's tasks (a task-specific model's one),
    every one checked before the work: a file that cannot train is one line now, not an error in an epoch."""
    task_filter = mcfg.own_task
    require_views(dataset, mcfg.cameras, mcfg.depth)
    train_s = [s for s in select_demos(dataset, "train", cfg.scenes, task_filter) if s.task in mcfg.tasks]
    valid_s = [s for s in select_demos(dataset, "valid", cfg.scenes, task_filter) if s.task in mcfg.tasks]
    refuse_leaks(dataset)                              # after the demos' structure: a file that is none is said so
    if cfg.demos_per_task is not None:
        train_s = first_demos(dataset, train_s, cfg.scenes, cfg.demos_per_task, task_filter, mcfg.tasks)
    if len(train_s) < 2:
        raise WorkbenchError(f"{dataset}: {len(train_s)} training demos for scenes={cfg.scenes} task={task_filter};"
                             " at least 2 are needed")
    if not valid_s:
        raise WorkbenchError(f"{dataset}: no validation demos for scenes={cfg.scenes} task={task_filter}")
    check_demos(dataset, train_s + valid_s, mcfg.cameras, mcfg.depth)
    return train_s, valid_s


def first_demos(dataset: Path, train_s: list[Sample], scenes: str, n: int, task_filter: str | None,
                tasks: tuple[str, ...] = ()) -> list[Sample]:
    """The first `n` training slots of each (task, scene) (data scaling), refusing a file that holds fewer;
    validation stays whole: one yardstick for every size."""
    held = slots_per_stratum(dataset, scenes)
    short = {k: v for k, v in held.items() if v < n and (task_filter in (None, k[0])) and (not tasks or k[0] in tasks)}
    if short:
        (task, scene), have = next(iter(short.items()))
        raise WorkbenchError(f"{dataset}: holds {have} {scene} demos of {task}, fewer than --demos-per-task {n}")
    return first_slots(train_s, n)


def make_model(cfg: TrainConfig, mcfg: ModelConfig, device: torch.device) -> tuple[MSRnet, dict | None]:
    """The model on `device` at the run's seed, from ImageNet weights (--pretrained) or the model it fine-tunes
    (--init-from); with that model's record of the demos it saw, which this run inherits."""
    torch.manual_seed(cfg.seed)
    model = cast(MSRnet, fast_layout(MSRnet(mcfg).to(device)))
    if cfg.pretrained:
        load_pretrained(model, Path(cfg.pretrained))
    if not cfg.init_from:
        return model, None
    src = load_checkpoint(Path(cfg.init_from))
    if ModelConfig.from_dict(src["config"]["model"]) != mcfg:
        raise WorkbenchError(f"{cfg.init_from}: its model ({src['config']['model'].get('variant')}, "
                             f"{src['config']['model'].get('backbone')}) differs from this run's")
    model.load_state_dict(src["model"])
    return model, src.get(SEEN)


def make_loaders(cfg: TrainConfig, mcfg: ModelConfig, recipe: Recipe, dataset: Path,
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
    train_dl = _loader(train_ds, recipe.batch_size // ranks.world, cfg.loader_workers, gen, sampler)
    valid_dl = _loader(valid_ds, max(recipe.batch_size, 16), cfg.loader_workers)
    return train_dl, valid_dl, sampler


def parallel(model: MSRnet, ranks: distributed.Ranks, device: torch.device) -> tuple[MSRnet, nn.Module]:
    """(the model, what the batches go through): under DDP its wrapper, with BatchNorm synchronised on GPUs."""
    if not ranks.active:
        return model, model
    if device.type == "cuda":
        model = cast(MSRnet, nn.SyncBatchNorm.convert_sync_batchnorm(model))     # the same parameter names
    # the feature branch's classifier head is never used (MSRnet's design): DDP must be told
    net = nn.parallel.DistributedDataParallel(model, device_ids=[device.index] if device.type == "cuda" else None,
                                              find_unused_parameters=True)
    return model, net


# what a resumed run must share with the run that wrote last.pt
RESUME_KEYS = {"model": None, "recipe": None, "train": ("variant", "backbone", "task", "scenes", "profile", "seed",
                                                        "pretrained", "init_from", "loss", "demos_per_task")}


def restore(s: Session) -> None:
    """Continue from `out/last.pt` (--resume; `claim_out` made sure it is there), refusing a run made with other
    data or another configuration."""
    if not s.cfg.resume:
        return
    last = s.out / "last.pt"
    ck = load_checkpoint(last)
    here = DatasetMeta.read(s.cfg.dataset, fingerprints=True)            # a run from before demo digests counted resumes too
    if not here.fingerprint_matches(ck.get("dataset", {}).get("fingerprint")):
        raise WorkbenchError(f"{last}: was trained on other data; cannot resume")
    theirs = ck["config"]
    for key, sub in RESUME_KEYS.items():
        mine_v, theirs_v = s.config[key], theirs.get(key, {})
        if key == "recipe":
            theirs_v = Recipe.completed(theirs_v)
        names = sub or sorted(set(mine_v) | set(theirs_v))
        diff = [n for n in names if mine_v.get(n) != theirs_v.get(n)]
        if diff:
            n = diff[0]
            raise WorkbenchError(f"{last}: was made with {key} {n}={theirs_v.get(n)!r}, this run asks "
                                 f"{mine_v.get(n)!r}; cannot resume (pick another --out)")
    if s.ema is not None:
        s.model.load_state_dict(ck["live_model"])
        s.ema.load(ck["model"], ck["ema"])
    else:
        s.model.load_state_dict(ck["model"])
    s.opt.load_state_dict(ck["optimizer"])
    s.sched.load_state_dict(ck["scheduler"])
    torch.set_rng_state(ck["rng"])
    s.gen.set_state(ck["loader_rng"])
    s.start_epoch, s.best = int(ck["epoch"]), ck.get("best_metrics")
    s.trained_s = float((ck.get("record") or {}).get("elapsed_s", 0.0))     # a resumed run's clock goes on
    if s.ranks.main:
        mend_after_kill(s.out, ck)


def mend_after_kill(out: Path, ck: dict) -> None:
    """A kill between last.pt and the rest of its epoch's writes: best.pt of the epoch that improved, and the log
    holding epochs 1..last.pt's exactly once (its line may be missing, or a later epoch's line be there)."""
    if ck.get("improved"):
        tmp = out / "best.pt.tmp"
        shutil.copyfile(out / "last.pt", tmp)          # the same payload save() writes to both
        with open(tmp, "rb") as f:
            os.fsync(f.fileno())
        os.replace(tmp, out / "best.pt")
    reconcile_log(out / "metrics.jsonl", int(ck["epoch"]), ck.get("record"))


def reconcile_log(path: Path, epoch: int, record: dict | None) -> None:
    """Keep the lines of epochs 1..`epoch` (the last of each), adding `epoch`'s from the checkpoint when the
    kill came before it was written; rewritten atomically, and only when something changes."""
    lines = path.read_text().splitlines() if path.exists() else []
    by_epoch: dict[int, str] = {}
    for line in lines:
        try:
            e = json.loads(line).get("epoch")
        except (json.JSONDecodeError, AttributeError):
            continue                                       # a line torn by the kill
        if isinstance(e, int) and 1 <= e <= epoch:
            by_epoch[e] = line
    if epoch not in by_epoch and record is not None:
        by_epoch[epoch] = json.dumps(record, allow_nan=False)
    kept = [by_epoch[e] for e in sorted(by_epoch)]
    if kept == lines:
        return
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(x + "\n" for x in kept))
    os.replace(tmp, path)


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
def recalibrate_batchnorm(model: nn.Module, loader: DataLoader, device: torch.device, precision: str = "fp32") -> None:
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
    for x, _, _ in loader:
        with autocast(precision, device):
            model(x.to(device))
    for m, mom in zip(bns, saved):
        m.momentum = mom


def validate(s: Session) -> dict:
    if s.recipe.bn_recalibrate:
        ds = cast(CMDataset, s.train_dl.dataset)
        batches = DataLoader(ds, batch_size=min(s.recipe.batch_size, len(ds)), shuffle=False,
                             drop_last=len(ds) > s.recipe.batch_size)   # equal batches: each counts the same
        recalibrate_batchnorm(s.eval_model, batches, s.device, s.precision)
    pred = distributed.gather_predictions(predict(cast(MSRnet, s.eval_model), s.valid_dl, s.device, s.precision), s.ranks)
    return validation_metrics(pred, s.valid_s, s.cfg.loss)


def weights_finite_state(state: dict[str, torch.Tensor]) -> bool:
    return all(bool(torch.isfinite(p).all()) for p in state.values() if p.is_floating_point())


def weights_finite(model: nn.Module) -> bool:
    return weights_finite_state(model.state_dict())


def save(s: Session, epoch: int, metrics: dict, record: dict) -> None:
    """`last.pt` every epoch, then `best.pt` at a new best validation (every epoch with select="last"); both
    atomically, by rank 0 alone (every rank keeps the same `best`, since all see the same gathered validation).
    last.pt first and its `improved` and `record` let a resume mend whatever a kill cut short (mend_after_kill)."""
    improved = s.recipe.select == "last" or algorithm(s).better(metrics, s.best)
    if improved:
        s.best = metrics
    if not s.ranks.main:
        return
    payload = {"model": s.eval_model.state_dict(), "config": s.config,
               "dataset": {"path": s.config["train"]["dataset"], "fingerprint": s.fingerprint}, SEEN: s.seen,
               "epoch": epoch, "metrics": metrics, "optimizer": s.opt.state_dict(), "scheduler": s.sched.state_dict(),
               "rng": torch.get_rng_state(), "loader_rng": s.gen.get_state(), "best_metrics": s.best,
               "improved": improved, "record": record}
    if s.ema is not None:                     # `model` is what predicts (the average); resume needs the live weights too
        payload |= {"live_model": s.model.state_dict(), "ema": s.ema.state()}
    save_checkpoint(s.out / "last.pt", payload)
    if improved:
        save_checkpoint(s.out / "best.pt", payload)


def write_config(s: Session) -> None:
    """The resolved configuration beside the run (robomimic's config.json), written atomically."""
    write_json(s.out / "config.json", s.config)


def train(cfg: TrainConfig, progress: bool = True) -> dict:
    """Train one model (holding its --out against a second run); returns the best validation metrics and timings.
    Under torchrun (or `--nproc`) every rank calls this; rank 0 holds the folder and writes."""
    if is_bc(cfg.variant):
        from workbench.train.bc import build_bc
        s = build_bc(cfg)
    else:
        s = build(cfg)
    try:
        if not s.ranks.main:
            return _train_locked(s, cfg, False)
        with hold_folder(s.out, str(s.out)):
            claim_out(s.out, cfg.resume, cfg.overwrite, remove=True)      # again, now that no other run can write
            return _train_locked(s, cfg, progress)
    finally:
        distributed.stop(s.ranks)


def _kept(s: Session, epoch: int) -> str:
    return f"{s.out}/last.pt keeps epoch {epoch}" if epoch else "no checkpoint was written"


def _train_locked(s: Session, cfg: TrainConfig, progress: bool) -> dict:
    from tqdm import tqdm

    algo = algorithm(s)
    restore(s)
    if s.ranks.main:
        write_config(s)
    epochs, steps = s.recipe.epochs, len(s.train_dl)
    history = []
    t0 = time.perf_counter() - s.trained_s       # elapsed_s and wall_s count every call's kept epochs, not this call's
    bar = tqdm(total=epochs * steps, initial=s.start_epoch * steps, disable=not progress, unit="batch",
               dynamic_ncols=True)
    last = epochs if cfg.stop_after is None else min(epochs, s.start_epoch + cfg.stop_after)
    try:
        with (open(s.out / "metrics.jsonl", "a") if s.ranks.main else open(os.devnull, "w")) as log:
            for epoch in range(s.start_epoch, last):
                try:
                    train_terms = algo.run_epoch(s, bar, epoch)
                    if not weights_finite(s.model):
                        raise NonFinite("weights")
                except NonFinite as exc:
                    raise WorkbenchError(f"training turned non-finite ({exc}) in epoch {epoch + 1}; stopped, "
                                         f"{_kept(s, epoch)} (the demos were checked: try a lower --lr)") from None
                metrics = algo.validate(s)
                record = {"epoch": epoch + 1, "lr": s.sched.get_last_lr()[0], "train": train_terms,
                          "valid": metrics, "elapsed_s": time.perf_counter() - t0}
                history.append(record)
                try:
                    line = json.dumps(record, allow_nan=False)      # a non-finite metric stops before any write
                except ValueError:
                    raise WorkbenchError(f"validation turned non-finite in epoch {epoch + 1} ({metrics}); stopped, "
                                         f"{_kept(s, epoch)}") from None
                save(s, epoch + 1, metrics, record)
                log.write(line + "\n")
                log.flush()
                bar.set_postfix(loss=f"{train_terms['total']:.3f}", **algo.postfix(metrics))
    finally:
        bar.close()
    return {"best": s.best, "epochs": epochs, "wall_s": time.perf_counter() - t0, "out": str(s.out),
            "train_demos": len(s.train_s), "valid_demos": len(s.valid_s), "history": history,
            "recipe": s.recipe.to_dict(), "precision": s.precision}


def _postfix(m: dict) -> dict[str, str]:
    return {"pre45": f"{m['pre_rate_4.5']:.2f}", "rea": "-" if m["rea_rate"] is None else f"{m['rea_rate']:.2f}"}


MSRNET = Algorithm(run_epoch, validate, _better, _postfix)


def algorithm(s: Session) -> Algorithm:
    return s.algo or MSRNET
