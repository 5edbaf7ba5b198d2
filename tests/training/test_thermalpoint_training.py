"""ThermalPoint training package tests (python3 -m unittest, < 2 min on 2 cores):
normalization (lower nearest-rank percentiles), Eq. 1 loss vs a direct formula, cell targets,
descriptor-loss correspondences, synthetic corners, and an end-to-end --quick training run on a
tiny folder of 16-bit frames that exports an ONNX model cv2.dnn loads at several sizes.

Run: /usr/bin/python3 -m unittest discover -s tests/training -v   (from the repository root), or
`ctest -L training` (tests/training/run_training_tests.sh; skipped when python3 lacks torch)."""
import os
import subprocess
import sys
import tempfile
import unittest

import cv2
import numpy as np
import torch

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "training"))

from thermalpoint.losses import descriptor_loss, detector_loss_logistic, labels_to_cells  # noqa: E402
from thermalpoint.model import ThermalPoint, heatmap_from_logits  # noqa: E402
from thermalpoint.normalization import normalize_image, percentile_bounds  # noqa: E402
from thermalpoint.synthetic import render_shapes  # noqa: E402


class Normalization(unittest.TestCase):
    def test_lower_nearest_rank_and_clip(self):
        rng = np.random.default_rng(0)
        im = rng.integers(6000, 8000, (37, 53)).astype(np.uint16)
        v = np.sort(im.ravel())
        n = v.size
        lo, hi = percentile_bounds(im)
        self.assertEqual(lo, v[int(np.floor(0.01 * (n - 1)))])
        self.assertEqual(hi, v[int(np.floor(0.99 * (n - 1)))])
        f = normalize_image(im)
        self.assertEqual(f.dtype, np.float32)
        self.assertEqual(f.min(), 0.0)
        self.assertEqual(f.max(), 1.0)
        self.assertTrue(np.all(normalize_image(np.full((8, 8), 7000, np.uint16)) == 0))


class Losses(unittest.TestCase):
    def test_eq1_matches_direct_formula(self):
        torch.manual_seed(0)
        logits = torch.randn(2, 65, 3, 4)
        labels = (torch.rand(2, 24, 32) < 0.05).float()
        C = heatmap_from_logits(logits)
        direct = (-(labels * torch.log(C) + (1 - labels) * torch.log(1 - C))).mean()
        self.assertAlmostEqual(detector_loss_logistic(logits, labels).item(), direct.item(), places=5)

    def test_cell_targets(self):
        labels = torch.zeros(1, 16, 16)
        labels[0, 2, 3] = 1  # cell (0,0), channel 2*8+3
        t = labels_to_cells(labels)
        self.assertEqual(t[0, 0, 0].item(), 19)
        self.assertEqual(t[0, 1, 1].item(), 64)  # dustbin

    def test_descriptor_loss_rewards_matching_descriptors(self):
        torch.manual_seed(0)
        d = torch.nn.functional.normalize(torch.randn(1, 16, 4, 5), dim=1)
        I = torch.eye(3)[None]
        same = descriptor_loss(d, d, I).item()
        other = descriptor_loss(d, torch.nn.functional.normalize(torch.randn(1, 16, 4, 5), dim=1), I).item()
        self.assertLess(same, other)


class Synthetic(unittest.TestCase):
    def test_corners_inside_and_image_thermal_like(self):
        rng = np.random.default_rng(1)
        for _ in range(10):
            img, pts = render_shapes(rng, 120, 160)
            self.assertEqual(img.shape, (120, 160))
            self.assertTrue(4000 < img.mean() < 10000)
            if len(pts):
                self.assertTrue(np.all((pts[:, 0] >= 0) & (pts[:, 0] < 160) & (pts[:, 1] >= 0) & (pts[:, 1] < 120)))


