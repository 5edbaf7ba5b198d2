"""Stage-2 pseudo-labels (paper III-B.2): homographic adaptation of the stage-1 detector
(SuperPoint) on real thermal frames, plus SIFT keypoints as extra labels."""
import cv2
import numpy as np
import torch

from .augment import sample_homography
from .model import heatmap_from_logits
from .normalization import normalize_image


def to8bit_stretch(img):
    """The project's one 16-to-8-bit conversion (same as baseline_detectors.cpp): per-image
    1st/99th percentile stretch to [0, 255] (= normalize_image * 255, rounded)."""
    return np.round(normalize_image(img) * 255.0).astype(np.uint8)


def nms_points(heat, radius, max_points, threshold, border=4):
    """Greedy box NMS by score on a heatmap -> K x 3 (x, y, score), best first."""
    H, W = heat.shape
    ys, xs = np.nonzero(heat > threshold)
    sc = heat[ys, xs]
    order = np.argsort(-sc, kind="stable")
    blocked = np.zeros((H, W), bool)
    out = []
    for i in order:
        x, y = xs[i], ys[i]
        if x < border or y < border or x >= W - border or y >= H - border or blocked[y, x]:
            continue
        out.append((x, y, sc[i]))
        blocked[max(0, y - radius):y + radius + 1, max(0, x - radius):x + radius + 1] = True
        if len(out) >= max_points:
            break
    return np.array(out, np.float32).reshape(-1, 3)


@torch.no_grad()
def homographic_adaptation(net, img, rng, n_homographies=24, strength=0.8):
    """Average of the detector heatmap over random homographies, each unwarped to the
    image frame (identity included). img: raw counts H x W."""
    H, W = img.shape
    acc = np.zeros((H, W), np.float64)
    cnt = np.zeros((H, W), np.float64)
    ones = np.ones((H, W), np.float32)
    batch, homs = [], []
    for i in range(n_homographies):
        Hm = np.eye(3) if i == 0 else sample_homography(rng, H, W, strength=strength)
        w = cv2.warpPerspective(img, Hm, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        batch.append(normalize_image(np.round(w).astype(np.uint16)))
        homs.append(Hm)
    x = torch.from_numpy(np.stack(batch)[:, None])
    logits, _ = net(x, with_desc=False)
    heat = heatmap_from_logits(logits).numpy()
    for Hm, h in zip(homs, heat):
        Hi = np.linalg.inv(Hm)
        # only the part of the warped image that saw real content counts
        m = cv2.warpPerspective(ones, Hm, (W, H), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT)
        acc += cv2.warpPerspective(h * m, Hi, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        cnt += cv2.warpPerspective(m, Hi, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
    return (acc / np.maximum(cnt, 1e-6)).astype(np.float32)


def sift_points(img, max_points=150):
    sift = cv2.SIFT_create(nfeatures=max_points)
    kps = sift.detect(to8bit_stretch(img), None)
    kps = sorted(kps, key=lambda k: -k.response)[:max_points]
    return np.array([[k.pt[0], k.pt[1]] for k in kps], np.float32).reshape(-1, 2)


def make_pseudo_labels(net, imgs, seed, n_homographies=24, max_points=300, nms_radius=4,
                       rel_threshold=0.015, n_sift=150, log=print):
    """Returns a list of K x 2 label point arrays, one per image."""
    net.eval()
    out = []
    for i, img in enumerate(imgs):
        rng = np.random.default_rng([seed, 77, i])
        heat = homographic_adaptation(net, img, rng, n_homographies)
        thr = max(rel_threshold, 0.0)
        ha = nms_points(heat, nms_radius, max_points, thr)[:, :2]
        sp = sift_points(img, n_sift) if n_sift > 0 else np.zeros((0, 2), np.float32)
        pts = np.vstack([ha, sp]) if len(sp) else ha
        out.append(pts.astype(np.float32))
        if i % 20 == 0:
            log(f"pseudo-labels {i}/{len(imgs)}: {len(ha)} from homographic adaptation, {len(sp)} SIFT")
    return out
