"""Quick repeatability check in Python (SuperPoint protocol, the paper's setting (a): 240x320,
top 500, NMS 8, eps 3) on held-out real frames, for model selection during training. The
reference numbers are `tptio bench detectors` (C++), which uses the same protocol."""
import argparse
import sys

import cv2
import numpy as np
import torch

from .augment import photometric, sample_homography
from .data import list_real_images, load_real
from .model import ThermalPoint, heatmap_from_logits
from .normalization import normalize_image
from .pseudo_labels import nms_points

THRESHOLD = 1e-6


def detect(net, img16, mask, k, nms):
    x = torch.from_numpy(normalize_image(img16)[None, None])
    with torch.no_grad():
        h = heatmap_from_logits(net(x, with_desc=False)[0])[0].numpy()
    h = h * (mask > 0)
    return nms_points(h, nms, k, THRESHOLD)[:, :2]


def repeatability(pa, pb, H, eps):
    if len(pa) == 0 and len(pb) == 0:
        return 0.0
    wa = cv2.perspectiveTransform(pa[None].astype(np.float64), H)[0] if len(pa) else np.zeros((0, 2))
    wb = cv2.perspectiveTransform(pb[None].astype(np.float64), np.linalg.inv(H))[0] if len(pb) else np.zeros((0, 2))
    ca = sum(np.min(np.linalg.norm(pb - p, axis=1)) <= eps for p in wa) if len(pb) else 0
    cb = sum(np.min(np.linalg.norm(pa - p, axis=1)) <= eps for p in wb) if len(pa) else 0
    return (ca + cb) / (len(pa) + len(pb))


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--ckpt", nargs="+", required=True)
    p.add_argument("--data", required=True)
    p.add_argument("--top", type=int, default=500)
    p.add_argument("--nms", type=int, default=8)
    p.add_argument("--eps", type=float, default=3.0)
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    _, held = list_real_images(a.data)
    for ck in a.ckpt:
        state = torch.load(ck)
        net = ThermalPoint(state.get("width", "base"))
        net.load_state_dict(state["model"])
        net.eval()
        reps = []
        for i, f in enumerate(held):
            rng = np.random.default_rng([5, i])
            img = load_real(f)
            Hh, W = img.shape
            Hm = sample_homography(rng, Hh, W, strength=0.6)
            b = cv2.warpPerspective(img, Hm, (W, Hh), borderMode=cv2.BORDER_REPLICATE)
            A = np.round(photometric(rng, img, None, strength=0.5)).astype(np.uint16)
            B = np.round(photometric(rng, b, None)).astype(np.uint16)
            ones = np.ones((Hh, W), np.uint8)
            mB = cv2.warpPerspective(ones, Hm, (W, Hh), flags=cv2.INTER_NEAREST)
            mA = cv2.warpPerspective(ones, np.linalg.inv(Hm), (W, Hh), flags=cv2.INTER_NEAREST)
            reps.append(repeatability(detect(net, A, mA, a.top, a.nms), detect(net, B, mB, a.top, a.nms), Hm, a.eps))
        print(f"{ck}: repeatability {np.mean(reps):.3f} on {len(held)} held-out frames")
    return 0


if __name__ == "__main__":
    sys.exit(main())
