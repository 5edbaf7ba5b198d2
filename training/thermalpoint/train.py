"""End-to-end ThermalPoint training: stage 1 on synthetic thermal-like shapes (detector loss),
pseudo-labels on real thermal frames (homographic adaptation + SIFT), stage 2 on real pairs
(+ synthetic) with detector + descriptor loss, then ONNX export. Seeded and resumable: the
per-step random state is derived from (seed, stage, step), so a resumed run draws the same
batches as an uninterrupted one."""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch

from .augment import build_noise_set
from .data import (list_real_images, list_sim_images, load_real, real_pair_batch, synthetic_batch,
                   synthetic_pair_batch)
from .losses import descriptor_loss, detector_loss_cell_ce, detector_loss_logistic
from .model import ThermalPoint
from .pseudo_labels import make_pseudo_labels


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--data", default=os.path.join(os.path.dirname(__file__), "../../../shared/data/flir_adas_16bit"),
                   help="folder of real 16-bit thermal frames (tiff/png) for stage 2")
    p.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "../runs/default"), help="run folder")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--width", default="base", help="channel widths: base | narrow | tiny")
    p.add_argument("--crop", default="120x160", help="training crop HxW (multiples of 8)")
    p.add_argument("--stage1-steps", type=int, default=3000)
    p.add_argument("--stage2-steps", type=int, default=1500)
    p.add_argument("--batch", type=int, default=16, help="stage-1 batch; stage 2 uses batch/2 pairs")
    p.add_argument("--real-fraction", type=float, default=0.75, help="stage 2: fraction of real pairs")
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--det-loss", choices=["logistic", "cell"], default="logistic",
                   help="logistic: the paper's Eq. 1; cell: SuperPoint cell cross-entropy (ablation)")
    p.add_argument("--pos-weight", type=float, default=1.0, help="Eq. 1 positive weight (1 = paper)")
    p.add_argument("--desc-weight", type=float, default=0.02,
                   help="weight of the descriptor hinge loss (~0.5) against Eq. 1 (~0.02) in stage 2")
    p.add_argument("--homographies", type=int, default=24, help="homographic adaptation samples")
    p.add_argument("--ha-threshold", type=float, default=0.005,
                   help="min aggregated probability of a homographic-adaptation label")
    p.add_argument("--max-real-frames", type=int, default=0,
                   help="use at most this many (evenly spaced) training frames in stage 2 (0: all)")
    p.add_argument("--sim-data", action="append", default=[],
                   help="also label and train on the 16-bit frames of this folder in stage 2, none held out "
                        "(a `tptio simulate` output: its mav0/cam0/data; repeatable)")
    p.add_argument("--no-sift", action="store_true", help="disable the SIFT pseudo-labels (ablation)")
    p.add_argument("--noise-set", default=None, help="cache file of the FPN noise set (default: runs/cache)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--ckpt-every", type=int, default=100)
    p.add_argument("--log-every", type=int, default=20)
    p.add_argument("--export", default=None, help="write the ONNX model here at the end")
    p.add_argument("--quick", action="store_true", help="smoke setting (< 2 min): tiny steps and data")
    p.add_argument("--rounds", type=int, default=1,
                   help="stage-2 rounds: each after the first relabels the real frames with the previous "
                        "round's model and trains again (SuperPoint's iterated homographic adaptation)")
    p.add_argument("--relabel-from", default=None,
                   help="a trained checkpoint (final.pt): skip stage 1, make the stage-2 pseudo-labels by "
                        "homographic adaptation of this model (SuperPoint's second round) and continue "
                        "stage 2 from its weights")
    a = p.parse_args(argv)
    if a.quick:
        a.stage1_steps, a.stage2_steps, a.batch, a.homographies = 15, 10, 4, 3
        a.crop, a.ckpt_every, a.log_every = "64x80", 10, 5
    return a


class Logger:
    def __init__(self, path):
        self.f = open(path, "a")

    def __call__(self, msg):
        line = f"{time.strftime('%Y-%m-%dT%H:%M:%S')} {msg}"
        print(line, flush=True)
        self.f.write(line + "\n")
        self.f.flush()


def det_loss(a, logits, labels):
    if a.det_loss == "cell":
        return detector_loss_cell_ce(logits, labels)
    return detector_loss_logistic(logits, labels, pos_weight=a.pos_weight)


