"""ThermalPoint network (paper III-A): MobileNet-style shared encoder to 1/8 resolution, a
detector decoder giving 65 cell logits (64 pixels of an 8x8 cell + dustbin) and a descriptor
decoder (D=256, L2-normalized) that is only used in training."""
import torch
import torch.nn as nn
import torch.nn.functional as F


def conv_bn_relu(cin, cout, k, stride=1, groups=1):
    return nn.Sequential(
        nn.Conv2d(cin, cout, k, stride=stride, padding=k // 2, groups=groups, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class DepthwiseSeparable(nn.Module):
    """Depthwise 3x3 (strided when downsampling) + pointwise 1x1, each with BN and ReLU."""

    def __init__(self, cin, cout, stride):
        super().__init__()
        self.dw = conv_bn_relu(cin, cin, 3, stride=stride, groups=cin)
        self.pw = conv_bn_relu(cin, cout, 1)

    def forward(self, x):
        return self.pw(self.dw(x))


# Channel widths: (stem, then the five depthwise-separable blocks). Strides of the blocks give
# 1/2, 1/4, 1/4, 1/8, 1/8. Chosen so that cv::dnn runs 640x512 in <= 25 ms on the 2-core CPU.
WIDTHS = {
    "base": (16, 32, 64, 64, 96, 128),
    "narrow": (16, 24, 48, 48, 64, 96),
    "tiny": (8, 16, 32, 32, 48, 64),
}
STRIDES = (2, 2, 1, 2, 1)


class ThermalPoint(nn.Module):
    def __init__(self, width="base", desc_dim=256):
        super().__init__()
        w = WIDTHS[width] if isinstance(width, str) else tuple(width)
        self.width_name = width if isinstance(width, str) else "custom"
        self.widths = w
        self.stem = conv_bn_relu(1, w[0], 3)
        blocks = []
        for i, s in enumerate(STRIDES):
            blocks.append(DepthwiseSeparable(w[i], w[i + 1], s))
        self.encoder = nn.Sequential(*blocks)
        c = w[-1]
        # Detector decoder: a depthwise-separable 3x3 block then 1x1 to 65 logits.
        self.det = nn.Sequential(DepthwiseSeparable(c, c, 1), nn.Conv2d(c, 65, 1))
        # Descriptor decoder (training only): same shape, 1x1 to D, L2-normalized.
        self.desc = nn.Sequential(DepthwiseSeparable(c, c, 1), nn.Conv2d(c, desc_dim, 1))

    def forward(self, x, with_desc=True):
        """x: N x 1 x H x W normalized image (H, W multiples of 8).
        Returns logits N x 65 x H/8 x W/8 and (optionally) descriptors N x D x H/8 x W/8."""
        f = self.encoder(self.stem(x))
        logits = self.det(f)
        if not with_desc:
            return logits, None
        d = F.normalize(self.desc(f), p=2, dim=1)
        return logits, d


class LogitsOnly(nn.Module):
    """Export wrapper: the ONNX graph ends at the 65-channel logits (softmax, dustbin removal
    and depth-to-space are done in C++ because OpenCV 4.6 cannot import dynamic DepthToSpace)."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, x):
        return self.net(x, with_desc=False)[0]


def heatmap_from_logits(logits):
    """Channel softmax over 65, drop the dustbin, depth-to-space -> N x H x W probabilities.
    Channel k of a cell is pixel (k // 8, k % 8) of that 8x8 cell (row-major), as in SuperPoint."""
    p = torch.softmax(logits, dim=1)[:, :64]
    return F.pixel_shuffle(p, 8)[:, 0]


def sample_descriptors(desc, pts, H, W):
    """Bilinear interpolation of the coarse descriptor map at pixel points (paper: bilinear
    instead of SuperPoint's bicubic). desc: 1 x D x Hc x Wc, pts: K x 2 (x, y) -> K x D."""
    gx = (pts[:, 0] + 0.5) / W * 2 - 1
    gy = (pts[:, 1] + 0.5) / H * 2 - 1
    grid = torch.stack([gx, gy], -1).view(1, 1, -1, 2)
    d = F.grid_sample(desc, grid, mode="bilinear", align_corners=False)[0, :, 0].t()
    return F.normalize(d, dim=1)
