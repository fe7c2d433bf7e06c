"""The image encoders of the behaviour-cloning policies, by name: each maps (B, C, H, W) to a feature map
(B, out_channels, h, w) that the policy pools into keypoints (models/bc.py).

A registry of their own, beside MSRnet's backbones (models/backbones.py), because they give a map, not a
pooled vector: a closed-loop policy needs *where* things are at every step (robomimic's VisualCore, ACT and
Diffusion Policy all take ResNet-18's last convolutional map). Each encoder registers itself in its module.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from torch import nn

from workbench.registry import Registry


class Encoder(nn.Module):
    """What a policy asks of an encoder: a feature map with `out_channels` channels."""

    out_channels: int


# (width, in_channels) -> the encoder
BuildEncoder = Callable[[float, int], Encoder]


@dataclass(frozen=True)
class EncoderSpec:
    name: str
    build: BuildEncoder
    about: str = ""


ENCODERS: Registry[EncoderSpec] = Registry("encoder")


def register_encoder(name: str, about: str = "") -> Callable[[BuildEncoder], BuildEncoder]:
    def add(build: BuildEncoder) -> BuildEncoder:
        ENCODERS.add(name, EncoderSpec(name, build, about))
        return build
    return add


def make_encoder(name: str, width: float = 1.0, in_channels: int = 3) -> Encoder:
    return ENCODERS.get(name).build(width, in_channels)
