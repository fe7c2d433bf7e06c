"""Inception V3 with torchvision's exact module and parameter names (`inception_v3(aux_logits=True)`).

`width` scales every channel count (the `cpu` and `smoke` profiles); at width 1 the state dict has
torchvision's names and shapes, so an ImageNet checkpoint file loads with `strict=True`. The network
splits into the paper's *stem* (the first five convolutions with their pooling, Conv2d_1a..maxpool2)
and *body* (Mixed_5b..Mixed_7c, pooled to the 2048-d feature vector).
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from workbench.models.backbones import Backbone, register_backbone

STEM = ("Conv2d_1a_3x3", "Conv2d_2a_3x3", "Conv2d_2b_3x3", "maxpool1", "Conv2d_3b_1x1", "Conv2d_4a_3x3", "maxpool2")
BODY = ("Mixed_5b", "Mixed_5c", "Mixed_5d", "Mixed_6a", "Mixed_6b", "Mixed_6c", "Mixed_6d", "Mixed_6e",
        "Mixed_7a", "Mixed_7b", "Mixed_7c")


def scaled(c: int, width: float) -> int:
    return max(1, int(round(c * width)))


class BasicConv2d(nn.Module):
    def __init__(self, cin: int, cout: int, **kw):
        super().__init__()
        self.conv = nn.Conv2d(cin, cout, bias=False, **kw)
        self.bn = nn.BatchNorm2d(cout, eps=0.001)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.bn(self.conv(x)), inplace=True)


class InceptionA(nn.Module):
    def __init__(self, cin: int, pool_features: int, w: float):
        super().__init__()
        s = lambda c: scaled(c, w)
        self.branch1x1 = BasicConv2d(cin, s(64), kernel_size=1)
        self.branch5x5_1 = BasicConv2d(cin, s(48), kernel_size=1)
        self.branch5x5_2 = BasicConv2d(s(48), s(64), kernel_size=5, padding=2)
        self.branch3x3dbl_1 = BasicConv2d(cin, s(64), kernel_size=1)
        self.branch3x3dbl_2 = BasicConv2d(s(64), s(96), kernel_size=3, padding=1)
        self.branch3x3dbl_3 = BasicConv2d(s(96), s(96), kernel_size=3, padding=1)
        self.branch_pool = BasicConv2d(cin, pool_features, kernel_size=1)
        self.out_channels = s(64) + s(64) + s(96) + pool_features

    def forward(self, x):
        b1 = self.branch1x1(x)
        b5 = self.branch5x5_2(self.branch5x5_1(x))
        b3 = self.branch3x3dbl_3(self.branch3x3dbl_2(self.branch3x3dbl_1(x)))
        bp = self.branch_pool(F.avg_pool2d(x, kernel_size=3, stride=1, padding=1))
        return torch.cat([b1, b5, b3, bp], 1)


class InceptionB(nn.Module):
    def __init__(self, cin: int, w: float):
        super().__init__()
        s = lambda c: scaled(c, w)
        self.branch3x3 = BasicConv2d(cin, s(384), kernel_size=3, stride=2)
        self.branch3x3dbl_1 = BasicConv2d(cin, s(64), kernel_size=1)
        self.branch3x3dbl_2 = BasicConv2d(s(64), s(96), kernel_size=3, padding=1)
        self.branch3x3dbl_3 = BasicConv2d(s(96), s(96), kernel_size=3, stride=2)
        self.out_channels = s(384) + s(96) + cin

    def forward(self, x):
        b3 = self.branch3x3(x)
        bd = self.branch3x3dbl_3(self.branch3x3dbl_2(self.branch3x3dbl_1(x)))
        return torch.cat([b3, bd, F.max_pool2d(x, kernel_size=3, stride=2)], 1)


class InceptionC(nn.Module):
    def __init__(self, cin: int, channels_7x7: int, w: float):
        super().__init__()
        s = lambda c: scaled(c, w)
        c7 = channels_7x7
        self.branch1x1 = BasicConv2d(cin, s(192), kernel_size=1)
        self.branch7x7_1 = BasicConv2d(cin, c7, kernel_size=1)
        self.branch7x7_2 = BasicConv2d(c7, c7, kernel_size=(1, 7), padding=(0, 3))
        self.branch7x7_3 = BasicConv2d(c7, s(192), kernel_size=(7, 1), padding=(3, 0))
        self.branch7x7dbl_1 = BasicConv2d(cin, c7, kernel_size=1)
        self.branch7x7dbl_2 = BasicConv2d(c7, c7, kernel_size=(7, 1), padding=(3, 0))
        self.branch7x7dbl_3 = BasicConv2d(c7, c7, kernel_size=(1, 7), padding=(0, 3))
        self.branch7x7dbl_4 = BasicConv2d(c7, c7, kernel_size=(7, 1), padding=(3, 0))
        self.branch7x7dbl_5 = BasicConv2d(c7, s(192), kernel_size=(1, 7), padding=(0, 3))
        self.branch_pool = BasicConv2d(cin, s(192), kernel_size=1)
        self.out_channels = 4 * s(192)

    def forward(self, x):
        b1 = self.branch1x1(x)
        b7 = self.branch7x7_3(self.branch7x7_2(self.branch7x7_1(x)))
        bd = x
        for m in (self.branch7x7dbl_1, self.branch7x7dbl_2, self.branch7x7dbl_3, self.branch7x7dbl_4,
                  self.branch7x7dbl_5):
            bd = m(bd)
        bp = self.branch_pool(F.avg_pool2d(x, kernel_size=3, stride=1, padding=1))
        return torch.cat([b1, b7, bd, bp], 1)


class InceptionD(nn.Module):
    def __init__(self, cin: int, w: float):
        super().__init__()
        s = lambda c: scaled(c, w)
        self.branch3x3_1 = BasicConv2d(cin, s(192), kernel_size=1)
        self.branch3x3_2 = BasicConv2d(s(192), s(320), kernel_size=3, stride=2)
        self.branch7x7x3_1 = BasicConv2d(cin, s(192), kernel_size=1)
        self.branch7x7x3_2 = BasicConv2d(s(192), s(192), kernel_size=(1, 7), padding=(0, 3))
        self.branch7x7x3_3 = BasicConv2d(s(192), s(192), kernel_size=(7, 1), padding=(3, 0))
        self.branch7x7x3_4 = BasicConv2d(s(192), s(192), kernel_size=3, stride=2)
        self.out_channels = s(320) + s(192) + cin

    def forward(self, x):
        b3 = self.branch3x3_2(self.branch3x3_1(x))
        b7 = self.branch7x7x3_4(self.branch7x7x3_3(self.branch7x7x3_2(self.branch7x7x3_1(x))))
        return torch.cat([b3, b7, F.max_pool2d(x, kernel_size=3, stride=2)], 1)


class InceptionE(nn.Module):
    def __init__(self, cin: int, w: float):
        super().__init__()
        s = lambda c: scaled(c, w)
        self.branch1x1 = BasicConv2d(cin, s(320), kernel_size=1)
        self.branch3x3_1 = BasicConv2d(cin, s(384), kernel_size=1)
        self.branch3x3_2a = BasicConv2d(s(384), s(384), kernel_size=(1, 3), padding=(0, 1))
        self.branch3x3_2b = BasicConv2d(s(384), s(384), kernel_size=(3, 1), padding=(1, 0))
        self.branch3x3dbl_1 = BasicConv2d(cin, s(448), kernel_size=1)
        self.branch3x3dbl_2 = BasicConv2d(s(448), s(384), kernel_size=3, padding=1)
        self.branch3x3dbl_3a = BasicConv2d(s(384), s(384), kernel_size=(1, 3), padding=(0, 1))
        self.branch3x3dbl_3b = BasicConv2d(s(384), s(384), kernel_size=(3, 1), padding=(1, 0))
        self.branch_pool = BasicConv2d(cin, s(192), kernel_size=1)
        self.out_channels = s(320) + 4 * s(384) + s(192)

    def forward(self, x):
        b1 = self.branch1x1(x)
        b3 = self.branch3x3_1(x)
        b3 = torch.cat([self.branch3x3_2a(b3), self.branch3x3_2b(b3)], 1)
        bd = self.branch3x3dbl_2(self.branch3x3dbl_1(x))
        bd = torch.cat([self.branch3x3dbl_3a(bd), self.branch3x3dbl_3b(bd)], 1)
        bp = self.branch_pool(F.avg_pool2d(x, kernel_size=3, stride=1, padding=1))
        return torch.cat([b1, b3, bd, bp], 1)


class InceptionAux(nn.Module):
    """The auxiliary head on Mixed_6e; in MSRnet it predicts the task (paper eq. 3, L_aux)."""

    MIN_SIZE = 17

    def __init__(self, cin: int, num_classes: int, w: float):
        super().__init__()
        self.conv0 = BasicConv2d(cin, scaled(128, w), kernel_size=1)
        self.conv1 = BasicConv2d(scaled(128, w), scaled(768, w), kernel_size=5)
        self.fc = nn.Linear(scaled(768, w), num_classes)

    def forward(self, x):
        if min(x.shape[-2:]) < self.MIN_SIZE:
            # a reduced input (cpu/smoke profiles) leaves Mixed_6e smaller than the 17x17 the head was
            # built for; resample up to it so the head's layers stay as they are
            x = F.interpolate(x, size=(max(self.MIN_SIZE, x.shape[-2]), max(self.MIN_SIZE, x.shape[-1])),
                              mode="bilinear", align_corners=False)
        x = F.avg_pool2d(x, kernel_size=5, stride=3)
        x = self.conv1(self.conv0(x))
        return self.fc(torch.flatten(F.adaptive_avg_pool2d(x, (1, 1)), 1))


class Inception3(Backbone):
    """torchvision's Inception3 (eval forward without `transform_input`), with a channel `width`."""

    def __init__(self, num_classes: int = 1000, aux_logits: bool = True, width: float = 1.0, dropout: float = 0.5,
                 in_channels: int = 3):
        super().__init__()
        s = lambda c: scaled(c, width)
        self.Conv2d_1a_3x3 = BasicConv2d(in_channels, s(32), kernel_size=3, stride=2)
        self.Conv2d_2a_3x3 = BasicConv2d(s(32), s(32), kernel_size=3)
        self.Conv2d_2b_3x3 = BasicConv2d(s(32), s(64), kernel_size=3, padding=1)
        self.maxpool1 = nn.MaxPool2d(kernel_size=3, stride=2)
        self.Conv2d_3b_1x1 = BasicConv2d(s(64), s(80), kernel_size=1)
        self.Conv2d_4a_3x3 = BasicConv2d(s(80), s(192), kernel_size=3)
        self.maxpool2 = nn.MaxPool2d(kernel_size=3, stride=2)
        self.Mixed_5b = InceptionA(s(192), s(32), width)
        self.Mixed_5c = InceptionA(self.Mixed_5b.out_channels, s(64), width)
        self.Mixed_5d = InceptionA(self.Mixed_5c.out_channels, s(64), width)
        self.Mixed_6a = InceptionB(self.Mixed_5d.out_channels, width)
        c = self.Mixed_6a.out_channels
        self.Mixed_6b = InceptionC(c, s(128), width)
        self.Mixed_6c = InceptionC(self.Mixed_6b.out_channels, s(160), width)
        self.Mixed_6d = InceptionC(self.Mixed_6c.out_channels, s(160), width)
        self.Mixed_6e = InceptionC(self.Mixed_6d.out_channels, s(192), width)
        c6 = self.Mixed_6e.out_channels
        self.AuxLogits = InceptionAux(c6, num_classes, width) if aux_logits else None
        self.Mixed_7a = InceptionD(c6, width)
        self.Mixed_7b = InceptionE(self.Mixed_7a.out_channels, width)
        self.Mixed_7c = InceptionE(self.Mixed_7b.out_channels, width)
        self.avgpool = nn.AdaptiveAvgPool2d((1, 1))
        self.dropout = nn.Dropout(p=dropout)
        self.num_features = self.Mixed_7c.out_channels
        self.fc = nn.Linear(self.num_features, num_classes)
        self.stem_channels = s(192)

    def stem(self, x: torch.Tensor) -> torch.Tensor:
        for name in STEM:
            x = getattr(self, name)(x)
        return x

    @property
    def head(self) -> nn.Linear:
        return self.fc

    def drop_stem(self) -> None:
        for name in STEM:
            delattr(self, name)

    def body(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Stem features -> (pooled feature vector, aux logits or None); aux only while training."""
        aux = None
        for name in BODY:
            x = getattr(self, name)(x)
            if name == "Mixed_6e" and self.AuxLogits is not None and self.training:
                aux = self.AuxLogits(x)
        return torch.flatten(self.avgpool(x), 1), aux

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        feats, _ = self.body(self.stem(x))
        return self.fc(self.dropout(feats))


@register_backbone("inception_v3", stem_prefixes=tuple(f"{m}." for m in STEM), aux_head_prefix="AuxLogits.fc.",
                   torchvision="inception_v3", imagenet_file="inception_v3_google-0cc3c7bd.pth")
def inception_v3(num_classes: int, width: float = 1.0, aux: bool = False, in_channels: int = 3) -> Inception3:
    return Inception3(num_classes=num_classes, aux_logits=aux, width=width, in_channels=in_channels)
