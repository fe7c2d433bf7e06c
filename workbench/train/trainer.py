"""`workbench train`: SGD on mask/train, model selection on mask/valid (mask/test is never read).

Validation reports the paper's rates: Rea-rate (task accuracy) and Pre-rate(4.5) (TCP through FK
within 4.5 cm of the target, with the task's height rule). The checkpoint is written at the end of every
epoch (`last.pt`, for --resume) and at every new best validation (`best.pt`; every epoch under select="last",
a fine-tune's default), then the epoch's line of metrics.jsonl. Every checkpoint records the demos it was
trained and selected on (`seen`). An --out that holds a run is refused unless --resume or --overwrite.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader

from workbench.arm import load_arm, tcp_positions
from workbench.cameras import DEFAULT_CAMERAS
from workbench.device import fast_layout, pick_device
from workbench.errors import WorkbenchError
from workbench.jsonio import write_json
from workbench.lock import hold_folder
from workbench.models.backbones import load_imagenet, transfer
from workbench.models.msrnet import ModelConfig, MSRnet
from workbench.recorders.hdf5 import env_kwargs, open_dataset, read_header
from workbench.tasks import PAPER_RADII_CM, TASK_NAMES, get_task
from workbench.train import distributed
from workbench.train.augment import epoch_generator, paste_clutter
from workbench.train.checkpoint import SEEN, load_checkpoint, save_checkpoint, seen_record
from workbench.train.data import (
    CMDataset,
    Sample,
    check_demos,
    collection_seed,
    first_slots,
    refuse_leaks,
    require_views,
    select_demos,
    slots_per_stratum,
)
from workbench.train.loss import LossConfig, combined_loss, denormalise
from workbench.train.optim import make_optimizer, make_scheduler
from workbench.train.predict import predict
from workbench.train.profiles import Recipe, get_profile

TASKS = TASK_NAMES
# what a run leaves in its --out that a new run would lose (metrics.jsonl once it holds a line; done.json is
# reproduce's record of a finished run); config.json and an empty log alone are a run killed in its first epoch
RESULTS = ("last.pt", "best.pt", "metrics.jsonl", "done.json")
REPLACED = RESULTS + ("config.json", "last.pt.tmp", "best.pt.tmp", "config.json.tmp", "metrics.jsonl.tmp")


@dataclass
class TrainConfig:
    """One training run. Recipe fields left at None take the profile's value (see profiles.py)."""
    dataset: str
    out: str
    variant: str = "msrnet"
    backbone: str = "inception_v3"
    cameras: tuple[str, ...] = DEFAULT_CAMERAS       # the views the model fuses (agentview: the paper's)
    depth: bool = False                              # RGB-D views
    fusion: str = "concat"                           # how several views are joined (models/fusion.py)
    task: str | None = None
    scenes: str = "all"
    profile: str = "cpu"
    epochs: int | None = None
    batch_size: int | None = None
    lr: float | None = None
    optimizer: str | None = None
    schedule: str | None = None
    warmup: float | None = None
    momentum: float | None = None
    weight_decay: float | None = None
    backbone_lr_scale: float | None = None
    init_std: float | None = None
    bn_recalibrate: bool | None = None
    clutter: float | None = None
    select: str | None = None
    seed: int = 0
    pretrained: str | None = None
    init_from: str | None = None
    resume: bool = False
    overwrite: bool = False           # replace the run in `out` (its RESULTS and config) instead of refusing
    device: str = "auto"
    loader_workers: int = 0
    stop_after: int | None = None     # end this run after N more epochs (time-sliced jobs; --resume goes on)
    demos_per_task: int | None = None  # train on the first N slots of each (task, scene) only (data scaling)
    loss: LossConfig = field(default_factory=LossConfig)

    def recipe(self) -> Recipe:
        """The profile's recipe with this run's overrides, checked."""
        r = get_profile(self.profile).recipe.override(
            optimizer=self.optimizer, lr=self.lr, schedule=self.schedule, warmup=self.warmup,
            momentum=self.momentum, weight_decay=self.weight_decay, batch_size=self.batch_size,
            backbone_lr_scale=self.backbone_lr_scale, init_std=self.init_std, epochs=self.epochs,
            bn_recalibrate=self.bn_recalibrate, clutter=self.clutter,
            select=self.select or ("last" if self.init_from else None))   # a fine-tune: see FINETUNE_LR_SCALE
        r.validate()
        return r

    def to_dict(self) -> dict:
        d = asdict(self)
        d["loss"] = self.loss.to_dict()
        return d


def data_resolution(path: Path) -> list[int] | None:
    """The (W, H) a dataset's frames were recorded at (the loader resizes them to the profile's input)."""
    with open_dataset(path) as f:
        res = env_kwargs(read_header(f)).get("resolution")
    return list(res) if isinstance(res, list) else None


