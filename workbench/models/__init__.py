"""Backbones written in torch alone (torchvision's parameter names, so ImageNet files load) and MSRnet."""
