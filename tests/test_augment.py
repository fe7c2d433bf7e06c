"""Synthetic clutter: seeded, painted only where boxes lie, never on images it was not asked to touch."""
import torch

from workbench.train.augment import MAX_BOXES, epoch_generator, paste_clutter
from workbench.train.data import IMAGENET_MEAN, IMAGENET_STD


def batch(n=64, h=60, w=80):
    # a uniform grey image: every painted pixel differs from it unless its colour happens to be this grey
    return ((torch.full((n, 3, h, w), 0.5) - IMAGENET_MEAN) / IMAGENET_STD).contiguous()


def test_same_seed_and_epoch_paint_the_same_boxes_another_epoch_others():
    x = batch()
    a = paste_clutter(x, 0.5, epoch_generator(3, 7))
    assert torch.equal(a, paste_clutter(x, 0.5, epoch_generator(3, 7)))
    assert not torch.equal(a, paste_clutter(x, 0.5, epoch_generator(3, 8)))
    assert not torch.equal(a, paste_clutter(x, 0.5, epoch_generator(4, 7)))
    assert torch.equal(x, batch())                     # the input batch is left as it was


def test_share_decides_how_many_images_are_painted_and_paint_is_a_colour_in_range():
    x = batch(n=400)
    out = paste_clutter(x, 0.5, epoch_generator(0, 0))
    changed = (out != x).flatten(1).any(dim=1)
    assert 150 < int(changed.sum()) < 250              # about half of 400
    assert torch.equal(paste_clutter(x, 0.0, epoch_generator(0, 0)), x)
    assert bool((paste_clutter(x, 1.0, epoch_generator(0, 0)) != x).flatten(1).any(dim=1).all())
    rgb = out * IMAGENET_STD + IMAGENET_MEAN
    assert float(rgb.min()) >= -1e-5 and float(rgb.max()) <= 1 + 1e-5


def test_boxes_lie_on_the_table_and_cover_a_small_part_of_the_image():
    x = batch(n=200, h=120, w=160)
    out = paste_clutter(x, 1.0, epoch_generator(1, 0))
    painted = (out != x).any(dim=1)                    # (B, H, W)
    covered = painted.flatten(1).float().mean(dim=1)
    assert float(covered.max()) < 0.25 and float(covered.min()) > 0
    # box centres lie below 30% of the height; a 0.2-wide box reaches at most ~0.1 W above its centre
    assert not bool(painted[:, :20].any())
    assert MAX_BOXES == 3
