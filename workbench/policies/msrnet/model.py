"""MSRnet (paper section III-B): a shared stem, a self-reasoning branch and a feature branch, a control module.

    image -> stem -> reasoning body -> 3-way softmax  (cla-embedding)  -\
                  -> feature body   -> 2048-d vector   (fea-embedding) --> control module (5 FC) -> 6 joints
    Inception's auxiliary head (on the reasoning branch's Mixed_6e) also predicts the task (L_aux).

Variants (config.VARIANTS): `msrnet` (SSP: one stem feeds both bodies), `msrnet-nossp` (each branch has its own stem),
`task-specific` (one backbone, no reasoning branch; trained on one task's data).

Views (beyond the paper): with several cameras every view goes through the same stem and feature body, and
their fea-embeddings are joined (late fusion: concatenated, in camera order, or first mixed by attention
across the views: fusion.py) before the control module; the reasoning branch sees the first view (agentview)
only, which already names the task. With depth, each view is RGB-D: a fourth input channel. A one-view RGB
model is exactly the paper's, parameter names and shapes.
"""
from __future__ import annotations

import torch
from torch import nn

from workbench.errors import WorkbenchError
from workbench.models.backbones import get_backbone
from workbench.models.fusion import FUSIONS
from workbench.policies.msrnet.config import VARIANTS, ModelConfig


def _normal_init(module: nn.Module, std: float) -> None:
    """New layers N(0, std): the paper initialises the control module with std 0.01."""
    for m in module.modules():
        if isinstance(m, nn.Linear):
            nn.init.normal_(m.weight, 0.0, std)
            nn.init.zeros_(m.bias)


class MSRnet(nn.Module):
    def __init__(self, cfg: ModelConfig):
        super().__init__()
        cfg.validate()
        self.cfg = cfg
        n_tasks = len(cfg.tasks)
        n_joints = len(cfg.joints) or 6
        backbone = get_backbone(cfg.backbone)
        self.reasoning = VARIANTS.get(cfg.variant).reasoning
        # the feature branch owns the (shared) stem; its classifier head is unused
        self.feature_branch = backbone.build(n_tasks, cfg.width, False, cfg.in_channels)
        fea_dim = self.feature_branch.num_features * cfg.views      # late fusion: the views' embeddings joined
        if self.reasoning:
            self.reasoning_branch = backbone.build(n_tasks, cfg.width, backbone.aux, cfg.in_channels)
            if self.ssp:
                self.reasoning_branch.drop_stem()
            _normal_init(self.reasoning_branch.head, cfg.init_std)
        layers, cin = [], fea_dim + (n_tasks if self.reasoning else 0)
        for h in cfg.control_hidden:
            layers += [nn.Linear(cin, h), nn.ReLU(inplace=True)]
            cin = h
        layers.append(nn.Linear(cin, n_joints))
        self.control = nn.Sequential(*layers)
        _normal_init(self.control, cfg.init_std)
        # drawn aside from the global generator: a seed gives the same backbone, control module and batches
        # whatever the fusion, which an attention layer (its gate shut at first) then extends
        with torch.random.fork_rng(devices=[]):
            self.fusion = FUSIONS.get(cfg.fusion)(self.feature_branch.num_features, cfg.views)

    @property
    def ssp(self) -> bool:
        return VARIANTS.get(self.cfg.variant).ssp

    def head_prefixes(self) -> tuple[str, ...]:
        """Parameter-name prefixes of the new, task-sized heads (trained at the new layers' rate)."""
        if not self.reasoning:
            return ()
        backbone = get_backbone(self.cfg.backbone)
        heads = (backbone.head_prefix, *([backbone.aux_head_prefix] if backbone.aux_head_prefix else []))
        return tuple(f"reasoning_branch.{h}" for h in heads)

    def forward(self, x: torch.Tensor) -> dict[str, torch.Tensor | None]:
        """x: (B, C, H, W), or (B, V, C, H, W) for V views -> joints (B, 6, normalised to [-1, 1]),
        task_logits (B, 3) or None, aux_logits or None."""
        views = self.cfg.views
        if x.dim() == 5:
            if x.shape[1] != views:
                raise WorkbenchError(f"the model fuses {views} views, the batch holds {x.shape[1]}")
            b = x.shape[0]
            x = x.flatten(0, 1)                                  # view-major within each sample
        elif views != 1:
            raise WorkbenchError(f"the model fuses {views} views; give it (B, {views}, C, H, W)")
        else:
            b = x.shape[0]
        shared = self.feature_branch.stem(x)
        fea, _ = self.feature_branch.body(shared)
        if views > 1:
            fea = self.fusion(fea.reshape(b, views, -1))         # (B, V, F), camera order -> (B, V * F)
            first = slice(None, None, views)                     # each sample's agentview
            x, shared = x[first], shared[first]
        if not self.reasoning:
            return {"joints": self.control(fea), "task_logits": None, "aux_logits": None}
        rb = self.reasoning_branch
        feats, aux = rb.body(shared if self.ssp else rb.stem(x))
        logits = rb.head(feats)
        cla = torch.softmax(logits, dim=1)                      # the cla-embedding
        joints = self.control(torch.cat([cla, fea], dim=1))
        return {"joints": joints, "task_logits": logits, "aux_logits": aux}
