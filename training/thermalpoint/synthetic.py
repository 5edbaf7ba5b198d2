"""Stage-1 data: MagicPoint-style synthetic shapes with known corners, rendered thermal-like.

Thermal-like means: smooth (blurred, heat diffuses), low contrast (shape-to-background
differences of tens to hundreds of raw counts on a ~6000-8000 count baseline, like the 14-bit
FLIR frames), smooth low-frequency background gradients, no sharp texture. Labels are the
corners: polygon vertices, star centre and tips, checkerboard inner corners, line end points
(ellipses have none). Corners covered by a later shape are removed."""
import cv2
import numpy as np


def _rand_color(rng, base, contrast):
    # at least 0.25 * contrast away from the baseline so that labelled corners are visible
    return base + rng.choice([-1.0, 1.0]) * rng.uniform(0.25, 1.0) * contrast


def _keep_visible(pts, H, W, margin=1):
    if len(pts) == 0:
        return np.zeros((0, 2), np.float32)
    pts = np.asarray(pts, np.float32).reshape(-1, 2)
    ok = (pts[:, 0] >= margin) & (pts[:, 0] < W - margin) & (pts[:, 1] >= margin) & (pts[:, 1] < H - margin)
    return pts[ok]


def _convex_polygon(rng, H, W, n):
    c = np.array([rng.uniform(0, W), rng.uniform(0, H)])
    r = rng.uniform(0.08, 0.3) * min(H, W)
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    # reject nearly collinear / too sharp configurations by enforcing angular gaps
    if np.min(np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))) < 0.35:
        return None
    rad = r * rng.uniform(0.6, 1.0, n)
    return np.stack([c[0] + rad * np.cos(ang), c[1] + rad * np.sin(ang)], 1)


