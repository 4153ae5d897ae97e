"""ResNet-18/34/50 with torchvision's parameter names (``conv1``, ``bn1``, ``layer1.0.conv1`` …,
``downsample.0/1``), so ``backbone.load_state_dict(torch.load("resnet50-….pth"), strict=False)`` takes a
user-supplied ImageNet checkpoint (its ``fc.*`` entries are the only unexpected keys: the classifier is
not part of a feature backbone, and an unused parameter would break DDP). Nothing is downloaded. ``forward``
returns the last three stages (strides 8, 16, 32):
``[B, C2, H/8, W/8]``, ``[B, C3, H/16, W/16]``, ``[B, C4, H/32, W/32]``.

Inference (``fast``, eval mode, no autograd): every BatchNorm is folded into the convolution before it
(w' = w·γ/σ, b' = β − μ·γ/σ, computed once per set of weights: ``ParameterCache``) and the convolutions run in
channels-last memory order, which oneDNN's CPU kernels prefer; one pass over each activation instead of three.
"""

from __future__ import annotations

from typing import cast

import torch
import torch.nn.functional as F
from torch import nn

from .inference_cache import ParameterCache


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, inplanes: int, planes: int, stride: int = 1, downsample: nn.Sequential | None = None) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.relu = nn.ReLU(inplace=True)
        self.conv2 = nn.Conv2d(planes, planes, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        idt = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        return self.relu(self.bn2(self.conv2(out)) + idt)


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, inplanes: int, planes: int, stride: int = 1, downsample: nn.Sequential | None = None) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, stride, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.conv3 = nn.Conv2d(planes, planes * 4, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(planes * 4)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        idt = x if self.downsample is None else self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        return self.relu(self.bn3(self.conv3(out)) + idt)


_LAYOUT: dict[str, tuple[type[BasicBlock] | type[Bottleneck], tuple[int, int, int, int]]] = {
    "resnet18": (BasicBlock, (2, 2, 2, 2)),
    "resnet34": (BasicBlock, (3, 4, 6, 3)),
    "resnet50": (Bottleneck, (3, 4, 6, 3)),
}


class ResNet(nn.Module):
    def __init__(self, name: str = "resnet50", width: int = 64) -> None:
        super().__init__()
        block, layers = _LAYOUT[name]
        self.inplanes = width
        self.conv1 = nn.Conv2d(3, width, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        self.layer1 = self._make_layer(block, width, layers[0])
        self.layer2 = self._make_layer(block, width * 2, layers[1], 2)
        self.layer3 = self._make_layer(block, width * 4, layers[2], 2)
        self.layer4 = self._make_layer(block, width * 8, layers[3], 2)
        self.out_channels = [width * 2 * block.expansion, width * 4 * block.expansion, width * 8 * block.expansion]
        self.fast = True  # False: the module-by-module computation in eval mode too
        self._folded: ParameterCache[dict[nn.Conv2d, tuple[torch.Tensor, torch.Tensor]]] = ParameterCache()
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def _make_layer(
        self, block: type[BasicBlock] | type[Bottleneck], planes: int, blocks: int, stride: int = 1
    ) -> nn.Sequential:
        down = None
        if stride != 1 or self.inplanes != planes * block.expansion:
            down = nn.Sequential(
                nn.Conv2d(self.inplanes, planes * block.expansion, 1, stride, bias=False),
                nn.BatchNorm2d(planes * block.expansion),
            )
        mods = [block(self.inplanes, planes, stride, down)]
        self.inplanes = planes * block.expansion
        mods += [block(self.inplanes, planes) for _ in range(1, blocks)]
        return nn.Sequential(*mods)

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        """The last three stages (strides 8, 16, 32)."""
        return self.features(x)[1:]

    def features(self, x: torch.Tensor) -> list[torch.Tensor]:
        """All four stages (strides 4, 8, 16, 32); channels ``[width·e] + out_channels``."""
        if self.fast and not self.training and not torch.is_grad_enabled():
            return self._folded_features(x)
        s0 = self.relu(self.bn1(self.conv1(x)))
        s1 = self.layer1(self.maxpool(s0))
        s2 = self.layer2(s1)
        s3 = self.layer3(s2)
        return [s1, s2, s3, self.layer4(s3)]

    def _conv_bn_pairs(self) -> list[tuple[nn.Conv2d, nn.BatchNorm2d]]:
        """Every convolution with the BatchNorm after it: every block registers each ``bn`` right after its
        ``conv`` (and ``downsample`` as conv, bn), so the two kinds pair up in module order."""
        convs = [m for m in self.modules() if isinstance(m, nn.Conv2d)]
        bns = [m for m in self.modules() if isinstance(m, nn.BatchNorm2d)]
        return list(zip(convs, bns, strict=True))

    def _fold(self) -> dict[nn.Conv2d, tuple[torch.Tensor, torch.Tensor]]:
        """conv → (weight, bias) with its BatchNorm folded in, weights channels-last."""
        out = {}
        for conv, bn in self._conv_bn_pairs():
            mean, var = _running_stats(bn)
            scale = bn.weight / torch.sqrt(var + bn.eps)
            w = (conv.weight * scale[:, None, None, None]).contiguous(memory_format=torch.channels_last)
            out[conv] = (w, bn.bias - mean * scale)
        return out

    def _folded_features(self, x: torch.Tensor) -> list[torch.Tensor]:
        # the folded weights' inputs: an optimiser step, load_state_dict or a statistics update invalidates them
        tensors = [t for c, bn in self._conv_bn_pairs() for t in (c.weight, bn.weight, bn.bias, *_running_stats(bn))]
        folded = self._folded.get(tensors, self._fold)

        def conv(c: nn.Conv2d, t: torch.Tensor, relu: bool = True) -> torch.Tensor:
            y = F.conv2d(t, folded[c][0], folded[c][1], c.stride, c.padding)
            return F.relu(y, inplace=True) if relu else y

        s0 = conv(self.conv1, x.contiguous(memory_format=torch.channels_last))
        t = self.maxpool(s0)
        stages = []
        for layer in (self.layer1, self.layer2, self.layer3, self.layer4):
            for blk in cast("list[BasicBlock | Bottleneck]", layer):  # the blocks _make_layer put there
                down = blk.downsample
                idt = t if down is None else conv(cast(nn.Conv2d, down[0]), t, relu=False)
                y = conv(blk.conv1, t)
                if isinstance(blk, Bottleneck):
                    y = conv(blk.conv2, y)
                    y = conv(blk.conv3, y, relu=False)
                else:
                    y = conv(blk.conv2, y, relu=False)
                t = F.relu(y + idt, inplace=True)
            stages.append(t)
        return stages


def _running_stats(bn: nn.BatchNorm2d) -> tuple[torch.Tensor, torch.Tensor]:
    """``(running_mean, running_var)``: always tracked here (the default ``track_running_stats``)."""
    mean, var = bn.running_mean, bn.running_var
    assert mean is not None and var is not None, "a BatchNorm without running statistics"
    return mean, var
