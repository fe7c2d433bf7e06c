"""How several views' fea-embeddings become the control module's one input (beyond the paper).

`concat` (the default) is late fusion: the embeddings joined in camera order, so the control module knows
which camera saw what and can triangulate. `attention` first lets every view's embedding look at the others
(one self-attention layer over the view tokens, each tagged with a learned camera embedding), then joins them
the same way: where one view is ambiguous along its line of sight, its token can take in what a crossing view
sees before the control module reads it. Its output projection starts at zero, so an attention model starts
as exactly the concatenation model and learns only what helps.
"""
from __future__ import annotations

import torch
from torch import nn

FUSIONS = ("concat", "attention")
ATTENTION_HEADS = 4
CAMERA_EMBEDDING_STD = 0.02


class ViewAttention(nn.Module):
    """Pre-norm multi-head self-attention over the V view tokens, residual; (B, V, F) -> (B, V * F)."""

    def __init__(self, dim: int, views: int, heads: int = ATTENTION_HEADS):
        super().__init__()
        heads = heads if dim % heads == 0 else 1
        self.camera = nn.Parameter(torch.randn(views, dim) * CAMERA_EMBEDDING_STD)
        self.norm = nn.LayerNorm(dim)
        self.attn = nn.MultiheadAttention(dim, heads, batch_first=True)
        nn.init.zeros_(self.attn.out_proj.weight)      # starts as concatenation: the residual passes through
        nn.init.zeros_(self.attn.out_proj.bias)

    def forward(self, tokens: torch.Tensor) -> torch.Tensor:
        q = self.norm(tokens + self.camera)
        mixed, _ = self.attn(q, q, q, need_weights=False)
        return (tokens + mixed).flatten(1)
