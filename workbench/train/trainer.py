"""`workbench train`: SGD on mask/train, model selection on mask/valid (mask/test is never read).

Validation reports the paper's rates: Rea-rate (task accuracy) and Pre-rate(4.5) (TCP through FK
within 4.5 cm of the target, with the task's height rule). The checkpoint is written at every new
best validation (`best.pt`) and at the end of every epoch (`last.pt`, for --resume).
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from analysis.criteria import score
from recorders.hdf5 import open_dataset, read_header
from workbench.arm import load_arm, tcp_positions
from workbench.errors import WorkbenchError
from workbench.models.backbones import load_imagenet, transfer
from workbench.models.msrnet import MSRnet, ModelConfig
from workbench.train.checkpoint import load_checkpoint, save_checkpoint
from workbench.train.data import CMDataset, select_demos
from workbench.train.loss import LossConfig, combined_loss, denormalise
from workbench.train.profiles import get_profile

TASKS = ("pour", "take_spoon", "stir")


@dataclass
class TrainConfig:
    dataset: str
    out: str
    variant: str = "msrnet"
    backbone: str = "inception_v3"
    task: str | None = None
    scenes: str = "all"
    profile: str = "cpu"
    epochs: int | None = None
    batch_size: int = 10
    lr: float | None = None
    seed: int = 0
    pretrained: str | None = None
    init_from: str | None = None
    resume: bool = False
    device: str = "auto"
    loader_workers: int = 0
    init_std: float = 0.01            # std of the new layers' N(0, std) init (the paper's 0.01)
    stop_after: int | None = None     # end this run after N more epochs (time-sliced jobs; --resume goes on)
    loss: LossConfig = field(default_factory=LossConfig)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["loss"] = self.loss.to_dict()
        return d


def dataset_fingerprint(path: Path) -> str:
    """Changes when the data change: the header and every mask's demo list."""
    with open_dataset(path) as f:
        h = hashlib.sha256(json.dumps(read_header(f), sort_keys=True, default=str).encode())
        if "mask" in f:
            for k in sorted(f["mask"]):
                h.update(k.encode() + b"".join(f["mask"][k][()]))
    return h.hexdigest()[:16]


def pick_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        dev = torch.device(name)
    except RuntimeError:
        raise WorkbenchError(f"unknown device {name!r}") from None
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise WorkbenchError("--device cuda asked for, but torch sees no CUDA device")
    return dev


def model_config(cfg: TrainConfig) -> ModelConfig:
    prof = get_profile(cfg.profile)
    arm = load_arm()
    return ModelConfig(variant=cfg.variant, backbone=cfg.backbone, width=prof.width, input_size=prof.input_size,
                       tasks=TASKS, joints=arm.names, joint_low=tuple(arm.lower.tolist()),
                       joint_high=tuple(arm.upper.tolist()), task=cfg.task if cfg.variant == "task-specific" else None,
                       init_std=cfg.init_std)


def load_pretrained(model: MSRnet, path: Path) -> int:
    """ImageNet weights (a torchvision file, checked strictly) into every branch of the model."""
    state = load_imagenet(model.cfg.backbone, path)
    if model.cfg.width != 1.0:
        raise WorkbenchError(f"--pretrained needs width 1 (the paper profile); this profile has width {model.cfg.width}")
    n = transfer(model.feature_branch, state)
    if model.reasoning:
        n += transfer(model.reasoning_branch, state)
    return n


@torch.no_grad()
def predict(model: MSRnet, loader: DataLoader, device: torch.device) -> dict[str, np.ndarray]:
    model.eval()
    joints, logits, true_j, true_t = [], [], [], []
    for x, j, t in loader:
        out = model(x.to(device))
        joints.append(out["joints"].cpu())
        if out["task_logits"] is not None:
            logits.append(out["task_logits"].cpu())
        true_j.append(j)
        true_t.append(t)
    return {"joints": torch.cat(joints).numpy(), "logits": torch.cat(logits).numpy() if logits else None,
            "true_joints": torch.cat(true_j).numpy(), "true_task": torch.cat(true_t).numpy()}


def validation_metrics(pred: dict, samples, loss_cfg: LossConfig) -> dict:
    """Rea-rate, Pre-rate(4.5) and Pre-rate(2.25) (through FK), and the prediction loss."""
    q = denormalise(torch.from_numpy(pred["joints"]).double())
    tcp = tcp_positions(q).numpy()
    scored = [score(s.task, tcp[i], s.target_xyz, s.height_ref, (4.5, 2.25))[1] for i, s in enumerate(samples)]
    ok = {r: [x[r] for x in scored] for r in ("4.5", "2.25")}
    mu = np.asarray(loss_cfg.mu)
    pred_loss = float((((pred["joints"] - pred["true_joints"]) ** 2) * mu).sum(axis=1).mean())
    rea = None
    if pred["logits"] is not None:
        rea = float((pred["logits"].argmax(axis=1) == pred["true_task"]).mean())
    return {"n": len(samples), "pre_rate_4.5": float(np.mean(ok["4.5"])), "pre_rate_2.25": float(np.mean(ok["2.25"])),
            "rea_rate": rea, "prediction_loss": pred_loss}


def _better(m: dict, best: dict | None) -> bool:
    if best is None:
        return True
    return (m["pre_rate_4.5"], -m["prediction_loss"]) > (best["pre_rate_4.5"], -best["prediction_loss"])


