"""ONNX export (opset 13) up to the 65-channel logits, a cv2.dnn load check at several input
sizes, and the reference input/output pair for the C++ test."""
import argparse
import os
import struct
import sys

import cv2
import numpy as np
import torch

from .model import LogitsOnly, ThermalPoint
from .normalization import normalize_image


def export_onnx(net, path, log=print):
    net.eval()
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    torch.onnx.export(LogitsOnly(net).eval(), torch.zeros(1, 1, 64, 80), path, opset_version=13,
                      input_names=["image"], output_names=["logits"],
                      dynamic_axes={"image": {2: "height", 3: "width"}, "logits": {2: "hc", 3: "wc"}})
    dnn = cv2.dnn.readNetFromONNX(path)
    for h, w in [(64, 80), (240, 320), (512, 640), (120, 160)]:
        x = np.random.default_rng(0).random((1, 1, h, w), dtype=np.float32)
        dnn.setInput(x)
        out = dnn.forward()
        with torch.no_grad():
            ref = net(torch.from_numpy(x), with_desc=False)[0].numpy()
        err = float(np.abs(out - ref).max())
        log(f"cv2.dnn check {h}x{w}: out {out.shape}, max |dnn - torch| = {err:.2e}")
        assert out.shape == (1, 65, h // 8, w // 8) and err < 1e-3
    log(f"exported {path} ({os.path.getsize(path) / 1024:.0f} KiB)")


def write_tensor(path, arr):
    """Raw float32 tensor with a tiny header: magic 'TPT1', ndim (int32), dims (int32 each),
    then little-endian float32 data in C order."""
    arr = np.ascontiguousarray(arr, dtype="<f4")
    with open(path, "wb") as f:
        f.write(b"TPT1")
        f.write(struct.pack("<i", arr.ndim))
        f.write(struct.pack("<" + "i" * arr.ndim, *arr.shape))
        f.write(arr.tobytes())


def write_reference(onnx_path, image_path, out_dir, size=(64, 80)):
    """Reference pair: a 16-bit crop of a real frame (PNG), its normalized input (tensor) and the
    ONNX logits computed by cv2.dnn (tensor)."""
    im = cv2.imread(image_path, cv2.IMREAD_UNCHANGED)
    h, w = size
    y0, x0 = (im.shape[0] - h) // 2, (im.shape[1] - w) // 2
    crop = np.ascontiguousarray(im[y0:y0 + h, x0:x0 + w])
    os.makedirs(out_dir, exist_ok=True)
    cv2.imwrite(os.path.join(out_dir, "thermalpoint_ref_input.png"), crop)
    x = normalize_image(crop)[None, None]
    dnn = cv2.dnn.readNetFromONNX(onnx_path)
    dnn.setInput(x)
    logits = dnn.forward()
    write_tensor(os.path.join(out_dir, "thermalpoint_ref_normalized.bin"), x[0, 0])
    write_tensor(os.path.join(out_dir, "thermalpoint_ref_logits.bin"), logits[0])
    return crop, logits


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--ckpt", required=True)
    p.add_argument("--out", required=True, help="onnx path")
    p.add_argument("--ref-image", default=None, help="16-bit frame for the reference pair")
    p.add_argument("--ref-dir", default=None)
    a = p.parse_args(argv)
    ck = torch.load(a.ckpt)
    net = ThermalPoint(ck.get("width", "base"))
    net.load_state_dict(ck["model"])
    export_onnx(net, a.out)
    if a.ref_image:
        write_reference(a.out, a.ref_image, a.ref_dir or os.path.dirname(a.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
