"""ResNet-18's convolutional trunk (He et al. 2016) with torchvision's module names, and a small plain ConvNet: the
encoders of the behaviour-cloning policies (encoders.py).

ResNet-18 is the encoder the field's visuomotor policies use (robomimic's ResNet18Conv, ACT, Diffusion Policy):
conv1, bn1, maxpool, layer1..layer4, stopped before the pooling and the classifier, so a torchvision ImageNet
file's tensors of those names load into it (width 1). `width` scales every stage's channels, as the profiles
scale MSRnet's backbones. `conv4` is four strided convolutions: seconds a step, for tests and the smoke profile.
"""
from __future__ import annotations

import torch
from torch import nn

from workbench.models.encoders import Encoder, register_encoder
from workbench.models.inception import scaled

STAGES = (64, 128, 256, 512)
# the fewest channels a stage is scaled down to: torch 2.13's CPU backward of a 1x1 stride-2 convolution (the
# downsample) in channels-last memory crashes the process (segfault, heap corruption) when its input has fewer than 16
# channels and the batch is odd (a last partial batch); measured on AVX-512 without BF16. The smoke profile's
# width 0.125 would give layer1 8.
MIN_CHANNELS = 16


class BasicBlock(nn.Module):
    def __init__(self, cin: int, cout: int, stride: int = 1):
        super().__init__()
        self.conv1 = nn.Conv2d(cin, cout, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(cout)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(cout, cout, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(cout)
        self.downsample: nn.Module | None = None
        if stride != 1 or cin != cout:
            self.downsample = nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skip = x if self.downsample is None else self.downsample(x)
        y = self.relu(self.bn1(self.conv1(x)))
        return self.relu(self.bn2(self.conv2(y)) + skip)


class ResNet18Trunk(Encoder):
    def __init__(self, width: float = 1.0, in_channels: int = 3):
        super().__init__()
        c = [max(MIN_CHANNELS, scaled(s, width)) for s in STAGES]
        self.conv1 = nn.Conv2d(in_channels, c[0], 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(c[0])
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        cin = c[0]
        for i, cout in enumerate(c):
            stride = 1 if i == 0 else 2
            setattr(self, f"layer{i + 1}", nn.Sequential(BasicBlock(cin, cout, stride), BasicBlock(cout, cout)))
            cin = cout
        self.out_channels = cin
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        for i in range(1, 5):
            x = getattr(self, f"layer{i}")(x)
        return x


class Conv4(Encoder):
    def __init__(self, width: float = 1.0, in_channels: int = 3):
        super().__init__()
        layers: list[nn.Module] = []
        cin = in_channels
        for c in (32, 64, 128, 128):
            cout = scaled(c, width)
            layers += [nn.Conv2d(cin, cout, 3, 2, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)]
            cin = cout
        self.net = nn.Sequential(*layers)
        self.out_channels = cin

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


@register_encoder("resnet18", "ResNet-18's trunk, torchvision's names (robomimic, ACT, Diffusion Policy)")
def resnet18(width: float = 1.0, in_channels: int = 3) -> ResNet18Trunk:
    return ResNet18Trunk(width, in_channels)


@register_encoder("conv4", "four strided convolutions (tests, the smoke profile)")
def conv4(width: float = 1.0, in_channels: int = 3) -> Conv4:
    return Conv4(width, in_channels)
