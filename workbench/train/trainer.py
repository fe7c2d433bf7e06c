"""`workbench train`: the training loop every policy shares (robomimic's train_utils, LeRobot's lerobot_train): the
run's --out, its demos (mask/train to learn from, mask/valid to select on; mask/test is never read), optimiser,
schedule, precision, DDP, checkpoints, --resume and the log. What a policy does in it (its model, a batch's loss,
its validation) is its Algorithm, built by the policy's own session function (workbench/policies/<name>/).

The checkpoint is written at the end of every
epoch (`last.pt`, for --resume) and at every new best validation (`best.pt`; every epoch under select="last",
a fine-tune's default), then the epoch's line of metrics.jsonl. Every checkpoint records the demos it was
trained and selected on (`seen`). An --out that holds a run is refused unless --resume or --overwrite.
"""
from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable, Sized
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import torch
from torch import nn
from torch.utils.data import DataLoader, Dataset

from workbench.atomic import atomic_path, leftovers, write_text
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.lock import hold_folder
from workbench.machine import machine_record
from workbench.recorders.meta import DatasetMeta, collection_seed, data_renderer, data_resolution, dataset_fingerprint
from workbench.tasks import TASKS
from workbench.train import distributed
from workbench.train.checkpoint import SEEN, load_checkpoint, save_checkpoint, seen_record
from workbench.train.config import TrainConfig
from workbench.train.data import (
    Sample,
    check_demos,
    first_slots,
    refuse_leaks,
    require_views,
    select_demos,
    slots_per_stratum,
)
from workbench.train.ema import WeightAverage
from workbench.train.optim import make_optimizer, make_scheduler
from workbench.train.precision import grad_scaler
from workbench.train.profiles import Recipe, get_profile

# what a run leaves in its --out that a new run would lose (metrics.jsonl once it holds a line; done.json is
# reproduce's record of a finished run); config.json and an empty log alone are a run killed in its first epoch
RESULTS = ("last.pt", "best.pt", "metrics.jsonl", "done.json")
REPLACED = RESULTS + ("config.json",)           # and what a killed write left (atomic.leftovers)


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
        for n in [*REPLACED, *(p.name for p in leftovers(out))]:
            try:
                (out / n).unlink(missing_ok=True)
            except OSError as exc:                   # a folder of that name, a read-only file system
                raise WorkbenchError(f"{out / n}: cannot replace it ({exc.strerror or exc})") from None


def seen_demos(samples: list[Sample], fingerprint: str, seed: int | None, inherited: dict | None) -> dict:
    """The checkpoint's `seen`: every demo trained or selected on, and a fine-tune's source model's too (its
    weights learnt from them), each once."""
    pairs = [(d, k) for d, k in zip(inherited["digests"], inherited["keys"])] if inherited else []
    pairs += [(x.digest, x.key) for x in samples]
    return seen_record(fingerprint, seed, list(dict.fromkeys(pairs)))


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
    mcfg: Any                                        # the policy's config (msrnet's ModelConfig, bc's BCConfig, ...)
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
    algo: Algorithm | None = None                    # the policy's (open_session sets it)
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


def loader(ds: Dataset, batch: int, workers: int, gen: torch.Generator | None = None,
           sampler: distributed.RankShare | None = None) -> DataLoader:
    """Training order from `gen` (or a rank's share from `sampler`); a last batch of one sample is dropped in
    training (BatchNorm needs two)."""
    shuffled = gen is not None and sampler is None                 # RankShare orders (and drops) on its own
    n = len(cast(Sized, ds))
    drop = shuffled and n > batch and n % batch == 1
    return DataLoader(ds, batch_size=batch, shuffle=shuffled, generator=gen if shuffled else None, sampler=sampler,
                      drop_last=drop, num_workers=workers, persistent_workers=workers > 0)


def open_session(cfg: TrainConfig, recipe: Recipe, mcfg: Any, algo: Algorithm, model: nn.Module, dataset: Path,
                 demos: tuple[list[Sample], list[Sample]], loaders: tuple[DataLoader, DataLoader], gen: torch.Generator,
                 precision: str, device: torch.device, *, net: nn.Module | None = None, inherited: dict | None = None,
                 ranks: distributed.Ranks | None = None, sampler: distributed.RankShare | None = None) -> Session:
    """A policy's session from its parts: the optimiser and schedule over its model, the run's record (config.json),
    its `seen` demos, its precision's scaler and its compiled step, the same for every policy."""
    ranks = ranks or distributed.Ranks()
    train_s, valid_s = demos
    train_dl, valid_dl = loaders
    opt = make_optimizer(model, recipe)
    sched = make_scheduler(opt, recipe, recipe.epochs * len(train_dl))
    compiled = get_profile(cfg.profile).compile if cfg.compile is None else cfg.compile
    config = run_config(cfg, mcfg, recipe, dataset, precision, compiled, ranks.world, device)
    fingerprint = dataset_fingerprint(dataset)
    seen = seen_demos(train_s + valid_s, fingerprint, collection_seed(dataset), inherited)
    net = net or model
    return Session(cfg, recipe, mcfg, device, model, net, opt, sched, train_s, valid_s, train_dl, valid_dl, gen, fingerprint,
                   Path(cfg.out), config, seen, ranks=ranks, sampler=sampler, precision=precision,
                   scaler=grad_scaler(precision, device), step_net=compile_model(net) if compiled else net, algo=algo)


