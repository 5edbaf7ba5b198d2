"""Augmentation: the paper's Eq. 2 FPN noise (I~ = I + n, n from a noise set of >= 1000
images: simulated column FPN and flat low-gradient scenes), photometric changes in raw counts
(contrast, brightness, gain/offset, Gaussian noise, blur, NUC-like level jumps) and random
homographies (SuperPoint-style sampling)."""
import os
import cv2
import numpy as np

NOISE_SET_SIZE = 1000
NOISE_SHAPE = (192, 256)  # stored size; cropped / resized to the training image


def _column_fpn(rng, H, W):
    """Column fixed-pattern noise: per-column offsets (white + random-walk), a few strong
    stripes / bands, weak row noise. Unit-ish amplitude (std ~ 1)."""
    col = rng.standard_normal(W) * rng.uniform(0.3, 1.0)
    col += np.cumsum(rng.standard_normal(W)) * rng.uniform(0.0, 0.15)
    col -= col.mean()
    n_stripes = rng.integers(0, 8)
    for _ in range(n_stripes):
        c = rng.integers(0, W)
        w = rng.integers(1, 4)
        col[c:c + w] += rng.choice([-1, 1]) * rng.uniform(1.5, 4.0)
    n = np.tile(col[None, :], (H, 1))
    n += np.tile(rng.standard_normal((H, 1)) * rng.uniform(0.0, 0.3), (1, W))
    # column gain drift along the rows (vertical shading)
    n *= 1.0 + np.linspace(-1, 1, H)[:, None] * rng.uniform(-0.3, 0.3)
    return n


