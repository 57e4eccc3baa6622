"""MGNN-DANet in PyTorch: a point graph network with k movable virtual nodes, and double-attention matching.

MGNN (per target): point embedding -> EdgeConv over the k-NN graph of the points -> a global token from the
pooled points and the target's context; ``k`` virtual nodes start at the centroid and move by offsets the
network predicts from the global token (bounded by ``max_offset``); each point is attached to its nearest
virtual node, a node's feature is the max over its points of an MLP of (point feature, point - node); the
global token and the nodes then exchange messages over their complete graph (EdgeConv with relative node
positions). Output: 1 + k tokens per target, and the node offsets.

DANet: the templates (partner-USV views and common obstacles, fixed point sets stored in the model) are
encoded by the same MGNN; their tokens, tagged with their class, attend to each other (self-attention);
each target's tokens attend to themselves, then to the template tokens (cross-attention); the pooled result
gives the class logits (partner, obstacle, land, clutter). The partner probability is the match score.
"""

from __future__ import annotations

import logging

import torch
from torch import nn

logger = logging.getLogger(__name__)


def mlp(*sizes: int) -> nn.Sequential:
    """Linear + LayerNorm + GELU layers (the last Linear bare)."""
    layers: list[nn.Module] = []
    for k in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[k], sizes[k + 1]))
        if k < len(sizes) - 2:
            layers += [nn.LayerNorm(sizes[k + 1]), nn.GELU()]
    return nn.Sequential(*layers)


class EdgeConv(nn.Module):
    """Max over neighbours j of ReLU(A h_i + B h_j + E extra_ij), then a point-wise MLP (residual outside).

    The first layer of MLP([h_i, h_j - h_i, extra_ij]) split into its per-point parts, so only a sum and a
    max run per edge.
    """

    def __init__(self, dim: int, extra: int = 0) -> None:
        super().__init__()
        self.own = nn.Linear(dim, dim)
        self.other = nn.Linear(dim, dim, bias=False)
        self.extra = nn.Linear(extra, dim, bias=False) if extra else None
        self.post = mlp(dim, dim, dim)

    def forward(self, h: torch.Tensor, idx: torch.Tensor, extra: torch.Tensor | None = None) -> torch.Tensor:
        """``h`` (B, N, D); ``idx`` (B, N, K) neighbour indices; ``extra`` (B, N, K, E) edge features."""
        b, n, d = h.shape
        k = idx.shape[-1]
        other = self.other(h).reshape(b * n, d)
        flat = (idx + (torch.arange(b, device=h.device) * n).view(-1, 1, 1)).reshape(-1)
        edge = self.own(h).unsqueeze(2) + other[flat].view(b, n, k, d)
        if self.extra is not None and extra is not None:
            edge = edge + self.extra(extra)
        return self.post(torch.relu(edge).amax(dim=2))


