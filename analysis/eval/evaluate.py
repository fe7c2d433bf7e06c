"""`workbench evaluate`: predictions on a split, scored through differentiable FK, written as results.json.

Predicted joint angles go through the arm's batched pytorch-kinematics chain to the `tcp`; the
paper's criteria decide success at each radius; with --closed-loop PyBullet also drives the arm to the
predicted joints from the stored first state and the TCP that physics reached is scored beside it.

A rate is only held-out when the model never saw the demos: a checkpoint records the demos it was trained
and selected on (`seen`), and scoring any of them is refused unless asked for, then labelled. Everything that
could fail (the checkpoint, the output folder) is checked before the work, so a closed-loop run is never lost.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch.utils.data import DataLoader

from workbench.analysis.eval.results import check_out, provenance
from workbench.analysis.eval.scoring import assemble, check_radii, scored_rows
from workbench.device import pick_device
from workbench.errors import WorkbenchError
from workbench.machine import machine_record
from workbench.policies.checks import trained_precision
from workbench.policies.goal.predict import predict
from workbench.policies.loading import load_policy_model, policy_of
from workbench.recorders.meta import collection_seed, data_renderer, data_resolution, dataset_fingerprint
from workbench.render import mismatch
from workbench.train.checkpoint import SEEN, load_checkpoint, seen_flags_of, trained_renderer
from workbench.train.data import CMDataset, Sample, require_views, select_demos
from workbench.train.loss import denormalise
from workbench.train.precision import resolve_precision

SEEN_SPLITS = ("train", "valid")     # named as what the model learnt from or was selected on: labelled, never refused
def eval_precision(given: str | None, ck: dict, dev: torch.device) -> tuple[str, str | None]:
    """(the precision to predict at, a note where it is not the one asked for): `given` (already resolved), else
    the checkpoint's own, falling back to fp32 where `dev` cannot run it."""
    if given is not None:
        return given, None
    trained = trained_precision(ck)
    try:
        return resolve_precision(trained, dev), None
    except WorkbenchError:
        return "fp32", f"trained at {trained}, which {dev.type} cannot run: predicted at fp32"


def evaluate(checkpoint: Path, dataset: Path | None = None, split: str = "test", scenes: str = "all",
             radii: list[float] | None = None, closed_loop: bool = False, device: str = "auto",
             allow_seen: bool = False, out: Path | None = None, overwrite: bool = False,
             precision: str | None = None, allow_renderer_mismatch: bool = False) -> dict:
    """The results dict of `checkpoint` on a split of `dataset` (default: the one it names).

    Before any prediction: `out` (where the caller will write) is checked, and demos the checkpoint was trained or
    selected on are refused unless `allow_seen` (or the split is named train/valid); scored, they are labelled.
    `precision` (default: the one the checkpoint trained at, fp32 where this device cannot run that) is the
    forward's arithmetic; the weights are fp32 whatever trained them."""
    radii = check_radii(radii)
    dev = pick_device(device)
    if precision is not None:
        precision = resolve_precision(precision, dev)     # a bad value is one line before the checkpoint is read
    ck = load_checkpoint(checkpoint)
    precision, precision_note = eval_precision(precision, ck, dev)
    model = load_policy_model(ck, checkpoint, goal=True)
    dataset = Path(dataset or ck["dataset"]["path"])
    if out is not None:
        check_out(Path(out), provenance(checkpoint, dataset, split, scenes, radii), overwrite)
    own_task = model.cfg.own_task
    require_views(dataset, model.cfg.cameras, model.cfg.depth)
    other_renderer = mismatch(trained_renderer(ck), data_renderer(dataset), allow_renderer_mismatch)
    offered = select_demos(dataset, split, scenes, own_task)
    samples = [s for s in offered if s.task in model.cfg.tasks]
    left_out = {t: sum(s.task == t for s in offered) for t in sorted({s.task for s in offered} - set(model.cfg.tasks))}
    if not samples:
        raise WorkbenchError(f"{dataset}: no {split} demos for scenes={scenes} of the model's tasks "
                             f"({', '.join([own_task] if own_task else model.cfg.tasks)})")
    seen = seen_flags(ck, samples)
    if not allow_seen and split not in SEEN_SPLITS:
        refuse_seen(seen, ck, checkpoint, dataset)
    model.to(dev)
    w, h = model.cfg.input_size
    ds = CMDataset(dataset, samples, model.cfg.tasks, (w, h), cameras=tuple(model.cfg.cameras),
                   depth=model.cfg.depth)
    torch.manual_seed(0)
    pred = predict(model, DataLoader(ds, batch_size=16, shuffle=False), dev, precision)
    q = denormalise(torch.from_numpy(pred["joints"]).double()).numpy()
    check_finite_predictions(q, samples, checkpoint)
    pred_tasks: list[str | None] = ([model.cfg.tasks[int(i)] for i in pred["logits"].argmax(axis=1)] if pred["logits"] is not None
                                    else [None] * len(samples))
    reached = outcomes = None
    if closed_loop:
        from workbench.analysis.eval.closed_loop import drive_to

        reached, outcomes = drive_to(dataset, [s.demo for s in samples], q, pred_tasks)
    rows = scored_rows(samples, q, pred_tasks, radii, reached, outcomes)
    info = {"policy": policy_of(ck).name, "variant": model.cfg.variant, "backbone": getattr(model.cfg, "backbone", None),
            "task": model.cfg.task,
            "input_size": list(model.cfg.input_size), "width": model.cfg.width,
            "cameras": list(model.cfg.cameras), "depth": model.cfg.depth,
            "trained_on": ck["dataset"], "recipe": ck["config"].get("recipe"), "epoch": ck["epoch"],
            "precision": precision, "trained_precision": trained_precision(ck)}
    result = assemble(rows, dataset, split, scenes, radii, info, str(checkpoint))
    result["machine"] = machine_record(dev, precision)
    notes = label_seen(result, seen) + ([precision_note] if precision_note else [])
    if left_out:                          # a file with tasks the model has no class for: scored without them, said
        result["left_out_tasks"] = left_out
        notes.append(f"{sum(left_out.values())} demos of tasks the model was not trained on left out "
                     f"({', '.join(f'{t}: {n}' for t, n in left_out.items())}); rates are over its own tasks")
    trained_at, tested_at = ck["config"].get("train", {}).get("data_resolution"), data_resolution(dataset)
    if trained_at and tested_at and list(trained_at) != list(tested_at):
        notes.append(f"trained on frames of {trained_at[0]}x{trained_at[1]}, tested on {tested_at[0]}x"
                     f"{tested_at[1]}: both resized to the model's {info['input_size'][0]}x{info['input_size'][1]}")
    if other_renderer:                    # scored anyway, on frames another renderer drew: marked
        result["renderer_mismatch"] = other_renderer
        notes.append(f"trained on {other_renderer['trained']} frames, scored on {other_renderer['scored']} frames "
                     "(--allow-renderer-mismatch): out of distribution")
    if notes:
        result["notes"] = notes
    return result