def dataset_path(cfg: TrainConfig) -> Path:
    """The run's dataset, absolute where it exists (the record names it so)."""
    return Path(cfg.dataset).resolve() if Path(cfg.dataset).exists() else Path(cfg.dataset)


def run_config(cfg: TrainConfig, mcfg: Any, recipe: Recipe, dataset: Path, precision: str, compiled: bool,
               processes: int, device: torch.device | None = None) -> dict:
    """What a run records of itself (config.json, every checkpoint's `config`): the model's config, the run's options
    as resolved, the recipe and the profile, which `restore` compares a resume against (resume_refusal); and the
    machine it runs on (workbench/machine.py), which it does not: a resume elsewhere records its own."""
    return {"model": mcfg.to_dict(),
            "train": cfg.to_dict() | {"dataset": str(dataset), "data_resolution": data_resolution(dataset),
                                      "data_renderer": data_renderer(dataset),
                                      "precision": precision, "compile": compiled},
            "recipe": recipe.to_dict(), "profile": get_profile(cfg.profile).to_dict(), "processes": processes,
            "machine": machine_record(device, precision)}


def compile_model(net: nn.Module) -> nn.Module:
    """The training step's model through torch.compile (inductor): BatchNorm, ReLU and the casts fused around each
    convolution. Validation runs the eager model (one graph to compile, not two), on the same weights."""
    return cast(nn.Module, torch.compile(net))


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


def choose_demos(cfg: TrainConfig, mcfg: Any, dataset: Path) -> tuple[list[Sample], list[Sample]]:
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


def parallel(model: nn.Module, ranks: distributed.Ranks, device: torch.device) -> tuple[nn.Module, nn.Module]:
    """(the model, what the batches go through): under DDP its wrapper, with BatchNorm synchronised on GPUs."""
    if not ranks.active:
        return model, model
    if device.type == "cuda":
        model = nn.SyncBatchNorm.convert_sync_batchnorm(model)     # the same parameter names
    # the feature branch's classifier head is never used (MSRnet's design): DDP must be told
    net = nn.parallel.DistributedDataParallel(model, device_ids=[device.index] if device.type == "cuda" else None,
                                              find_unused_parameters=True)
    return model, net


# what a resumed run must share with the run that wrote last.pt (never the machine: a resume may run elsewhere)
RESUME_KEYS = {"model": None, "recipe": None, "train": ("variant", "backbone", "task", "scenes", "profile", "seed",
                                                        "pretrained", "init_from", "loss", "demos_per_task")}


def resume_refusal(mine: dict, theirs: dict) -> str | None:
    """Why a run configured as `mine` may not go on from a checkpoint whose config is `theirs` (the first of
    RESUME_KEYS that differs), or None."""
    for key, sub in RESUME_KEYS.items():
        mine_v, theirs_v = mine[key], theirs.get(key, {})
        if key == "recipe":
            theirs_v = Recipe.completed(theirs_v)
        names = sub or sorted(set(mine_v) | set(theirs_v))
        diff = [n for n in names if mine_v.get(n) != theirs_v.get(n)]
        if diff:
            n = diff[0]
            return f"was made with {key} {n}={theirs_v.get(n)!r}, this run asks {mine_v.get(n)!r}"
    return None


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
    if (why := resume_refusal(s.config, ck["config"])) is not None:
        raise WorkbenchError(f"{last}: {why}; cannot resume (pick another --out)")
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
        with atomic_path(out / "best.pt") as tmp:
            shutil.copyfile(out / "last.pt", tmp)      # the same payload save() writes to both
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
    write_text(path, "".join(x + "\n" for x in kept))


def weights_finite_state(state: dict[str, torch.Tensor]) -> bool:
    return all(bool(torch.isfinite(p).all()) for p in state.values() if p.is_floating_point())


def weights_finite(model: nn.Module) -> bool:
    return weights_finite_state(model.state_dict())


def save(s: Session, epoch: int, metrics: dict, record: dict) -> None:
    """`last.pt` every epoch, then `best.pt` at a new best validation (every epoch with select="last"); both
    atomically, by rank 0 alone (every rank keeps the same `best`, since all see the same gathered validation).
    last.pt first and its `improved` and `record` let a resume mend whatever a kill cut short (mend_after_kill)."""
    improved = s.recipe.select == "last" or cast(Algorithm, s.algo).better(metrics, s.best)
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


def build(cfg: TrainConfig) -> Session:
    """The run's session, built by the policy that trains its --variant (workbench/policies): every option and every
    demo to be read checked, the model, loaders, optimiser and schedule made."""
    from workbench.policies import POLICIES

    return POLICIES.for_variant(cfg.variant).session(cfg)


def train(cfg: TrainConfig, progress: bool = True) -> dict:
    """Train one model (holding its --out against a second run); returns the best validation metrics and timings.
    Under torchrun (or `--nproc`) every rank calls this; rank 0 holds the folder and writes."""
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

    algo = cast(Algorithm, s.algo)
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
            "recipe": s.recipe.to_dict(), "precision": s.precision, "model": s.config["model"]}
