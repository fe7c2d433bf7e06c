"""The behaviour-cloning loader: every recorded frame of every demo is a sample (frame t, the joint angles at t, the
task, and the chunk of actions t+1 .. t+K), read from the same HDF5 files, split masks and demo checks as MSRnet's.

Frame t pairs with action t+1: a demo's action 0 is the home pose the episode starts in, and the environment's
first observation is frame 0 (so a replay sends actions 1, 2, ...). A chunk that runs past the demo's end is
padded with its last action: the arm holds the pose the task ended in, as the scripted policies do.
"""
from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import torch
from torch.utils.data import Dataset

from workbench.arm import load_arm
from workbench.errors import WorkbenchError
from workbench.recorders.hdf5 import IMAGE_KEY
from workbench.recorders.reading import READ_ERRORS, open_dataset, unreadable
from workbench.train.data import OneFilePerProcess, Sample, normalise_pixels, resize_frame

JOINT_POS = "obs/joint_pos"


def chunk_targets(actions: np.ndarray, chunk: int) -> np.ndarray:
    """(T, 6) actions -> (T, chunk, 6): at frame t, actions t+1 .. t+chunk, the last action repeated past the end."""
    t = len(actions)
    index = np.minimum(np.arange(t)[:, None] + 1 + np.arange(chunk)[None, :], t - 1)
    return actions[index]


def frame_counts(path: Path, samples: list[Sample]) -> list[int]:
    """Each demo's number of frames, its actions, joint angles and frames checked to agree (shapes only)."""
    out = []
    with open_dataset(path) as f:
        for s in samples:
            try:
                g = f["data"][s.demo]
                why = _fault(g)
            except READ_ERRORS as exc:
                raise unreadable(path, s.demo, exc) from None
            if why:
                raise WorkbenchError(f"{path}: {s.demo} {why}; behaviour cloning needs whole trajectories")
            out.append(int(g["actions"].shape[0]))
    return out


def _fault(g: h5py.Group) -> str | None:
    for key in ("actions", JOINT_POS, IMAGE_KEY):
        if key not in g:
            return f"lacks {key}"
    a, q, im = g["actions"], g[JOINT_POS], g[IMAGE_KEY]
    if a.ndim != 2 or a.shape[1] != 6 or a.shape[0] < 1:
        return f"has actions of shape {a.shape}, not (frames, 6)"
    if q.shape != a.shape or im.shape[0] != a.shape[0]:
        return f"has {a.shape[0]} actions, {q.shape[0]} joint readings and {im.shape[0]} frames; they must agree"
    return None


class BCFrames(OneFilePerProcess, Dataset):
    """(image, normalised joint angles, task index, (chunk, 6) normalised actions) per recorded frame. A demo is
    read whole on first use and, with `cache`, kept resized in memory (uint8): epochs after the first read no file."""

    def __init__(self, path: Path, samples: list[Sample], tasks: tuple[str, ...], input_size: tuple[int, int],
                 chunk: int, cache: bool = True):
        self.path, self.samples, self.tasks = Path(path), samples, tasks
        self.input_size, self.chunk = input_size, chunk
        self.arm = load_arm()
        counts = frame_counts(self.path, samples)
        self.index = [(d, t) for d, n in enumerate(counts) for t in range(n)]
        self.cache: dict[int, tuple[torch.Tensor, np.ndarray, np.ndarray]] | None = {} if cache else None

    def __len__(self) -> int:
        return len(self.index)

    def demo(self, d: int) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
        """(frames (T, 3, h, w) uint8, joint angles (T, 6) normalised, chunks (T, chunk, 6) normalised)."""
        if self.cache is not None and d in self.cache:
            return self.cache[d]
        name = self.samples[d].demo
        try:
            g = self._h5()["data"][name]
            images, actions, q = g[IMAGE_KEY][()], g["actions"][()], g[JOINT_POS][()]
        except READ_ERRORS as exc:
            raise unreadable(self.path, name, exc) from None
        frames = torch.stack([resize_frame(im, self.input_size) for im in images])
        pos = self.arm.normalize(q.astype(np.float64)).astype(np.float32)
        item = (frames, pos, chunk_targets(actions.astype(np.float32), self.chunk))
        if self.cache is not None:
            self.cache[d] = item
        return item

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor, int, torch.Tensor]:
        d, t = self.index[i]
        frames, pos, chunks = self.demo(d)
        return (normalise_pixels(frames[t]), torch.from_numpy(pos[t]), self.tasks.index(self.samples[d].task),
                torch.from_numpy(chunks[t]))