class Mgnn(nn.Module):
    """Point graph encoder with ``k`` movable virtual nodes; returns (B, 1 + k, D) tokens and (B, k, 3) offsets."""

    def __init__(self, k_nodes: int, dim: int = 48, context: int = 8, knn: int = 6, max_offset: float = 1.0) -> None:
        super().__init__()
        self.k_nodes = k_nodes
        self.knn = knn
        self.max_offset = max_offset
        self.embed = mlp(4, dim // 2, dim)
        self.edge = EdgeConv(dim, extra=3)
        self.context = mlp(context, dim, dim)
        self.glob = mlp(2 * dim, dim, dim)
        if k_nodes > 0:
            self.offsets = nn.Linear(dim, 3 * k_nodes)
            self.attach_point = nn.Linear(dim, dim)
            self.attach_rel = nn.Linear(3, dim, bias=False)
            self.attach_post = mlp(dim, dim, dim)
            self.node_pos = nn.Linear(3, dim)
        self.node_graph = EdgeConv(dim, extra=3)

    def forward(self, points: torch.Tensor, context: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``points`` (B, N, 4) canonical x, y, z, intensity; ``context`` (B, C)."""
        batch, n = points.shape[0], points.shape[1]
        xyz = points[..., :3]
        h = self.embed(points)
        with torch.no_grad():
            sq = (xyz**2).sum(-1)
            d2 = sq.unsqueeze(2) + sq.unsqueeze(1) - 2.0 * (xyz @ xyz.transpose(1, 2))
            idx = torch.topk(-d2, self.knn + 1, dim=-1).indices[..., 1:]
        flat = (idx + (torch.arange(batch, device=points.device) * n).view(-1, 1, 1)).reshape(-1)
        rel_nb = xyz.reshape(-1, 3)[flat].view(batch, n, self.knn, 3) - xyz.unsqueeze(2)
        h = h + self.edge(h, idx, rel_nb)
        g = self.glob(torch.cat([h.amax(dim=1), self.context(context)], dim=-1))
        centroid = xyz.mean(dim=1)
        if self.k_nodes == 0:
            tokens = g.unsqueeze(1)
            positions = centroid.unsqueeze(1)
            offsets = xyz.new_zeros((batch, 0, 3))
        else:
            offsets = torch.tanh(self.offsets(g)).view(batch, self.k_nodes, 3) * self.max_offset
            nodes = centroid.unsqueeze(1) + offsets
            rel = xyz.unsqueeze(2) - nodes.unsqueeze(1)
            assign = (rel**2).sum(-1).argmin(dim=-1)
            attached = assign.unsqueeze(-1) == torch.arange(self.k_nodes, device=points.device).view(1, 1, -1)
            msg = torch.relu(self.attach_point(h).unsqueeze(2) + self.attach_rel(rel))
            msg = torch.where(attached.unsqueeze(-1), msg, torch.zeros_like(msg))
            node_feat = self.attach_post(msg.amax(dim=1)) + self.node_pos(offsets)
            tokens = torch.cat([g.unsqueeze(1), node_feat], dim=1)
            positions = torch.cat([centroid.unsqueeze(1), nodes], dim=1)
        m = tokens.shape[1]
        all_nodes = torch.arange(m, device=points.device).view(1, 1, m).expand(batch, m, m)
        rel_nodes = positions.unsqueeze(1) - positions.unsqueeze(2)
        tokens = tokens + self.node_graph(tokens, all_nodes, rel_nodes)
        return tokens, offsets


class AttentionBlock(nn.Module):
    """Pre-norm multi-head attention (queries attend to keys/values) and a feed-forward layer, both residual."""

    def __init__(self, dim: int, heads: int) -> None:
        super().__init__()
        self.heads = heads
        self.norm_q = nn.LayerNorm(dim)
        self.norm_kv = nn.LayerNorm(dim)
        self.q = nn.Linear(dim, dim)
        self.kv = nn.Linear(dim, 2 * dim)
        self.out = nn.Linear(dim, dim)
        self.ffn = nn.Sequential(nn.LayerNorm(dim), nn.Linear(dim, 2 * dim), nn.GELU(), nn.Linear(2 * dim, dim))

    def forward(self, x: torch.Tensor, context: torch.Tensor) -> torch.Tensor:
        """``x`` (B, M, D) queries; ``context`` (B, L, D) keys and values."""
        b, m, d = x.shape
        hd = d // self.heads
        q = self.q(self.norm_q(x)).view(b, m, self.heads, hd).transpose(1, 2)
        k, v = self.kv(self.norm_kv(context)).chunk(2, dim=-1)
        k = k.reshape(b, -1, self.heads, hd).transpose(1, 2)
        v = v.reshape(b, -1, self.heads, hd).transpose(1, 2)
        att = torch.softmax(q @ k.transpose(-1, -2) / hd**0.5, dim=-1)
        x = x + self.out((att @ v).transpose(1, 2).reshape(b, m, d))
        return x + self.ffn(x)


class MgnnDanet(nn.Module):
    """The whole network: MGNN features of targets and templates, DANet matching, class logits."""

    def __init__(
        self,
        k_nodes: int,
        template_points: torch.Tensor,
        template_context: torch.Tensor,
        template_classes: torch.Tensor,
        *,
        dim: int = 48,
        heads: int = 4,
        classes: int = 4,
    ) -> None:
        super().__init__()
        self.mgnn = Mgnn(k_nodes, dim=dim, context=template_context.shape[-1])
        self.register_buffer("template_points", template_points.clone())
        self.register_buffer("template_context", template_context.clone())
        self.register_buffer("template_classes", template_classes.clone().long())
        self.type_embed = nn.Embedding(classes, dim)
        self.template_self = AttentionBlock(dim, heads)
        self.target_self = AttentionBlock(dim, heads)
        self.cross = AttentionBlock(dim, heads)
        self.head = mlp(2 * dim, dim, classes)

    def template_tokens(self) -> torch.Tensor:
        """(1, T * (1 + k), D) template tokens after the templates' self-attention."""
        t_tokens, _ = self.mgnn(self.template_points, self.template_context)
        t_tokens = t_tokens + self.type_embed(self.template_classes).unsqueeze(1)
        t_tokens = t_tokens.reshape(1, -1, t_tokens.shape[-1])
        return self.template_self(t_tokens, t_tokens)

    def forward(
        self, points: torch.Tensor, context: torch.Tensor, templates: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Class logits (B, classes) and virtual-node offsets (B, k, 3) of a batch of targets.

        ``templates``: precomputed :meth:`template_tokens` (they depend on the weights only).
        """
        tokens, offsets = self.mgnn(points, context)
        t_tokens = self.template_tokens() if templates is None else templates
        x = self.target_self(tokens, tokens)
        x = self.cross(x, t_tokens.expand(x.shape[0], -1, -1))
        pooled = torch.cat([x.mean(dim=1), x.amax(dim=1)], dim=-1)
        return self.head(pooled), offsets


class Exported(nn.Module):
    """What the ONNX file holds: class probabilities and node offsets in metres; the template tokens, which
    depend on the weights only, are computed once and stored as a constant."""

    def __init__(self, net: MgnnDanet, scale_m: float) -> None:
        super().__init__()
        self.net = net
        self.scale_m = scale_m
        with torch.no_grad():
            self.register_buffer("templates", net.template_tokens())

    def forward(self, points: torch.Tensor, context: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``probs`` (B, classes) and ``nodes`` (B, k, 3) offsets from the centroid (m)."""
        logits, offsets = self.net(points, context, self.templates)
        return torch.softmax(logits, dim=-1), offsets * self.scale_m
