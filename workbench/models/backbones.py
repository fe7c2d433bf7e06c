"""The feature extractors the paper compares (Table III), by name, and ImageNet weights from a local file."""
from __future__ import annotations

from pathlib import Path
from typing import TypeAlias

import torch
from torch import nn

from workbench.errors import WorkbenchError
from workbench.models.darknet import Darknet53
from workbench.models.inception import STEM as INCEPTION_STEM
from workbench.models.inception import Inception3
from workbench.models.vgg import VGG16, stem_layers

BACKBONES = ("inception_v3", "vgg16", "vgg16_bn", "darknet53")
# `vgg16_bn`: torchvision's VGG16 with BatchNorm (its `features` names), read out by global average pooling of
# the last convolution as Inception V3 and Darknet53 are, with no fully connected fc6/fc7. The plain VGG16 does
# not train from scratch on a CPU (docs/results.md, "VGG16 from scratch"); the cpu profile's Table III uses this.
VGG = {"vgg16": {"batch_norm": False, "pooled": False}, "vgg16_bn": {"batch_norm": True, "pooled": True}}
# what make_backbone builds: each has `stem`, `body`, `num_features` and `fc` (a VGG16 its `head`)
Backbone: TypeAlias = "Inception3 | VGG16 | Darknet53"


def is_vgg(name: str) -> bool:
    return name in VGG


def make_backbone(name: str, num_classes: int, width: float = 1.0, aux: bool = False,
                  in_channels: int = 3) -> Backbone:
    """A backbone by name; `in_channels` 4 for RGB-D (only the first convolution's shape changes)."""
    if name == "inception_v3":
        return Inception3(num_classes=num_classes, aux_logits=aux, width=width, in_channels=in_channels)
    if is_vgg(name):
        return VGG16(num_classes=num_classes, width=width, in_channels=in_channels, **VGG[name])
    if name == "darknet53":
        return Darknet53(num_classes=num_classes, width=width, in_channels=in_channels)
    raise WorkbenchError(f"unknown backbone {name!r} (choose from {', '.join(BACKBONES)})")


def head_prefix(name: str) -> str:
    """The state-dict prefix of a backbone's classifier head (task-sized in MSRnet)."""
    return "classifier.6." if is_vgg(name) and not VGG[name]["pooled"] else "fc."


def torchvision_reference(name: str) -> nn.Module:
    """The backbone as torchvision ships it, at full width with 1000 classes: what an ImageNet file must fit.
    For `vgg16_bn` that is torchvision's whole vgg16_bn; its fully connected layers are not carried over."""
    if is_vgg(name):
        return VGG16(num_classes=1000, width=1.0, batch_norm=VGG[name]["batch_norm"], pooled=False)
    return make_backbone(name, 1000, 1.0, aux=(name == "inception_v3"))


def stem_prefixes(name: str) -> tuple[str, ...]:
    """State-dict prefixes of a backbone's stem: the shallow layers that SSP shares."""
    if name == "inception_v3":
        return tuple(f"{m}." for m in INCEPTION_STEM)
    if is_vgg(name):
        return tuple(f"features.{i}." for i in range(stem_layers(VGG[name]["batch_norm"])))
    return ("conv0.", "stage1.")


def drop_stem(backbone: nn.Module, name: str) -> None:
    """Remove a branch's own stem modules (with SSP it runs on the shared stem's output)."""
    if name == "inception_v3":
        for m in INCEPTION_STEM:
            delattr(backbone, m)
    elif is_vgg(name):
        assert isinstance(backbone, VGG16), f"{name}: make_backbone builds a VGG16"
        for i in range(backbone.stem_layers):
            backbone.features[i] = nn.Identity()
    else:
        backbone.conv0 = nn.Identity()
        backbone.stage1 = nn.Identity()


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
