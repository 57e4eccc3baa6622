"""A small single-stage centre-point detector (stride-4 heat map + box regression) and its ONNX export head."""

from __future__ import annotations

import logging
import math

import torch
from torch import nn
from torch.nn import functional

logger = logging.getLogger(__name__)

OUTPUT_STRIDE = 4
MAX_STRIDE = 32
LOG_SIZE_CLAMP = 6.0


def conv_bn_relu(cin: int, cout: int, stride: int = 1, kernel: int = 3) -> nn.Sequential:
    """Convolution, batch normalisation, ReLU."""
    return nn.Sequential(
        nn.Conv2d(cin, cout, kernel, stride, kernel // 2, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class Residual(nn.Module):
    """Two 3x3 convolutions with an identity shortcut."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.body = nn.Sequential(conv_bn_relu(channels, channels), conv_bn_relu(channels, channels))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.body(x)


class CentreNet(nn.Module):
    """Backbone (strides 4..32), a top-down feature pyramid back to stride 4, and one shared head.

    The raw output is ``[B, C + 4, H/4, W/4]``: C class logits, then (dx, dy, log w, log h) in stride units.
    """

    def __init__(self, num_classes: int, in_channels: int = 1, width: tuple[int, ...] = (16, 32, 64, 96, 128)):
        super().__init__()
        w0, w4, w8, w16, w32 = width
        n16, n8, n4 = 64, 48, 32
        self.num_classes = num_classes
        self.in_channels = in_channels
        self.stem = nn.Sequential(conv_bn_relu(in_channels, w0, 2), conv_bn_relu(w0, w4, 2), conv_bn_relu(w4, w4))
        self.down8 = nn.Sequential(conv_bn_relu(w4, w8, 2), Residual(w8))
        self.down16 = nn.Sequential(conv_bn_relu(w8, w16, 2), Residual(w16))
        self.down32 = nn.Sequential(conv_bn_relu(w16, w32, 2), conv_bn_relu(w32, w32))
        self.lat16, self.top32, self.fuse16 = (
            conv_bn_relu(w16, n16, kernel=1),
            conv_bn_relu(w32, n16, kernel=1),
            conv_bn_relu(n16, n16),
        )
        self.lat8, self.top16, self.fuse8 = (
            conv_bn_relu(w8, n8, kernel=1),
            conv_bn_relu(n16, n8, kernel=1),
            conv_bn_relu(n8, n8),
        )
        self.lat4, self.top8, self.fuse4 = (
            conv_bn_relu(w4, n4, kernel=1),
            conv_bn_relu(n8, n4, kernel=1),
            conv_bn_relu(n4, n4),
        )
        self.head = nn.Sequential(conv_bn_relu(n4, n4), nn.Conv2d(n4, num_classes + 4, 1))
        final = self.head[-1]
        assert isinstance(final, nn.Conv2d) and final.bias is not None
        with torch.no_grad():
            final.bias[:num_classes] = -math.log((1 - 0.01) / 0.01)
            final.bias[num_classes:] = 0.0

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        c4 = self.stem(x)
        c8 = self.down8(c4)
        c16 = self.down16(c8)
        c32 = self.down32(c16)
        p16 = self.fuse16(self.lat16(c16) + functional.interpolate(self.top32(c32), scale_factor=2.0, mode="nearest"))
        p8 = self.fuse8(self.lat8(c8) + functional.interpolate(self.top16(p16), scale_factor=2.0, mode="nearest"))
        p4 = self.fuse4(self.lat4(c4) + functional.interpolate(self.top8(p8), scale_factor=2.0, mode="nearest"))
        return self.head(p4)


class YoloV8Head(nn.Module):
    """Wraps a CentreNet for export in the YOLOv8 layout ``[B, 4 + C, N]``: (cx, cy, w, h) in input pixels, then
    per-class scores, zero except at 3x3 local maxima of each class's heat map (so NMS has little left to do).
    """

    def __init__(self, net: CentreNet, height: int, width: int) -> None:
        super().__init__()
        self.net = net
        gh, gw = height // OUTPUT_STRIDE, width // OUTPUT_STRIDE
        ys, xs = torch.meshgrid(
            torch.arange(gh, dtype=torch.float32), torch.arange(gw, dtype=torch.float32), indexing="ij"
        )
        self.register_buffer("grid", torch.stack([xs, ys]).reshape(1, 2, gh * gw))

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        raw = self.net(images)
        b, _, gh, gw = raw.shape
        c = self.net.num_classes
        heat = torch.sigmoid(raw[:, :c])
        peaks = (heat == functional.max_pool2d(heat, 3, stride=1, padding=1)).to(heat.dtype)
        scores = (heat * peaks).reshape(b, c, gh * gw)
        reg = raw[:, c:].reshape(b, 4, gh * gw)
        centre = (self.grid + reg[:, :2]) * OUTPUT_STRIDE
        size = torch.exp(reg[:, 2:].clamp(max=LOG_SIZE_CLAMP)) * OUTPUT_STRIDE
        return torch.cat([centre, size, scores], dim=1)