def render_shapes(rng, H, W, ss=2):
    """Returns (float64 image in raw counts, K x 2 corner points (x, y))."""
    Hs, Ws = H * ss, W * ss
    base = rng.uniform(5000, 9000)
    contrast = rng.uniform(40, 600)
    # smooth background: low-frequency random field + linear gradient
    small = rng.standard_normal((max(2, H // 24), max(2, W // 24)))
    bg = cv2.resize(small, (Ws, Hs), interpolation=cv2.INTER_CUBIC) * contrast * 0.25
    yy, xx = np.mgrid[0:Hs, 0:Ws]
    bg += (rng.uniform(-1, 1) * xx / Ws + rng.uniform(-1, 1) * yy / Hs) * contrast * 0.5
    img = bg + base
    corners = []  # list of arrays in supersampled coordinates
    n_shapes = rng.integers(2, 7)
    kinds = rng.choice(["polygon", "star", "checker", "lines", "ellipse", "cube"], size=n_shapes,
                       p=[0.3, 0.12, 0.15, 0.18, 0.12, 0.13])
    for kind in kinds:
        mask = np.zeros((Hs, Ws), np.uint8)
        new_pts = []
        val = _rand_color(rng, base, contrast)
        if kind == "polygon":
            poly = _convex_polygon(rng, Hs, Ws, int(rng.integers(3, 6)))
            if poly is None:
                continue
            cv2.fillPoly(mask, [np.round(poly * 16).astype(np.int32)], 255, cv2.LINE_8, shift=4)
            new_pts = poly
        elif kind == "star":
            c = np.array([rng.uniform(0, Ws), rng.uniform(0, Hs)])
            n = int(rng.integers(3, 6))
            r = rng.uniform(0.1, 0.3) * min(Hs, Ws)
            ang = np.sort(rng.uniform(0, 2 * np.pi, n))
            if np.min(np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))) < 0.5:
                continue
            tips = np.stack([c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)], 1)
            t = int(rng.integers(2, 5)) * ss
            for p in tips:
                cv2.line(mask, tuple(np.round(c).astype(int)), tuple(np.round(p).astype(int)), 255, t)
            new_pts = np.vstack([c[None], tips])
        elif kind == "checker":
            rows, cols = int(rng.integers(3, 6)), int(rng.integers(3, 6))
            cell = rng.uniform(0.06, 0.14) * min(Hs, Ws)
            x0, y0 = rng.uniform(-cell, Ws - cols * cell), rng.uniform(-cell, Hs - rows * cell)
            gx, gy = np.meshgrid(np.arange(cols + 1) * cell + x0, np.arange(rows + 1) * cell + y0)
            grid = np.stack([gx.ravel(), gy.ravel()], 1)
            # random affine-ish perspective of the board
            src = np.float32([[x0, y0], [x0 + cols * cell, y0], [x0, y0 + rows * cell], [x0 + cols * cell, y0 + rows * cell]])
            dst = src + rng.uniform(-0.15, 0.15, (4, 2)).astype(np.float32) * cell * 2
            Hm = cv2.getPerspectiveTransform(src, dst.astype(np.float32))
            g = cv2.perspectiveTransform(grid[None].astype(np.float64), Hm)[0].reshape(rows + 1, cols + 1, 2)
            val2 = _rand_color(rng, base, contrast)
            board = np.zeros((Hs, Ws), np.float64)
            for i in range(rows):
                for j in range(cols):
                    quad = np.array([g[i, j], g[i, j + 1], g[i + 1, j + 1], g[i + 1, j]])
                    m = np.zeros((Hs, Ws), np.uint8)
                    cv2.fillPoly(m, [np.round(quad * 16).astype(np.int32)], 255, cv2.LINE_8, shift=4)
                    board[m > 0] = val if (i + j) % 2 == 0 else val2
                    mask |= m
            img = np.where(mask > 0, board, img)
            new_pts = g.reshape(-1, 2)
            # cover old corners and record new ones
            corners = [c_[mask[np.clip(c_[:, 1].astype(int), 0, Hs - 1), np.clip(c_[:, 0].astype(int), 0, Ws - 1)] == 0] for c_ in corners]
            corners.append(np.asarray(new_pts))
            continue
        elif kind == "lines":
            n = int(rng.integers(1, 4))
            pts = []
            for _ in range(n):
                p1 = np.array([rng.uniform(0, Ws), rng.uniform(0, Hs)])
                ang = rng.uniform(0, np.pi * 2)
                L = rng.uniform(0.2, 0.6) * min(Hs, Ws)
                p2 = p1 + L * np.array([np.cos(ang), np.sin(ang)])
                t = int(rng.integers(2, 5)) * ss
                cv2.line(mask, tuple(np.round(p1).astype(int)), tuple(np.round(p2).astype(int)), 255, t)
                pts += [p1, p2]
            new_pts = np.array(pts)
        elif kind == "ellipse":
            c = (int(rng.uniform(0, Ws)), int(rng.uniform(0, Hs)))
            ax = (int(rng.uniform(0.05, 0.2) * min(Hs, Ws)), int(rng.uniform(0.05, 0.2) * min(Hs, Ws)))
            cv2.ellipse(mask, c, ax, rng.uniform(0, 180), 0, 360, 255, -1)
            new_pts = np.zeros((0, 2))
        elif kind == "cube":
            # three visible faces of a box: parallelogram construction, 7 corners
            c = np.array([rng.uniform(0.2, 0.8) * Ws, rng.uniform(0.2, 0.8) * Hs])
            s = rng.uniform(0.1, 0.25) * min(Hs, Ws)
            a = [rng.uniform(0, 2 * np.pi)]
            a += [a[0] + rng.uniform(1.8, 2.4), a[0] + rng.uniform(3.9, 4.5)]
            v = [s * rng.uniform(0.7, 1.2) * np.array([np.cos(t), np.sin(t)]) for t in a]
            faces = [(0, 1), (1, 2), (2, 0)]
            outer = []
            for k, (i, j) in enumerate(faces):
                quad = np.array([c, c + v[i], c + v[i] + v[j], c + v[j]])
                m = np.zeros((Hs, Ws), np.uint8)
                cv2.fillPoly(m, [np.round(quad * 16).astype(np.int32)], 255, cv2.LINE_8, shift=4)
                fv = _rand_color(rng, base, contrast)
                img = np.where(m > 0, fv, img)
                mask |= m
                outer += [c + v[i], c + v[i] + v[j]]
            new_pts = np.vstack([c[None], np.array(outer)])
            corners = [c_[mask[np.clip(c_[:, 1].astype(int), 0, Hs - 1), np.clip(c_[:, 0].astype(int), 0, Ws - 1)] == 0] for c_ in corners]
            corners.append(new_pts)
            continue
        img = np.where(mask > 0, val, img)
        corners = [c_[mask[np.clip(c_[:, 1].astype(int), 0, Hs - 1), np.clip(c_[:, 0].astype(int), 0, Ws - 1)] == 0] for c_ in corners]
        corners.append(np.asarray(new_pts).reshape(-1, 2))
    # heat diffusion: blur, then downsample (anti-aliasing)
    sigma = rng.uniform(0.6, 2.0) * ss
    img = cv2.GaussianBlur(img, (0, 0), sigma)
    img = cv2.resize(img, (W, H), interpolation=cv2.INTER_AREA)
    pts = np.vstack(corners) if corners else np.zeros((0, 2))
    pts = (pts + 0.5) / ss - 0.5
    return img, _keep_visible(pts, H, W)
