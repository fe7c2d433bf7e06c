"""Data-parallel training with torch.distributed: gloo on CPU, NCCL on GPU, one process per rank.

Launched by `torchrun` (RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR and MASTER_PORT in the environment) or by
`workbench train --nproc N`, which starts N such processes on this machine. Each rank trains on its share of
every global batch of the single-process order (`RankShare`: the run's seeded generator, so `--resume` and
the batches are those of one process), DDP averages the gradients, validation
predictions are gathered from all ranks, and rank 0 alone writes checkpoints and logs. On a GPU BatchNorm is
synchronised (SyncBatchNorm: the same parameter names); on a CPU torch has no SyncBatchNorm, so each rank
normalises over its own share of the batch, which is why one and two processes agree only to a tolerance.
"""
from __future__ import annotations

import os
import socket
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist

from workbench.device import available_cores
from workbench.errors import WorkbenchError, first_line


@dataclass(frozen=True)
class Ranks:
    rank: int = 0
    world: int = 1
    local_rank: int = 0

    @property
    def active(self) -> bool:
        return self.world > 1

    @property
    def main(self) -> bool:
        return self.rank == 0


def from_environment() -> Ranks:
    """This process's place in the job, from torchrun's variables (none: a single process)."""
    try:
        world = int(os.environ.get("WORLD_SIZE", "1"))
        rank, local = int(os.environ.get("RANK", "0")), int(os.environ.get("LOCAL_RANK", "0"))
    except ValueError:
        raise WorkbenchError("RANK, WORLD_SIZE and LOCAL_RANK must be integers (as torchrun sets them)") from None
    if world < 1 or not 0 <= rank < world:
        raise WorkbenchError(f"RANK {rank} is not within WORLD_SIZE {world}")
    return Ranks(rank, world, local)


def start(ranks: Ranks, device: torch.device) -> torch.device:
    """Join the process group (once) and return this rank's device."""
    if not ranks.active:
        return device
    if device.type == "cuda":
        device = torch.device("cuda", ranks.local_rank)
        torch.cuda.set_device(device)
    if not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo", rank=ranks.rank,
                                world_size=ranks.world)
    return device


def stop(ranks: Ranks) -> None:
    if ranks.active and dist.is_initialized():
        dist.destroy_process_group()


def all_finite(loss: torch.Tensor, ranks: Ranks) -> bool:
    """True when every rank's loss is finite: all ranks stop together (one alone would leave the rest waiting)."""
    ok = torch.tensor([float(torch.isfinite(loss.detach()).all())])
    if ranks.active:
        dist.all_reduce(ok, op=dist.ReduceOp.MIN)
    return bool(ok.item() > 0)


def mean_over_ranks(sums: dict[str, float], n: int, ranks: Ranks) -> dict[str, float]:
    """Sample-weighted means of per-rank sums: every rank gets the whole batch's figures."""
    keys = sorted(sums)
    if not ranks.active:
        return {k: sums[k] / n for k in keys}
    t = torch.tensor([sums[k] for k in keys] + [float(n)], dtype=torch.float64)
    dist.all_reduce(t)
    return {k: float(t[i] / t[-1]) for i, k in enumerate(keys)}


def gather_predictions(pred: dict, ranks: Ranks) -> dict:
    """Rank r predicted samples r, r + W, r + 2W, ...: put every rank's back in the samples' order."""
    if not ranks.active:
        return pred
    parts: list = [None] * ranks.world
    dist.all_gather_object(parts, pred)
    out: dict[str, np.ndarray | None] = {}
    for key in pred:
        if pred[key] is None:
            out[key] = None
            continue
        total = sum(len(p[key]) for p in parts)
        merged = np.empty((total, *pred[key].shape[1:]), dtype=pred[key].dtype)
        for r, p in enumerate(parts):
            merged[r::ranks.world] = p[key]
        out[key] = merged
    return out


class RankShare(torch.utils.data.Sampler):
    """The single-process training order (a permutation per epoch from the run's generator, cut into global
    batches), of which this rank takes an equal share of every batch. A short last batch is shared out equally
    when each share holds at least 2 (BatchNorm), else dropped."""

    def __init__(self, n: int, gen: torch.Generator, batch: int, ranks: Ranks):
        self.n, self.gen, self.batch, self.ranks = n, gen, batch, ranks
        self.share = batch // ranks.world
        rest = (n % batch) // ranks.world
        self.rest_share = rest if rest >= 2 else 0

    def __len__(self) -> int:
        return (self.n // self.batch) * self.share + self.rest_share

    def __iter__(self):
        perm = torch.randperm(self.n, generator=self.gen).tolist()
        r, out = self.ranks.rank, []
        for i in range(self.n // self.batch):
            start = i * self.batch + r * self.share
            out += perm[start:start + self.share]
        if self.rest_share:
            start = (self.n // self.batch) * self.batch + r * self.rest_share
            out += perm[start:start + self.rest_share]
        return iter(out)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _rank_main(rank: int, nproc: int, port: int, threads: int, folder: str, fn, args) -> None:
    """One spawned rank: torchrun's variables, its threads, and its error (if any) left in `folder`."""
    import sys

    os.environ.update(RANK=str(rank), WORLD_SIZE=str(nproc), LOCAL_RANK=str(rank), MASTER_ADDR="127.0.0.1",
                      MASTER_PORT=str(port))
    torch.set_num_threads(threads)
    try:
        result = fn(*args)
        if rank == 0:
            torch.save(result, Path(folder) / "result.pt")
    except WorkbenchError as exc:
        (Path(folder) / f"error_{rank}.txt").write_text(str(exc))
        sys.exit(2)
    except Exception as exc:                   # noqa: BLE001 - said in one line by the parent
        (Path(folder) / f"error_{rank}.txt").write_text(f"rank {rank}: {type(exc).__name__}: {first_line(exc)}")
        sys.exit(3)


def spawn(nproc: int, fn, *args):
    """Run `fn(*args)` in `nproc` ranks on this machine (threads shared out among them); rank 0's result."""
    import logging

    import torch.multiprocessing as tmp

    logging.getLogger("torch.multiprocessing.spawn").setLevel(logging.ERROR)   # its "terminating" notes
    threads = max(1, available_cores() // nproc)
    with tempfile.TemporaryDirectory(prefix="workbench-ddp-") as folder:
        try:
            tmp.start_processes(_rank_main, args=(nproc, free_port(), threads, folder, fn, args), nprocs=nproc,
                                join=True, start_method="spawn")
        except tmp.ProcessExitedException:
            pass
        except tmp.ProcessRaisedException as exc:
            raise WorkbenchError(f"a training rank failed: {str(exc).strip().splitlines()[-1]}") from None
        errors = sorted(Path(folder).glob("error_*.txt"))
        if errors:
            raise WorkbenchError(errors[0].read_text().strip())
        result = Path(folder) / "result.pt"
        if not result.exists():
            raise WorkbenchError("a training rank died without a word (killed? out of memory?)")
        return torch.load(result, weights_only=True)         # plain data only, as every load in the workbench
