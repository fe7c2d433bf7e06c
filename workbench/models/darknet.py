"""Darknet-53, YOLOv3's backbone (Redmon and Farhadi 2018): 52 convolutions in residual blocks + a classifier.

Stem: the first convolution and the first down-sampling stage (conv0, stage1), the shallow layers
that SSP shares; body: stages 2-5, pooled to the 1024-d (scaled) feature vector.
"""
from __future__ import annotations

import torch
from torch import nn

from workbench.models.backbones import Backbone, register_backbone
from workbench.models.inception import scaled

BLOCKS = (1, 2, 8, 8, 4)


class ConvBN(nn.Sequential):
    def __init__(self, cin: int, cout: int, k: int, stride: int = 1):
        super().__init__(nn.Conv2d(cin, cout, k, stride, k // 2, bias=False), nn.BatchNorm2d(cout),
                         nn.LeakyReLU(0.1, inplace=True))


class Residual(nn.Module):
    def __init__(self, c: int):
        super().__init__()
        self.reduce = ConvBN(c, c // 2, 1)
        self.expand = ConvBN(c // 2, c, 3)

    def forward(self, x):
        return x + self.expand(self.reduce(x))


class Darknet53(Backbone):
    conv0: nn.Module             # with stage1 the stem, which a branch under SSP drops
    stage1: nn.Module

    def __init__(self, num_classes: int = 1000, width: float = 1.0, in_channels: int = 3):
        super().__init__()
        c = scaled(32, width)
        self.conv0 = ConvBN(in_channels, c, 3)
        stages = []
        for n in BLOCKS:
            layers = [ConvBN(c, 2 * c, 3, stride=2)] + [Residual(2 * c) for _ in range(n)]
            stages.append(nn.Sequential(*layers))
            c *= 2
        self.stage1, self.stage2, self.stage3, self.stage4, self.stage5 = stages
        self.avgpool = nn.AdaptiveAvgPool2d((1, 1))
        self.num_features = c
        self.fc = nn.Linear(c, num_classes)
        self.stem_channels = scaled(64, width)

    def stem(self, x: torch.Tensor) -> torch.Tensor:
        return self.stage1(self.conv0(x))

    @property
    def head(self) -> nn.Linear:
        return self.fc

    def drop_stem(self) -> None:
        self.conv0 = nn.Identity()
        self.stage1 = nn.Identity()

    def body(self, x: torch.Tensor) -> tuple[torch.Tensor, None]:
        for stage in (self.stage2, self.stage3, self.stage4, self.stage5):
            x = stage(x)
        return torch.flatten(self.avgpool(x), 1), None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc(self.body(self.stem(x))[0])


@register_backbone("darknet53", stem_prefixes=("conv0.", "stage1."))
def darknet53(num_classes: int, width: float = 1.0, aux: bool = False, in_channels: int = 3) -> Darknet53:
    """YOLOv3's backbone; torchvision has none, so no ImageNet file."""
    return Darknet53(num_classes=num_classes, width=width, in_channels=in_channels)
