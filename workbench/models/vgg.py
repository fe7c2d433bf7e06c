"""VGG16 with torchvision's parameter names (`features.N`, `classifier.N`), with a channel `width`, plain
(torchvision's `vgg16`) or with BatchNorm after every convolution (torchvision's `vgg16_bn`).

Stem: the first two convolution blocks (to the second max-pool: features.0-9 plain, 0-13 with BatchNorm), the
shallow layers that SSP shares; body: the remaining blocks, read out as VGG features are (through the fully
connected fc6 and fc7, the penultimate 4096-d vector) or, `pooled`, as Inception V3's and Darknet53's are: the
last convolution globally average-pooled, with no fully connected layers and a head `fc`.
"""
from __future__ import annotations

from typing import cast

import torch
from torch import nn

from workbench.models.backbones import Backbone, register_backbone
from workbench.models.inception import scaled

CFG: list[int | str] = [64, 64, "M", 128, 128, "M", 256, 256, 256, "M", 512, 512, 512, "M", 512, 512, 512, "M"]


def stem_layers(batch_norm: bool) -> int:
    """How many `features` entries the stem holds: up to and including the second max-pool."""
    per_conv = 3 if batch_norm else 2
    return 4 * per_conv + 2


class VGG16(Backbone):
    def __init__(self, num_classes: int = 1000, width: float = 1.0, dropout: float = 0.5, in_channels: int = 3,
                 batch_norm: bool = False, pooled: bool = False):
        super().__init__()
        layers: list[nn.Module] = []
        cin = in_channels
        for v in CFG:
            if isinstance(v, str):                          # "M", the one string in CFG
                layers.append(nn.MaxPool2d(kernel_size=2, stride=2))
            else:
                layers.append(nn.Conv2d(cin, scaled(v, width), kernel_size=3, padding=1))
                if batch_norm:
                    layers.append(nn.BatchNorm2d(scaled(v, width)))
                layers.append(nn.ReLU(inplace=True))
                cin = scaled(v, width)
        self.stem_layers = stem_layers(batch_norm)
        self.features = nn.Sequential(*layers)
        self.pooled = pooled
        if pooled:
            self.avgpool = nn.AdaptiveAvgPool2d(1)
            self.fc = nn.Linear(cin, num_classes)
            self.num_features = cin
        else:
            self.avgpool = nn.AdaptiveAvgPool2d((7, 7))
            hidden = scaled(4096, width)
            self.classifier = nn.Sequential(
                nn.Linear(cin * 7 * 7, hidden), nn.ReLU(True), nn.Dropout(p=dropout),
                nn.Linear(hidden, hidden), nn.ReLU(True), nn.Dropout(p=dropout),
                nn.Linear(hidden, num_classes))
            self.num_features = hidden
        self.stem_channels = scaled(128, width)
        self._initialize_weights()

    def _initialize_weights(self) -> None:
        """torchvision's VGG initialisation: without BatchNorm, PyTorch's default shrinks the signal through the 13
        convolutions until every image gives the same features (docs/history.md, "VGG16 from scratch")."""
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
                assert m.bias is not None                   # every convolution here has its bias
                nn.init.zeros_(m.bias)
            elif isinstance(m, nn.BatchNorm2d):
                nn.init.ones_(m.weight)
                nn.init.zeros_(m.bias)
            elif isinstance(m, nn.Linear):
                nn.init.normal_(m.weight, 0.0, 0.01)
                nn.init.zeros_(m.bias)

    def stem(self, x: torch.Tensor) -> torch.Tensor:
        return self.features[:self.stem_layers](x)

    def drop_stem(self) -> None:
        for i in range(self.stem_layers):
            self.features[i] = nn.Identity()

    @property
    def head(self) -> nn.Linear:
        """The classifier's last layer (a task-sized head in MSRnet's reasoning branch)."""
        return self.fc if self.pooled else cast(nn.Linear, self.classifier[6])    # the Sequential's last entry

    def body(self, x: torch.Tensor) -> tuple[torch.Tensor, None]:
        """Stem features -> the feature vector: fc7's 4096-d (scaled), or the pooled last convolution."""
        x = torch.flatten(self.avgpool(self.features[self.stem_layers:](x)), 1)
        return (x if self.pooled else self.classifier[:6](x)), None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        feats, _ = self.body(self.stem(x))
        return self.head(feats)


def _stem_prefixes(batch_norm: bool) -> tuple[str, ...]:
    return tuple(f"features.{i}." for i in range(stem_layers(batch_norm)))


@register_backbone("vgg16", stem_prefixes=_stem_prefixes(False), head_prefix="classifier.6.", torchvision="vgg16",
                   imagenet_file="vgg16-397923af.pth")
def vgg16(num_classes: int, width: float = 1.0, aux: bool = False, in_channels: int = 3) -> VGG16:
    """The paper's VGG16: fc6 and fc7 read the last convolution."""
    return VGG16(num_classes=num_classes, width=width, in_channels=in_channels)


def _torchvision_vgg16_bn() -> VGG16:
    """What a vgg16_bn ImageNet file must fit: torchvision's whole vgg16_bn (only its convolutions are carried over)."""
    return VGG16(num_classes=1000, width=1.0, batch_norm=True, pooled=False)


# with BatchNorm and pooled: the one VGG16 that trains from scratch on a CPU (docs/profiles.md)
@register_backbone("vgg16_bn", stem_prefixes=_stem_prefixes(True), torchvision="vgg16_bn",
                   imagenet_file="vgg16_bn-6c64b313.pth", about="VGG16 with BatchNorm, pooled",
                   reference=_torchvision_vgg16_bn)
def vgg16_bn(num_classes: int, width: float = 1.0, aux: bool = False, in_channels: int = 3) -> VGG16:
    """torchvision's vgg16_bn convolutions, read out as Inception V3's and Darknet53's are (pooled, a head `fc`)."""
    return VGG16(num_classes=num_classes, width=width, in_channels=in_channels, batch_norm=True, pooled=True)
