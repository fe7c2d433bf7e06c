"""Backbones written in torch alone (torchvision's parameter names, so ImageNet files load) and MSRnet.

Each backbone's module registers it (models/backbones.py holds the registry) when imported here, in Table III's
order, which --help and the messages list: a new backbone is a module of its own, named below.
"""
# isort: off
from workbench.models import inception  # noqa: F401
from workbench.models import vgg  # noqa: F401
from workbench.models import darknet  # noqa: F401
# isort: on
