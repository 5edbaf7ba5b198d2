"""Batch construction for both stages and real-image loading / pseudo-labelling."""
import glob
import os
import cv2
import numpy as np
import torch

from .augment import (photometric, points_to_label, sample_homography, warp_image, warp_points)
from .normalization import normalize_image
from .synthetic import render_shapes

REAL_SIZE = (240, 320)  # H, W: real frames are resized to the paper's evaluation size


def list_real_images(folder, holdout_every=5):
    """Sorted 16-bit frames of `folder`; every `holdout_every`-th frame (index % n == n - 1) is
    held out of training so that the benchmark can be run on unseen frames."""
    files = sorted(glob.glob(os.path.join(folder, "*.tif*")) + glob.glob(os.path.join(folder, "*.png")))
    if holdout_every and holdout_every > 1:
        train = [f for i, f in enumerate(files) if i % holdout_every != holdout_every - 1]
        held = [f for i, f in enumerate(files) if i % holdout_every == holdout_every - 1]
        return train, held
    return files, []


def list_sim_images(folder):
    """Sorted 16-bit frames of a simulator output (its mav0/cam0/data) or of a plain folder."""
    cam = os.path.join(folder, "mav0", "cam0", "data")
    return list_real_images(cam if os.path.isdir(cam) else folder, holdout_every=0)[0]


def load_real(path, size=REAL_SIZE):
    im = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if im is None:
        raise IOError(f"cannot read image {path}")
    if im.ndim == 3:
        im = cv2.cvtColor(im, cv2.COLOR_BGR2GRAY)
    return cv2.resize(im.astype(np.float64), (size[1], size[0]), interpolation=cv2.INTER_AREA)


def crop_homography(rng, srcH, srcW, H, W, strength):
    """A homography that maps a random H x W window of the source image (with a random
    viewpoint change) into the H x W training crop."""
    Hm = sample_homography(rng, srcH, srcW, strength=strength)
    x0 = rng.uniform(0, max(srcW - W, 0))
    y0 = rng.uniform(0, max(srcH - H, 0))
    T = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1]], np.float64)
    return T @ Hm


def synthetic_batch(rng, n, H, W, noise_set, homography_strength=0.5):
    imgs, labels = [], []
    for _ in range(n):
        img, pts = render_shapes(rng, H, W)
        if homography_strength > 0 and rng.random() < 0.5:
            Hm = sample_homography(rng, H, W, strength=homography_strength)
            img = warp_image(img, Hm, H, W)
            pts = warp_points(Hm, pts)
        img = photometric(rng, img, noise_set)
        imgs.append(normalize_image(np.round(img).astype(np.uint16)))
        labels.append(points_to_label(pts, H, W))
    return torch.from_numpy(np.stack(imgs)[:, None]), torch.from_numpy(np.stack(labels))


def real_pair_batch(rng, n, H, W, real_imgs, real_pts, noise_set, strength=0.7):
    """Pairs (A, B) of crops of real frames under random homographies with independent
    photometric augmentation; labels are the warped pseudo-labels; H_ab maps A into B."""
    A, B, LA, LB, Hab = [], [], [], [], []
    for _ in range(n):
        k = rng.integers(0, len(real_imgs))
        src, pts = real_imgs[k], real_pts[k]
        sh, sw = src.shape
        Ha = crop_homography(rng, sh, sw, H, W, strength * 0.5)
        Hb = crop_homography(rng, sh, sw, H, W, strength)
        for Hm, out, lab in ((Ha, A, LA), (Hb, B, LB)):
            im = photometric(rng, warp_image(src, Hm, H, W), noise_set)
            out.append(normalize_image(np.round(im).astype(np.uint16)))
            lab.append(points_to_label(warp_points(Hm, pts), H, W))
        Hab.append(Hb @ np.linalg.inv(Ha))
    t = lambda x: torch.from_numpy(np.stack(x))
    return t(A)[:, None], t(B)[:, None], t(LA), t(LB), t(Hab).float()


def synthetic_pair_batch(rng, n, H, W, noise_set, strength=0.7):
    A, B, LA, LB, Hab = [], [], [], [], []
    for _ in range(n):
        img, pts = render_shapes(rng, H, W)
        Hb = sample_homography(rng, H, W, strength=strength)
        for Hm, out, lab in ((np.eye(3), A, LA), (Hb, B, LB)):
            im = photometric(rng, warp_image(img, Hm, H, W), noise_set)
            out.append(normalize_image(np.round(im).astype(np.uint16)))
            lab.append(points_to_label(warp_points(Hm, pts), H, W))
        Hab.append(Hb)
    t = lambda x: torch.from_numpy(np.stack(x))
    return t(A)[:, None], t(B)[:, None], t(LA), t(LB), t(Hab).float()
