"""The feature extractors the paper compares (Table III): the registry, the lookup by name, and ImageNet weights
from a local file. Each backbone registers itself in its own module (inception.py, vgg.py, darknet.py) with
what it is made of: its constructor, its stem's parameter names, its heads and its torchvision twin.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from workbench.errors import WorkbenchError
from workbench.registry import Registry


class Backbone(nn.Module):
    """What MSRnet asks of a feature extractor: the stem (the shallow layers SSP shares), the body from the stem's
    output to the feature vector (with the auxiliary logits, if it has any), and a classifier head (task-sized
    in the reasoning branch). The subclasses keep torchvision's module names; this class adds none."""

    num_features: int            # the feature vector's length (the fea-embedding)
    stem_channels: int           # the stem's output channels

    def stem(self, x: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def body(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        raise NotImplementedError

    @property
    def head(self) -> nn.Linear:
        raise NotImplementedError

    def drop_stem(self) -> None:
        """Remove the stem's modules (a branch that, with SSP, runs on the shared stem's output)."""
        raise NotImplementedError


# (num_classes, width, aux, in_channels) -> the backbone; `in_channels` 4 for RGB-D (only the first convolution changes)
Build = Callable[[int, float, bool, int], Backbone]


@dataclass(frozen=True)
class BackboneSpec:
    """One registered backbone: how to build it, and what the model, the optimiser and `--pretrained` need to know."""
    name: str
    build: Build
    stem_prefixes: tuple[str, ...]           # state-dict prefixes of the stem: what SSP shares
    head_prefix: str = "fc."                 # state-dict prefix of the classifier head (task-sized in MSRnet)
    aux_head_prefix: str | None = None       # the auxiliary head's (Inception's, on Mixed_6e); None: it has none
    torchvision: str | None = None           # torchvision's model of the same parameter names
    imagenet_file: str | None = None         # torchvision's ImageNet file of it (what --pretrained reads)
    reference: Callable[[], nn.Module] | None = None    # torchvision's model, where build(1000, 1, aux) is not it
    about: str = ""                          # a few words for --help beside the name

    @property
    def aux(self) -> bool:
        return self.aux_head_prefix is not None


BACKBONES: Registry[BackboneSpec] = Registry("backbone")


def register_backbone(name: str, **props: Any) -> Callable[[Build], Build]:
    """Decorate a backbone's constructor to register it under `name` with its BackboneSpec properties."""
    def add(build: Build) -> Build:
        BACKBONES.add(name, BackboneSpec(name, build, **props))
        return build
    return add


def get_backbone(name: str) -> BackboneSpec:
    return BACKBONES.get(name)


def make_backbone(name: str, num_classes: int, width: float = 1.0, aux: bool = False,
                  in_channels: int = 3) -> Backbone:
    """A backbone by name; `in_channels` 4 for RGB-D (only the first convolution's shape changes)."""
    return get_backbone(name).build(num_classes, width, aux, in_channels)


def torchvision_reference(name: str) -> nn.Module:
    """The backbone as torchvision ships it, at full width with 1000 classes: what an ImageNet file must fit."""
    spec = get_backbone(name)
    return spec.reference() if spec.reference else spec.build(1000, 1.0, spec.aux, 3)


def stem_prefixes(name: str) -> tuple[str, ...]:
    """State-dict prefixes of a backbone's stem: the shallow layers that SSP shares."""
    return get_backbone(name).stem_prefixes


def load_imagenet(name: str, path: Path) -> dict[str, torch.Tensor]:
    """Read a torchvision ImageNet checkpoint file and check it fits the backbone exactly (strict)."""
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise WorkbenchError(f"{path}: no such file") from None
    except Exception as exc:  # torch raises many kinds for a bad file
        raise WorkbenchError(f"{path}: not a readable torch checkpoint ({exc.__class__.__name__})") from None
    if isinstance(state, dict) and "model" in state and isinstance(state["model"], dict):
        state = state["model"]
    reference = torchvision_reference(name)
    try:
        reference.load_state_dict(state, strict=True)
    except (RuntimeError, TypeError) as exc:
        first = str(exc).splitlines()[0] if str(exc) else exc.__class__.__name__
        raise WorkbenchError(f"{path}: names or shapes do not fit torchvision's {name} ({first[:160]})") from None
    return reference.state_dict()


def transfer(target: nn.Module, source: dict[str, torch.Tensor]) -> int:
    """Copy every tensor whose name and shape match (the task-sized heads keep their fresh init)."""
    own = target.state_dict()
    n = 0
    with torch.no_grad():
        for k, v in source.items():
            if k in own and own[k].shape == v.shape:
                own[k].copy_(v)
                n += 1
    return n