class QuickTraining(unittest.TestCase):
    def test_quick_run_trains_and_exports(self):
        with tempfile.TemporaryDirectory() as tmp:
            data = os.path.join(tmp, "frames")
            os.makedirs(data)
            rng = np.random.default_rng(2)
            for i in range(6):
                img, _ = render_shapes(rng, 128, 160)
                cv2.imwrite(os.path.join(data, f"f{i:02d}.png"), np.round(img).astype(np.uint16))
            out = os.path.join(tmp, "run")
            onnx = os.path.join(tmp, "tp.onnx")
            env = dict(os.environ, OMP_NUM_THREADS="1")
            r = subprocess.run([os.path.join(ROOT, "training", "train.sh"), "--quick", "--data", data, "--out", out,
                                "--export", onnx, "--threads", "1", "--noise-set", os.path.join(tmp, "noise.npy"),
                                "--rounds", "2"],
                               env=env, capture_output=True, text=True, timeout=600)
            self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
            self.assertTrue(os.path.exists(os.path.join(out, "final.pt")))
            # the second round relabelled with the first round's model
            self.assertTrue(os.path.exists(os.path.join(out, "pseudo_labels_r2.npz")))
            self.assertTrue(os.path.exists(os.path.join(out, "round1.pt")))
            with open(os.path.join(out, "losses.csv")) as f:
                rows = [l.split(",") for l in f.read().split()]
            self.assertGreater(len(rows), 10)
            self.assertTrue(all(np.isfinite(float(x[2])) for x in rows))
            net = cv2.dnn.readNetFromONNX(onnx)
            for h, w in [(64, 80), (120, 160)]:
                net.setInput(np.zeros((1, 1, h, w), np.float32))
                self.assertEqual(net.forward().shape, (1, 65, h // 8, w // 8))
            # a second round (--relabel-from): no stage 1, new labels from the trained model, on the
            # real frames and on a simulator output's (mav0/cam0/data, none held out)
            sim = os.path.join(tmp, "sim", "mav0", "cam0", "data")
            os.makedirs(sim)
            for i in range(3):
                img, _ = render_shapes(rng, 128, 160)
                cv2.imwrite(os.path.join(sim, f"{i:019d}.png"), np.round(img).astype(np.uint16))
            out2 = os.path.join(tmp, "run2")
            r = subprocess.run([os.path.join(ROOT, "training", "train.sh"), "--quick", "--data", data, "--out", out2,
                                "--export", os.path.join(tmp, "tp2.onnx"), "--threads", "1", "--noise-set",
                                os.path.join(tmp, "noise.npy"), "--relabel-from", os.path.join(out, "final.pt"),
                                "--rounds", "1", "--sim-data", os.path.join(tmp, "sim")],
                               env=env, capture_output=True, text=True, timeout=600)
            self.assertEqual(r.returncode, 0, r.stdout[-2000:] + r.stderr[-2000:])
            with open(os.path.join(out2, "losses.csv")) as f:
                stages = {l.split(",")[0] for l in f.read().split()}
            self.assertEqual(stages, {"2"})
            labels = np.load(os.path.join(out2, "pseudo_labels.npz"))
            self.assertEqual(len(labels["files"]), 5 + 3)  # 6 real frames, one held out; 3 simulated
            self.assertEqual(sum(os.path.dirname(f) == sim for f in labels["files"]), 3)
            # the same run folder started again without the simulator frames: its label file
            # labels another set of frames and is refused, not matched to these by index
            os.remove(os.path.join(out2, "ckpt.pt"))
            r = subprocess.run([os.path.join(ROOT, "training", "train.sh"), "--quick", "--data", data, "--out", out2,
                                "--export", os.path.join(tmp, "tp3.onnx"), "--threads", "1", "--noise-set",
                                os.path.join(tmp, "noise.npy"), "--relabel-from", os.path.join(out, "final.pt"),
                                "--rounds", "1"],
                               env=env, capture_output=True, text=True, timeout=600)
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("labels another set of frames", r.stdout + r.stderr)


if __name__ == "__main__":
    unittest.main()
