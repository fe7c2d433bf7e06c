"""Synthetic clutter: flat boxes of random colour, size and yaw painted onto training images.

Why: a model trained on simple scenes has never seen a phone, a key or a pen, and the complex scenes'
distractors (flat boxes lying on the table) pull its estimate of where the cup is. Painting boxes of the
same kind of shape, but of any colour and size, teaches it that such things are not the target, without
ever showing it the complex scenes' objects (Table II's protocol: trained on simple scenes). The cups'
colours are left untouched, so which cup it is stays visible.

The boxes come from a generator seeded by (run seed, epoch): the same run gives the same pictures with any
number of loader workers, and a resumed run paints what the uninterrupted one painted.
"""
from __future__ import annotations

import math

import numpy as np
import torch

from workbench.train.data import IMAGENET_MEAN, IMAGENET_STD

MAX_BOXES = 3                      # the complex scenes hold 1 to 3 distractors
LENGTH = (0.05, 0.20)              # box length as a share of the image width (key .. phone, seen from the camera)
ASPECT = (0.08, 0.55)              # width / length (pen .. phone)
TABLE_TOP = 0.3                    # boxes are centred below this share of the height: on the table, not the sky
SHADE = (0.75, 1.0)                # a lit top face and a darker edge, across the box's width


def epoch_generator(seed: int, epoch: int, rank: int = 0) -> torch.Generator:
    """The clutter of one epoch (of one rank, in data-parallel training): a stream of its own, so the data order
    (the loader's generator) is untouched."""
    key = [seed, epoch, 0xC1A77E] + ([rank] if rank else [])
    entropy = np.random.SeedSequence(key).generate_state(2, dtype=np.uint32)
    return torch.Generator().manual_seed(int(entropy[0]) << 32 | int(entropy[1]))


def paste_clutter(x: torch.Tensor, share: float, gen: torch.Generator) -> torch.Tensor:
    """A copy of the normalised batch `x` (B, 3, H, W) in which `share` of the images hold 1-3 painted boxes.

    A multi-view batch (B, V, C, H, W) is painted view by view, each its own boxes (paint has no 3-D place to
    agree on), and a depth channel is left as rendered: clutter is a colour augmentation."""
    if x.dim() == 5:
        return paste_clutter(x.flatten(0, 1), share, gen).view_as(x)
    if x.shape[1] > 3:
        return torch.cat([paste_clutter(x[:, :3], share, gen), x[:, 3:]], dim=1)
    b, _, h, w = x.shape
    if share <= 0 or b == 0:
        return x
    u = lambda *shape: torch.rand(*shape, generator=gen)          # noqa: E731 - one stream, in a fixed order
    chosen = u(b) < share
    count = 1 + (u(b) * MAX_BOXES).long().clamp(max=MAX_BOXES - 1)
    cx, cy = u(b, MAX_BOXES) * w, (TABLE_TOP + (1 - TABLE_TOP) * u(b, MAX_BOXES)) * h
    length = (LENGTH[0] + (LENGTH[1] - LENGTH[0]) * u(b, MAX_BOXES)) * w
    width = torch.clamp(length * (ASPECT[0] + (ASPECT[1] - ASPECT[0]) * u(b, MAX_BOXES)), min=1.5)
    yaw = u(b, MAX_BOXES) * math.pi
    colour = u(b, MAX_BOXES, 3) * (0.1 + 0.9 * u(b, MAX_BOXES, 1))   # any hue, dark (a phone) to bright
    pick = chosen.nonzero().flatten()                                # paint only the chosen images: the same
    out = x.clone()                                                  # pictures, half the arithmetic at share 0.5
    if pick.numel() == 0:
        return out
    cx, cy, length, width, yaw, colour, count = (v[pick] for v in (cx, cy, length, width, yaw, colour, count))
    ys = torch.arange(h, dtype=torch.float32).view(1, 1, h, 1) + 0.5
    xs = torch.arange(w, dtype=torch.float32).view(1, 1, 1, w) + 0.5
    dx, dy = xs - cx[..., None, None], ys - cy[..., None, None]
    c, s = torch.cos(yaw)[..., None, None], torch.sin(yaw)[..., None, None]
    along, across = dx * c + dy * s, -dx * s + dy * c
    half_w = (width / 2)[..., None, None]
    inside = (along.abs() < (length / 2)[..., None, None]) & (across.abs() < half_w)
    inside &= (torch.arange(MAX_BOXES).view(1, MAX_BOXES) < count.view(-1, 1))[..., None, None]
    shade = SHADE[1] - (SHADE[1] - SHADE[0]) * ((across / half_w).clamp(-1, 1) + 1) / 2     # (n, K, H, W)
    painted = out[pick]
    for k in range(MAX_BOXES):                                       # later boxes lie on top of earlier ones
        rgb = colour[:, k, :, None, None] * shade[:, k, None]          # (n, 3, H, W) in 0..1
        paint = (rgb - IMAGENET_MEAN) / IMAGENET_STD
        painted = torch.where(inside[:, k, None].expand_as(painted), paint, painted)
    out[pick] = painted
    return out