def train(cfg: TrainConfig, progress: bool = True) -> dict:
    """Train one model; returns the best validation metrics and timings."""
    from tqdm import tqdm

    prof = get_profile(cfg.profile)
    cfg.loss.validate()
    mcfg = model_config(cfg)
    mcfg.validate()
    if cfg.batch_size < 1:
        raise WorkbenchError("--batch-size must be at least 1")
    epochs = cfg.epochs or prof.epochs
    lr = cfg.lr or prof.lr
    out = Path(cfg.out)
    dataset = Path(cfg.dataset)
    task_filter = cfg.task if cfg.variant == "task-specific" else None
    train_s = select_demos(dataset, "train", cfg.scenes, task_filter)
    valid_s = select_demos(dataset, "valid", cfg.scenes, task_filter)
    if not train_s:
        raise WorkbenchError(f"{dataset}: no training demos for scenes={cfg.scenes} task={task_filter}")
    if not valid_s:
        raise WorkbenchError(f"{dataset}: no validation demos for scenes={cfg.scenes} task={task_filter}")
    device = pick_device(cfg.device)
    torch.manual_seed(cfg.seed)
    model = MSRnet(mcfg).to(device)
    if cfg.pretrained:
        load_pretrained(model, Path(cfg.pretrained))
    if cfg.init_from:
        src = load_checkpoint(Path(cfg.init_from))
        if ModelConfig.from_dict(src["config"]["model"]) != mcfg:
            raise WorkbenchError(f"{cfg.init_from}: its model ({src['config']['model']['variant']}, "
                                 f"{src['config']['model']['backbone']}) differs from this run's")
        model.load_state_dict(src["model"])
    opt = torch.optim.SGD(model.parameters(), lr=lr, momentum=prof.momentum, weight_decay=prof.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs)
    fingerprint = dataset_fingerprint(dataset)
    start_epoch, best, history = 0, None, []
    gen = torch.Generator().manual_seed(cfg.seed)         # the shuffle order; saved so a resume sees the same batches
    out.mkdir(parents=True, exist_ok=True)
    if cfg.resume and (out / "last.pt").exists():
        ck = load_checkpoint(out / "last.pt")
        if ck["dataset"]["fingerprint"] != fingerprint:
            raise WorkbenchError(f"{out / 'last.pt'}: was trained on other data; cannot resume")
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optimizer"])
        sched.load_state_dict(ck["scheduler"])
        torch.set_rng_state(ck["rng"])
        gen.set_state(ck["loader_rng"])
        start_epoch, best = int(ck["epoch"]), ck.get("best_metrics")
    elif (out / "last.pt").exists() and not cfg.resume:
        raise WorkbenchError(f"{out}: holds a training run already; pass --resume to continue it or pick another --out")

    train_ds = CMDataset(dataset, train_s, TASKS, mcfg.input_size, cache=prof.cache_images)
    valid_ds = CMDataset(dataset, valid_s, TASKS, mcfg.input_size, cache=prof.cache_images)
    train_dl = DataLoader(train_ds, batch_size=cfg.batch_size, shuffle=True, generator=gen,
                          num_workers=cfg.loader_workers, persistent_workers=cfg.loader_workers > 0)
    valid_dl = DataLoader(valid_ds, batch_size=max(cfg.batch_size, 16), shuffle=False,
                          num_workers=cfg.loader_workers)
    log = open(out / "metrics.jsonl", "a")
    t0 = time.perf_counter()
    payload_config = {"model": mcfg.to_dict(), "train": cfg.to_dict(), "profile": asdict(prof)}
    bar = tqdm(total=epochs * len(train_dl), initial=start_epoch * len(train_dl), disable=not progress,
               unit="batch", dynamic_ncols=True)
    try:
        last = epochs if cfg.stop_after is None else min(epochs, start_epoch + cfg.stop_after)
        for epoch in range(start_epoch, last):
            model.train()
            sums: dict[str, float] = {}
            for x, j, t in train_dl:
                x, j, t = x.to(device), j.to(device), t.to(device)
                terms = combined_loss(model(x), j, t, cfg.loss)
                opt.zero_grad(set_to_none=True)
                terms["total"].backward()
                opt.step()
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + float(v.detach()) * len(x)
                bar.update(1)
                bar.set_postfix(loss=f"{float(terms['total'].detach()):.3f}")
            sched.step()
            train_terms = {k: v / len(train_ds) for k, v in sums.items()}
            metrics = validation_metrics(predict(model, valid_dl, device), valid_s, cfg.loss)
            record = {"epoch": epoch + 1, "lr": sched.get_last_lr()[0], "train": train_terms, "valid": metrics,
                      "elapsed_s": time.perf_counter() - t0}
            history.append(record)
            log.write(json.dumps(record) + "\n")
            log.flush()
            bar.set_postfix(loss=f"{train_terms['total']:.3f}", pre45=f"{metrics['pre_rate_4.5']:.2f}",
                            rea="-" if metrics["rea_rate"] is None else f"{metrics['rea_rate']:.2f}")
            payload = {"model": model.state_dict(), "config": payload_config,
                       "dataset": {"path": str(dataset), "fingerprint": fingerprint}, "epoch": epoch + 1,
                       "metrics": metrics, "optimizer": opt.state_dict(), "scheduler": sched.state_dict(),
                       "rng": torch.get_rng_state(), "loader_rng": gen.get_state()}
            if _better(metrics, best):
                best = metrics
                save_checkpoint(out / "best.pt", payload | {"best_metrics": best})
            save_checkpoint(out / "last.pt", payload | {"best_metrics": best})
    finally:
        bar.close()
        log.close()
    return {"best": best, "epochs": epochs, "wall_s": time.perf_counter() - t0, "out": str(out),
            "train_demos": len(train_s), "valid_demos": len(valid_s), "history": history}