def dataset_fingerprint(path: Path) -> str:
    """Changes when the data change: the header, every mask's demo list and every demo's content, known by its
    stored digest (`demo_identity`: attributes only, no data read, so it stays cheap on a 420-demo file). Labels
    edited and digests recomputed give another fingerprint, and `--resume` refuses the changed file."""
    from workbench.recorders.hdf5 import READ_ERRORS, demo_identity, mask_names, unreadable

    with open_dataset(path) as f:
        h = hashlib.sha256(json.dumps(read_header(f), sort_keys=True, default=str).encode())
        name = "its masks"
        try:
            for k in sorted(f["mask"]) if "mask" in f else []:
                h.update(f"\0mask/{k}\0{','.join(mask_names(f, k))}".encode())
            for name in sorted(f["data"]):
                h.update(f"\0{name}\0{demo_identity(f['data'][name])}".encode())
        except READ_ERRORS as exc:
            raise unreadable(path, name, exc) from None
    return h.hexdigest()[:16]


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
    if cfg.task is not None and cfg.variant != "task-specific":
        raise WorkbenchError(f"--task {cfg.task} is for --variant task-specific; {cfg.variant} learns every task "
                             f"(pass --variant task-specific --task {cfg.task} for a model of that task alone)")


def seen_demos(samples: list[Sample], fingerprint: str, seed: int | None, inherited: dict | None) -> dict:
    """The checkpoint's `seen`: every demo trained or selected on, and a fine-tune's source model's too (its
    weights learnt from them), each once."""
    pairs = [(d, k) for d, k in zip(inherited["digests"], inherited["keys"])] if inherited else []
    pairs += [(x.digest, x.key) for x in samples]
    return seen_record(fingerprint, seed, list(dict.fromkeys(pairs)))