# --- what the model saw in training ------------------------------------------------------------------------------
def seen_flags(ck: dict, samples: list[Sample]) -> list[bool] | None:
    """Per sample, whether the checkpoint was trained or selected on that demo: the same bytes (its digest) or the
    same scene at any resolution (its "<seed>/<task>/<scene>" key). None for a checkpoint from before the record."""
    seen = ck.get(SEEN)
    if seen is None:
        return None
    return seen_flags_of(seen, [(s.digest, s.key) for s in samples])


def refuse_seen(flags: list[bool] | None, ck: dict, checkpoint: Path, dataset: Path) -> None:
    """Training demos scored as held-out would report a rate the model has not earned: refused, in one line, with
    what to score instead."""
    if not flags or not any(flags):
        return
    n = sum(flags)
    seen = ck[SEEN]
    if dataset_fingerprint(dataset) == seen["fingerprint"]:
        why = " (this is its own training file)"
    elif seen["seed"] is not None and collection_seed(dataset) == seen["seed"]:
        why = f" (this file was collected with the training data's --seed {seen['seed']})"
    else:
        why = ""
    raise WorkbenchError(f"{dataset}: {n} of {len(flags)} demos to score were seen in training by {checkpoint}{why}; "
                         "score --split test of the training file, or a held-out file collected with another --seed "
                         "(`evaluate --allow-seen` scores them anyway, labelled as seen)")


def require_held_out(dataset: Path, test_dataset: Path) -> None:
    """A study's held-out set must hold no training demo: refused before any training, not found after it. The
    same file, or one collected with the training collection's --seed (whose demos are the same scenes), is not
    held out."""
    if dataset_fingerprint(test_dataset) == dataset_fingerprint(dataset):
        raise WorkbenchError(f"{test_dataset}: is the training collection itself, not a held-out set; give a file "
                             "collected with another --seed, or leave --test-dataset out and the study collects one")
    seed = collection_seed(dataset)
    if seed is not None and collection_seed(test_dataset) == seed:
        raise WorkbenchError(f"{test_dataset}: was collected with the training collection's --seed {seed}, so its "
                             "demos are training demos; collect the held-out set with another --seed")


def label_seen(result: dict, flags: list[bool] | None) -> list[str]:
    """Each sample's "seen" and the count, `seen_in_training` (None: cannot be told); returns the notes to print."""
    if flags is None:
        result["seen_in_training"] = None
        return ["this checkpoint predates the record of its training demos: whether any scored demo was seen in "
                "training cannot be checked"]
    for row, flag in zip(result["samples"], flags):
        row["seen"] = flag
    result["seen_in_training"] = sum(flags)
    return []


def check_finite_predictions(q: np.ndarray, samples: list[Sample], checkpoint: Path) -> None:
    """Finite weights can still overflow: a NaN joint has no TCP to score and no JSON to be written in."""
    bad = ~np.isfinite(q).all(axis=1)
    if bad.any():
        first = samples[int(np.flatnonzero(bad)[0])].demo
        raise WorkbenchError(f"{checkpoint}: predicts non-finite joints for {int(bad.sum())} of {len(q)} demos (first "
                             f"{first}); its weights overflow: retrain, or evaluate another checkpoint")
