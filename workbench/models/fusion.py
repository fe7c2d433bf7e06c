"""How several views' fea-embeddings become the control module's one input (beyond the paper).

`concat` (the default) is late fusion: the embeddings joined in camera order, so the control module knows
which camera saw what and can triangulate. `attention` first lets every view's embedding take in the others:
per head, each view's query (from its normalised embedding and a learned camera embedding) weighs the views'
keys, and the view's channels move towards that weighted mixture of the views' own embeddings by a learned
gate in [0, 1], then the views are joined as in `concat`. Its gate starts at zero, so an attention model
starts as exactly the concatenation model.

The values are the embeddings themselves, mixed convexly, because a convex mixture never outgrows what it
mixes: an additive attention layer did, and collapsed its training (docs/views-study.md, attention fusion).

Each fusion is registered by name (FUSIONS): a constructor (embedding size, views) -> the module that joins.
"""
from __future__ import annotations

from collections.abc import Callable

import torch
from torch import nn

from workbench.registry import Registry

ATTENTION_HEADS = 4
CAMERA_EMBEDDING_STD = 0.02
# (embedding size, views) -> a module taking (B, V, F) view embeddings to the (B, V * F) control input
FUSIONS: Registry[Callable[[int, int], nn.Module]] = Registry("fusion")


def check_fusion(name: str) -> None:
    """One line for a fusion that does not exist, wherever it is asked for (a model, a study)."""
    FUSIONS.get(name)


class Concat(nn.Module):
    """Late fusion: the views' embeddings joined in camera order (no parameters)."""

    def __init__(self, dim: int = 0, views: int = 0):
        super().__init__()

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        return tokens.flatten(1)


class ViewAttention(nn.Module):
    """(B, V, F) view embeddings -> (B, V * F): each view's channels gated towards an attention-weighted
    mixture of all views' channels (per head), then joined in camera order."""

    def __init__(self, dim: int, views: int, heads: int = ATTENTION_HEADS):
        super().__init__()
        self.heads = heads if dim % heads == 0 else 1
        self.camera = nn.Parameter(torch.randn(views, dim) * CAMERA_EMBEDDING_STD)
        self.norm = nn.LayerNorm(dim)
        self.query = nn.Linear(dim, dim)
        self.key = nn.Linear(dim, dim)
        self.gate = nn.Parameter(torch.zeros(views, dim))     # 0: concatenation; clamped to [0, 1]

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        b, v, f = tokens.shape
        h = self.heads
        z = self.norm(tokens + self.camera)
        q = self.query(z).view(b, v, h, f // h).transpose(1, 2)            # (B, H, V, F/H)
        k = self.key(z).view(b, v, h, f // h).transpose(1, 2)
        weights = torch.softmax(q @ k.transpose(-1, -2) / (f // h) ** 0.5, dim=-1)   # (B, H, V, V)
        values = tokens.view(b, v, h, f // h).transpose(1, 2)
        mixed = (weights @ values).transpose(1, 2).reshape(b, v, f)
        g = self.gate.clamp(0.0, 1.0)
        return (tokens + g * (mixed - tokens)).flatten(1)


FUSIONS.add("concat", Concat)
FUSIONS.add("attention", ViewAttention)