def model_config(cfg: TrainConfig, recipe: Recipe | None = None) -> ModelConfig:
    prof = get_profile(cfg.profile)
    recipe = recipe or cfg.recipe()
    arm = load_arm()
    return ModelConfig(variant=cfg.variant, backbone=cfg.backbone, width=prof.width, input_size=prof.input_size,
                       tasks=TASKS, joints=arm.names, joint_low=tuple(arm.lower.tolist()),
                       joint_high=tuple(arm.upper.tolist()), task=cfg.task if cfg.variant == "task-specific" else None,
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


def validation_metrics(pred: dict, samples, loss_cfg: LossConfig) -> dict:
    """Rea-rate, Pre-rate(4.5) and Pre-rate(2.25) (through FK), and the prediction loss."""
    q = denormalise(torch.from_numpy(pred["joints"]).double())
    tcp = tcp_positions(q).numpy()
    scored = [get_task(s.task).score(tcp[i], s.target_xyz, s.height_ref, PAPER_RADII_CM)[1]
              for i, s in enumerate(samples)]
    ok = {r: [x[r] for x in scored] for r in ("4.5", "2.25")}
    mu = np.asarray(loss_cfg.mu)
    pred_loss = float((((pred["joints"] - pred["true_joints"]) ** 2) * mu).sum(axis=1).mean())
    rea = None
    if pred["logits"] is not None:
        rea = float((pred["logits"].argmax(axis=1) == pred["true_task"]).mean())
    return {"n": len(samples), "pre_rate_4.5": float(np.mean(ok["4.5"])), "pre_rate_2.25": float(np.mean(ok["2.25"])),
            "rea_rate": rea, "prediction_loss": pred_loss}


def _better(m: dict, best: dict | None) -> bool:
    """Validation Pre-rate(4.5), ties broken by the prediction loss (the recipe's select="best")."""
    if best is None:
        return True
    return (m["pre_rate_4.5"], -m["prediction_loss"]) > (best["pre_rate_4.5"], -best["prediction_loss"])


class NonFinite(Exception):
    """The loss or the weights stopped being finite numbers."""


@dataclass
class Session:
    """Everything one training run holds between its steps (build, restore, epochs, save)."""
    cfg: TrainConfig
    recipe: Recipe
    mcfg: ModelConfig
    device: torch.device
    model: MSRnet
    opt: torch.optim.Optimizer
    sched: object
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
    net: nn.Module | None = None        # what the batches go through: the model, or its DDP wrapper
    sampler: distributed.RankShare | None = None

    def __post_init__(self) -> None:
        self.net = self.net or self.model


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
    prof = get_profile(cfg.profile)
    recipe = cfg.recipe()
    cfg.loss.validate()
    mcfg = model_config(cfg, recipe)
    mcfg.validate()
    refuse_task_option(cfg)
    if not 0 <= cfg.seed < 2**63:
        raise WorkbenchError(f"--seed must be in [0, 2**63), got {cfg.seed}")
    dataset = Path(cfg.dataset).resolve() if Path(cfg.dataset).exists() else Path(cfg.dataset)
    task_filter = cfg.task if cfg.variant == "task-specific" else None
    require_views(dataset, mcfg.cameras, mcfg.depth)
    train_s = select_demos(dataset, "train", cfg.scenes, task_filter)
    valid_s = select_demos(dataset, "valid", cfg.scenes, task_filter)
    refuse_leaks(dataset)                              # after the demos' structure: a file that is none is said so
    if cfg.demos_per_task is not None:
        held = slots_per_stratum(dataset, cfg.scenes)
        short = {k: v for k, v in held.items() if v < cfg.demos_per_task and (task_filter in (None, k[0]))}
        if short:
            (task, scene), n = next(iter(short.items()))
            raise WorkbenchError(f"{dataset}: holds {n} {scene} demos of {task}, fewer than --demos-per-task "
                                 f"{cfg.demos_per_task}")
        train_s = first_slots(train_s, cfg.demos_per_task)   # validation stays whole: one yardstick for every size
    if len(train_s) < 2:
        raise WorkbenchError(f"{dataset}: {len(train_s)} training demos for scenes={cfg.scenes} task={task_filter};"
                             " at least 2 are needed")
    if not valid_s:
        raise WorkbenchError(f"{dataset}: no validation demos for scenes={cfg.scenes} task={task_filter}")
    check_demos(dataset, train_s + valid_s, mcfg.cameras, mcfg.depth)
    ranks = distributed.from_environment()
    if recipe.batch_size % ranks.world or recipe.batch_size // ranks.world < 2:
        raise WorkbenchError(f"--batch-size {recipe.batch_size} does not share out among {ranks.world} processes "
                             "(a multiple of the process count, at least 2 each)")
    device = distributed.start(ranks, pick_device(cfg.device))
    torch.manual_seed(cfg.seed)
    model = fast_layout(MSRnet(mcfg).to(device))
    if cfg.pretrained:
        load_pretrained(model, Path(cfg.pretrained))
    inherited = None
    if cfg.init_from:
        src = load_checkpoint(Path(cfg.init_from))
        if ModelConfig.from_dict(src["config"]["model"]) != mcfg:
            raise WorkbenchError(f"{cfg.init_from}: its model ({src['config']['model'].get('variant')}, "
                                 f"{src['config']['model'].get('backbone')}) differs from this run's")
        model.load_state_dict(src["model"])
        inherited = src.get(SEEN)
    gen = torch.Generator().manual_seed(cfg.seed)         # the shuffle order; saved so a resume sees the same batches
    views = {"cameras": mcfg.cameras, "depth": mcfg.depth}
    train_ds = CMDataset(dataset, train_s, TASKS, mcfg.input_size, cache=prof.cache_images, **views)
    valid_ds = CMDataset(dataset, valid_s, TASKS, mcfg.input_size, cache=prof.cache_images, **views)
    sampler = None
    if ranks.active:
        sampler = distributed.RankShare(len(train_ds), gen, recipe.batch_size, ranks)
        valid_ds = CMDataset(dataset, valid_s[ranks.rank::ranks.world], TASKS, mcfg.input_size,
                             cache=prof.cache_images, **views)
    train_dl = _loader(train_ds, recipe.batch_size // ranks.world, cfg.loader_workers, gen, sampler)
    valid_dl = _loader(valid_ds, max(recipe.batch_size, 16), cfg.loader_workers)
    net = model
    if ranks.active:
        if device.type == "cuda":
            model = nn.SyncBatchNorm.convert_sync_batchnorm(model)     # the same parameter names
        # the feature branch's classifier head is never used (MSRnet's design): DDP must be told
        net = nn.parallel.DistributedDataParallel(model, device_ids=[device.index] if device.type == "cuda" else None,
                                                  find_unused_parameters=True)
    opt = make_optimizer(model, recipe)
    sched = make_scheduler(opt, recipe, recipe.epochs * len(train_dl))
    config = {"model": mcfg.to_dict(),
              "train": cfg.to_dict() | {"dataset": str(dataset), "data_resolution": data_resolution(dataset)},
              "recipe": recipe.to_dict(), "profile": prof.to_dict(), "processes": ranks.world}
    fingerprint = dataset_fingerprint(dataset)
    seen = seen_demos(train_s + valid_s, fingerprint, collection_seed(dataset), inherited)
    return Session(cfg, recipe, mcfg, device, model, opt, sched, train_s, valid_s, train_dl, valid_dl, gen,
                   fingerprint, Path(cfg.out), config, seen, ranks=ranks, net=net, sampler=sampler)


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
    if ck.get("dataset", {}).get("fingerprint") != s.fingerprint:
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
    s.model.load_state_dict(ck["model"])
    s.opt.load_state_dict(ck["optimizer"])
    s.sched.load_state_dict(ck["scheduler"])
    torch.set_rng_state(ck["rng"])
    s.gen.set_state(ck["loader_rng"])
    s.start_epoch, s.best = int(ck["epoch"]), ck.get("best_metrics")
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
    terms = combined_loss(s.net(x), j, t, s.cfg.loss)
    if not distributed.all_finite(terms["total"], s.ranks):
        raise NonFinite(f"loss {float(terms['total'].detach())}")
    s.opt.zero_grad(set_to_none=True)
    terms["total"].backward()
    s.opt.step()
    s.sched.step()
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
def recalibrate_batchnorm(model: nn.Module, loader: DataLoader, device: torch.device) -> None:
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
        model(x.to(device))
    for m, mom in zip(bns, saved):
        m.momentum = mom


def validate(s: Session) -> dict:
    if s.recipe.bn_recalibrate:
        ds = s.train_dl.dataset
        batches = DataLoader(ds, batch_size=min(s.recipe.batch_size, len(ds)), shuffle=False,
                             drop_last=len(ds) > s.recipe.batch_size)   # equal batches: each counts the same
        recalibrate_batchnorm(s.model, batches, s.device)
    pred = distributed.gather_predictions(predict(s.model, s.valid_dl, s.device), s.ranks)
    return validation_metrics(pred, s.valid_s, s.cfg.loss)


def weights_finite_state(state: dict[str, torch.Tensor]) -> bool:
    return all(bool(torch.isfinite(p).all()) for p in state.values() if p.is_floating_point())


def weights_finite(model: nn.Module) -> bool:
    return weights_finite_state(model.state_dict())


def save(s: Session, epoch: int, metrics: dict, record: dict) -> None:
    """`last.pt` every epoch, then `best.pt` at a new best validation (every epoch with select="last"); both
    atomically, by rank 0 alone (every rank keeps the same `best`, since all see the same gathered validation).
    last.pt first and its `improved` and `record` let a resume mend whatever a kill cut short (mend_after_kill)."""
    improved = s.recipe.select == "last" or _better(metrics, s.best)
    if improved:
        s.best = metrics
    if not s.ranks.main:
        return
    payload = {"model": s.model.state_dict(), "config": s.config,
               "dataset": {"path": s.config["train"]["dataset"], "fingerprint": s.fingerprint}, SEEN: s.seen,
               "epoch": epoch, "metrics": metrics, "optimizer": s.opt.state_dict(), "scheduler": s.sched.state_dict(),
               "rng": torch.get_rng_state(), "loader_rng": s.gen.get_state(), "best_metrics": s.best,
               "improved": improved, "record": record}
    save_checkpoint(s.out / "last.pt", payload)
    if improved:
        save_checkpoint(s.out / "best.pt", payload)


def write_config(s: Session) -> None:
    """The resolved configuration beside the run (robomimic's config.json), written atomically."""
    write_json(s.out / "config.json", s.config)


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

    restore(s)
    if s.ranks.main:
        write_config(s)
    epochs, steps = s.recipe.epochs, len(s.train_dl)
    history = []
    t0 = time.perf_counter()
    bar = tqdm(total=epochs * steps, initial=s.start_epoch * steps, disable=not progress, unit="batch",
               dynamic_ncols=True)
    last = epochs if cfg.stop_after is None else min(epochs, s.start_epoch + cfg.stop_after)
    try:
        with (open(s.out / "metrics.jsonl", "a") if s.ranks.main else open(os.devnull, "w")) as log:
            for epoch in range(s.start_epoch, last):
                try:
                    train_terms = run_epoch(s, bar, epoch)
                    if not weights_finite(s.model):
                        raise NonFinite("weights")
                except NonFinite as exc:
                    raise WorkbenchError(f"training turned non-finite ({exc}) in epoch {epoch + 1}; stopped, "
                                         f"{_kept(s, epoch)} (the demos were checked: try a lower --lr)") from None
                metrics = validate(s)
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
                bar.set_postfix(loss=f"{train_terms['total']:.3f}", pre45=f"{metrics['pre_rate_4.5']:.2f}",
                                rea="-" if metrics["rea_rate"] is None else f"{metrics['rea_rate']:.2f}")
    finally:
        bar.close()
    return {"best": s.best, "epochs": epochs, "wall_s": time.perf_counter() - t0, "out": str(s.out),
            "train_demos": len(s.train_s), "valid_demos": len(s.valid_s), "history": history,
            "recipe": s.recipe.to_dict()}