def _flat_scene(rng, H, W):
    """A flat, low-gradient scene (a wall): smooth blotches + vignetting + fine grain, the
    non-uniformity left when a camera faces a uniform surface."""
    s = rng.integers(3, 12)
    small = rng.standard_normal((max(2, H // s), max(2, W // s)))
    n = cv2.resize(small, (W, H), interpolation=cv2.INTER_CUBIC)
    n = cv2.GaussianBlur(n, (0, 0), rng.uniform(1.0, 4.0))
    yy, xx = np.mgrid[0:H, 0:W]
    r2 = ((xx - W / 2) / W) ** 2 + ((yy - H / 2) / H) ** 2
    n += rng.uniform(-2, 2) * r2
    n += rng.standard_normal((H, W)) * rng.uniform(0.05, 0.3)
    return n


def build_noise_set(path, n=NOISE_SET_SIZE, seed=1234, shape=NOISE_SHAPE):
    """Procedurally generates (seeded) and caches the noise set: half column FPN, a quarter flat
    scenes, a quarter both. Each image is zero-mean with unit std, float16."""
    if os.path.exists(path):
        arr = np.load(path, mmap_mode="r")
        if arr.shape[0] >= n and arr.shape[1:] == shape:
            return arr
    rng = np.random.default_rng(seed)
    H, W = shape
    out = np.empty((n, H, W), np.float16)
    for i in range(n):
        k = i % 4
        if k in (0, 1):
            z = _column_fpn(rng, H, W)
        elif k == 2:
            z = _flat_scene(rng, H, W)
        else:
            z = _column_fpn(rng, H, W) + _flat_scene(rng, H, W)
        z = z - z.mean()
        z = z / max(z.std(), 1e-6)
        out[i] = z.astype(np.float16)
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    tmp = path + ".tmp.npy"
    np.save(tmp, out)
    os.replace(tmp, path)
    return np.load(path, mmap_mode="r")


def sample_noise(rng, noise_set, H, W):
    """One noise image for an H x W training image: random crop (or resize if larger)."""
    z = np.asarray(noise_set[rng.integers(0, noise_set.shape[0])], np.float32)
    nh, nw = z.shape
    if H <= nh and W <= nw:
        y, x = rng.integers(0, nh - H + 1), rng.integers(0, nw - W + 1)
        z = z[y:y + H, x:x + W]
    else:
        # column FPN must stay column-like: resize keeps vertical structure
        z = cv2.resize(z, (W, H), interpolation=cv2.INTER_NEAREST)
    if rng.random() < 0.5:
        z = z[:, ::-1]
    return z


def robust_contrast(img):
    lo, hi = np.percentile(img, [1, 99])
    return max(hi - lo, 1.0)


def photometric(rng, img, noise_set, p_fpn=0.7, strength=1.0):
    """img: float64 raw counts. Returns a float64 augmented image in raw counts, clipped to
    the 16-bit range (the network sees it through the shared normalization)."""
    img = img.astype(np.float64).copy()
    H, W = img.shape
    c = robust_contrast(img)
    # gain / offset (AGC / NUC changes) and contrast around the mean
    if rng.random() < 0.8:
        m = img.mean()
        img = (img - m) * rng.uniform(0.6, 1.6) ** strength + m + rng.uniform(-0.5, 0.5) * c * strength
    if rng.random() < 0.4:
        # brightness: global offset in counts
        img += rng.uniform(-500, 500)
    # Eq. 2: additive non-uniform noise from the noise set, amplitude relative to the contrast
    if noise_set is not None and rng.random() < p_fpn:
        img += sample_noise(rng, noise_set, H, W) * c * rng.uniform(0.01, 0.08) * strength
    # NUC-like level jump: a block of columns or rows shifted by a constant
    if rng.random() < 0.2 * strength:
        if rng.random() < 0.5:
            x0 = rng.integers(0, W); img[:, x0:] += rng.uniform(-0.1, 0.1) * c
        else:
            y0 = rng.integers(0, H); img[y0:, :] += rng.uniform(-0.1, 0.1) * c
    if rng.random() < 0.3:
        img = cv2.GaussianBlur(img, (0, 0), rng.uniform(0.3, 1.2))
    # temporal (white) noise
    img += rng.standard_normal((H, W)) * c * rng.uniform(0.0, 0.03) * strength
    return np.clip(img, 0, 65535)


def sample_homography(rng, H, W, strength=1.0, perspective=0.1, scale=(0.8, 1.25),
                      rotation=np.pi / 8, translation=0.15):
    """Random homography mapping image coordinates of the source into the target image,
    centre-preserving scale/rotation, translation and perspective corner jitter."""
    s = np.exp(rng.uniform(np.log(scale[0]), np.log(scale[1])) * strength)
    a = rng.uniform(-rotation, rotation) * strength
    cx, cy = W / 2.0, H / 2.0
    C = np.array([[1, 0, -cx], [0, 1, -cy], [0, 0, 1]])
    R = np.array([[s * np.cos(a), -s * np.sin(a), 0], [s * np.sin(a), s * np.cos(a), 0], [0, 0, 1]])
    T = np.array([[1, 0, cx + rng.uniform(-translation, translation) * W * strength],
                  [0, 1, cy + rng.uniform(-translation, translation) * H * strength], [0, 0, 1]])
    src = np.float32([[0, 0], [W, 0], [W, H], [0, H]])
    dst = src + rng.uniform(-perspective, perspective, (4, 2)).astype(np.float32) * np.float32([W, H]) * strength
    P = cv2.getPerspectiveTransform(src, dst)
    return T @ R @ C @ P


def warp_points(Hm, pts):
    if len(pts) == 0:
        return np.zeros((0, 2), np.float32)
    p = np.hstack([pts, np.ones((len(pts), 1))]) @ Hm.T
    return (p[:, :2] / p[:, 2:3]).astype(np.float32)


def warp_image(img, Hm, H, W, border_value=None):
    """Warps with edge replication (so that warping does not create fake borders/corners)."""
    return cv2.warpPerspective(img, Hm, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def valid_mask(Hm, srcH, srcW, H, W):
    m = np.ones((srcH, srcW), np.uint8)
    return cv2.warpPerspective(m, Hm, (W, H), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT) > 0


def points_to_label(pts, H, W):
    lab = np.zeros((H, W), np.float32)
    if len(pts):
        q = np.round(pts).astype(int)
        ok = (q[:, 0] >= 0) & (q[:, 0] < W) & (q[:, 1] >= 0) & (q[:, 1] < H)
        q = q[ok]
        lab[q[:, 1], q[:, 0]] = 1.0
    return lab