def lr_at(a, stage, step, total):
    # Adam, 1e-3, halved at 60% and 85% of each stage (paper: decay 0.5); stage 2 starts at half
    base = a.lr if stage == 1 else a.lr * 0.5
    f = 1.0 if step < 0.6 * total else (0.5 if step < 0.85 * total else 0.25)
    return base * f


def save_ckpt(path, state):
    tmp = path + ".tmp"
    torch.save(state, tmp)
    os.replace(tmp, path)


def main(argv=None):
    a = parse_args(argv)
    torch.set_num_threads(a.threads)
    torch.manual_seed(a.seed)
    os.makedirs(a.out, exist_ok=True)
    log = Logger(os.path.join(a.out, "train.log"))
    log(f"args {json.dumps(vars(a))}")
    H, W = (int(v) for v in a.crop.split("x"))
    assert H % 8 == 0 and W % 8 == 0, "crop must be a multiple of 8"
    noise_path = a.noise_set or os.path.join(os.path.dirname(os.path.abspath(a.out)), "cache", "noise_set_1000.npy")
    t0 = time.time()
    noise = build_noise_set(noise_path)
    log(f"noise set {noise.shape} from {noise_path} ({time.time() - t0:.1f} s)")

    net = ThermalPoint(a.width)
    opt = torch.optim.Adam(net.parameters(), lr=a.lr)
    ckpt_path = os.path.join(a.out, "ckpt.pt")
    stage, step, round_ = 1, 0, 1
    if a.relabel_from and not os.path.exists(ckpt_path):
        ck = torch.load(a.relabel_from)
        net.load_state_dict(ck["model"])
        stage, step = 2, 0
        log(f"stage 2 from {a.relabel_from}: its weights, and pseudo-labels by its homographic adaptation")
    if os.path.exists(ckpt_path):
        ck = torch.load(ckpt_path)
        net.load_state_dict(ck["model"])
        opt.load_state_dict(ck["opt"])
        stage, step, round_ = ck["stage"], ck["step"], ck.get("round", 1)
        log(f"resumed from {ckpt_path}: stage {stage} round {round_} step {step}")
    losses_csv = open(os.path.join(a.out, "losses.csv"), "a")

    def checkpoint(stage_, step_, round__):
        save_ckpt(ckpt_path, {"model": net.state_dict(), "opt": opt.state_dict(), "stage": stage_,
                              "step": step_, "round": round__, "width": a.width, "args": vars(a)})

    tic = time.time()

    def next_batch_rng(stage_, total):
        """The learning rate of this step, and its batch's generator (from seed, stage, step: resumable)."""
        for g in opt.param_groups:
            g["lr"] = lr_at(a, stage_, step, total)
        return np.random.default_rng([a.seed, stage_, step])

    def train_step(stage_, loss, det, desc, what):
        """One optimizer step; the losses to losses.csv, a log line and a checkpoint now and then."""
        nonlocal step, tic
        opt.zero_grad()
        loss.backward()
        opt.step()
        step += 1
        losses_csv.write(f"{stage_},{step},{det.item():.6f},{0 if desc is None else desc.item():.6f}\n")
        if step % a.log_every == 0:
            log(what.format(step) + f" det {det.item():.5f}" + ("" if desc is None else f" desc {desc.item():.4f}")
                + f" ({(time.time() - tic) / a.log_every:.2f} s/step)")
            tic = time.time()
            losses_csv.flush()
        if step % a.ckpt_every == 0:
            checkpoint(stage_, step, round_)

    # ---- stage 1: synthetic shapes, detector loss only (MagicPoint) ----
    if stage == 1:
        net.train()
        tic = time.time()
        while step < a.stage1_steps:
            rng = next_batch_rng(1, a.stage1_steps)
            x, lab = synthetic_batch(rng, a.batch, H, W, noise)
            logits, _ = net(x, with_desc=False)
            loss = det_loss(a, logits, lab)
            train_step(1, loss, loss, None, f"stage 1 step {{}}/{a.stage1_steps}")
        save_ckpt(os.path.join(a.out, "stage1.pt"), {"model": net.state_dict(), "width": a.width})
        stage, step = 2, 0
        checkpoint(2, 0, 1)

    # ---- stage 2 in rounds: pseudo-labels on real frames, then training on real pairs ----
    # Round 1 labels with the stage-1 detector (or --relabel-from); each further round labels with
    # the previous round's final weights (SuperPoint's iterated homographic adaptation) and trains
    # again from them, with a fresh optimizer and the same learning-rate schedule.
    train_files, held = list_real_images(a.data)
    if a.max_real_frames > 0 and len(train_files) > a.max_real_frames:
        idx = np.linspace(0, len(train_files) - 1, a.max_real_frames).round().astype(int)
        train_files = [train_files[i] for i in idx]
    for d in a.sim_data:
        sim_files = list_sim_images(d)
        if not sim_files:
            raise IOError(f"--sim-data {d}: no 16-bit frames there (nor in its mav0/cam0/data)")
        log(f"--sim-data {d}: {len(sim_files)} frames")
        train_files += sim_files
    if not train_files:
        log(f"no real frames in {a.data}: stage 2 uses synthetic pairs only")
    real_imgs = [load_real(f) for f in train_files]
    half = max(1, a.batch // 2)
    n_real = int(round(half * a.real_fraction)) if real_imgs else 0
    rounds = a.rounds if real_imgs else 1
    while round_ <= rounds:
        lab_path = os.path.join(a.out, "pseudo_labels.npz" if round_ == 1 else f"pseudo_labels_r{round_}.npz")
        if real_imgs and os.path.exists(lab_path):
            z = np.load(lab_path)
            # A label file of another frame set (a resumed run with other --data / --sim-data) must
            # not be matched to these frames by index.
            if "files" in z and list(z["files"]) != [os.path.abspath(f) for f in train_files]:
                raise RuntimeError(f"{lab_path} labels another set of frames: use a new --out")
            real_pts = [z[f"p{i}"] for i in range(len(real_imgs))]
            log(f"loaded pseudo-labels {lab_path}")
        elif real_imgs:
            labeler = ThermalPoint(a.width)
            src = (a.relabel_from or os.path.join(a.out, "stage1.pt")) if round_ == 1 else \
                os.path.join(a.out, f"round{round_ - 1}.pt")
            labeler.load_state_dict(torch.load(src)["model"] if os.path.exists(src) else net.state_dict())
            tic = time.time()
            real_pts = make_pseudo_labels(labeler, real_imgs, a.seed, n_homographies=a.homographies,
                                          rel_threshold=a.ha_threshold, n_sift=0 if a.no_sift else 150, log=log)
            np.savez_compressed(lab_path, files=np.array([os.path.abspath(f) for f in train_files]),
                                **{f"p{i}": p for i, p in enumerate(real_pts)})
            log(f"round {round_}: pseudo-labels from {src} for {len(real_imgs)} frames ({len(held)} held out) "
                f"in {time.time() - tic:.0f} s, mean {np.mean([len(p) for p in real_pts]):.0f} points")
        else:
            real_pts = []

        net.train()
        tic = time.time()
        while step < a.stage2_steps:
            rng = next_batch_rng(2, a.stage2_steps)
            parts = []
            if n_real:
                parts.append(real_pair_batch(rng, n_real, H, W, real_imgs, real_pts, noise))
            if half - n_real > 0:
                parts.append(synthetic_pair_batch(rng, half - n_real, H, W, noise))
            A, B, LA, LB, Hab = (torch.cat(t) for t in zip(*parts))
            logits, desc = net(torch.cat([A, B]))
            n = A.shape[0]
            ld = det_loss(a, logits, torch.cat([LA, LB]))
            lds = descriptor_loss(desc[:n], desc[n:], Hab)
            loss = ld + a.desc_weight * lds
            train_step(2, loss, ld, lds, f"stage 2 round {round_}/{rounds} step {{}}/{a.stage2_steps}")
        save_ckpt(os.path.join(a.out, f"round{round_}.pt"), {"model": net.state_dict(), "width": a.width})
        round_, step = round_ + 1, 0
        opt = torch.optim.Adam(net.parameters(), lr=a.lr)
        checkpoint(2, step, round_)
    final = os.path.join(a.out, "final.pt")
    save_ckpt(final, {"model": net.state_dict(), "width": a.width, "args": vars(a)})
    log(f"training done: {final}")
    if a.export:
        from .export import export_onnx
        export_onnx(net, a.export, log=log)
    return 0


if __name__ == "__main__":
    sys.exit(main())
