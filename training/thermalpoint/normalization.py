"""The ONE normalization of network input, identical to src/tptio/frontend/image_normalization.cpp.

Per image: lo = value at sorted index floor(0.01 * (N - 1)), hi = value at sorted index
floor(0.99 * (N - 1)) (lower nearest-rank percentiles, exact, no interpolation), then
out = clip((v - lo) / max(hi - lo, 1), 0, 1) as float32. Applies to the raw values of 16-bit
or 8-bit images alike (no 8-bit conversion in between)."""
import numpy as np

LOW_PERCENTILE = 0.01
HIGH_PERCENTILE = 0.99


def percentile_bounds(img):
    v = np.asarray(img).reshape(-1)
    n = v.size
    ilo = int(np.floor(LOW_PERCENTILE * (n - 1)))
    ihi = int(np.floor(HIGH_PERCENTILE * (n - 1)))
    part = np.partition(v, (ilo, ihi))
    return float(part[ilo]), float(part[ihi])


def normalize_image(img):
    """img: H x W uint16 / uint8 (or float holding integer counts) -> float32 in [0, 1]."""
    lo, hi = percentile_bounds(img)
    scale = 1.0 / max(hi - lo, 1.0)
    out = (np.asarray(img, dtype=np.float32) - np.float32(lo)) * np.float32(scale)
    return np.clip(out, 0.0, 1.0).astype(np.float32)
