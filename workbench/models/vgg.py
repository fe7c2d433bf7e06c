"""VGG16 with torchvision's parameter names (`features.N`, `classifier.N`), with a channel `width`.

Stem: the first two convolution blocks (features.0-9, to the second max-pool), the shallow layers that
SSP shares; body: the remaining blocks, pooled to a feature vector.
"""
from __future__ import annotations

import torch
from torch import nn

from workbench.models.inception import scaled

CFG = [64, 64, "M", 128, 128, "M", 256, 256, 256, "M", 512, 512, 512, "M", 512, 512, 512, "M"]
STEM_LAYERS = 10            # features.0 .. features.9


class VGG16(nn.Module):
    def __init__(self, num_classes: int = 1000, width: float = 1.0, dropout: float = 0.5, in_channels: int = 3):
        super().__init__()
        layers, cin = [], in_channels
        for v in CFG:
            if v == "M":
                layers.append(nn.MaxPool2d(kernel_size=2, stride=2))
            else:
                layers += [nn.Conv2d(cin, scaled(v, width), kernel_size=3, padding=1), nn.ReLU(inplace=True)]
                cin = scaled(v, width)
        self.features = nn.Sequential(*layers)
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
        """torchvision's VGG initialisation. Without BatchNorm, PyTorch's default (Kaiming-uniform, a = sqrt(5))
        shrinks the signal at each of the 13 convolutions: at init every image gave the same features (spread
        across images 1e-7), and a VGG16 trained from scratch predicted the global mean, its task at chance."""
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
                nn.init.zeros_(m.bias)
            elif isinstance(m, nn.Linear):
                nn.init.normal_(m.weight, 0.0, 0.01)
                nn.init.zeros_(m.bias)

    def stem(self, x: torch.Tensor) -> torch.Tensor:
        return self.features[:STEM_LAYERS](x)

    def body(self, x: torch.Tensor) -> tuple[torch.Tensor, None]:
        """Stem features -> the penultimate 4096-d (scaled) vector, as VGG features are used."""
        x = torch.flatten(self.avgpool(self.features[STEM_LAYERS:](x)), 1)
        return self.classifier[:6](x), None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        feats, _ = self.body(self.stem(x))
        return self.classifier[6](feats)
