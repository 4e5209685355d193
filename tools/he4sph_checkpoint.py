"""Reads he4sph checkpoints (format of src/output/checkpoint.rs, version 1, f64 state) for the
scripts in tools/. Needs numpy."""
import glob
import json
import os
import struct
import sys

import numpy as np


def read(path):
    """(header dict, kind, x, y) of one checkpoint file; exits with a message on a foreign file."""
    b = open(path, "rb").read()
    if b[:8] != b"HE4SPHCK":
        sys.exit(f"{path}: not a he4sph checkpoint")
    hlen = struct.unpack("<Q", b[12:20])[0]
    h = json.loads(b[20:20 + hlen])
    if h["precision"] != "f64":
        sys.exit(f"{path}: only f64 checkpoints are supported")
    n = h["particles"]
    off = 20 + hlen + 4 * n
    kind = np.frombuffer(b, np.uint8, n, off)
    off += n
    x = np.frombuffer(b, "<f8", n, off)
    y = np.frombuffer(b, "<f8", n, off + 8 * n)
    return h, kind, x, y


def newest(run):
    """The newest checkpoint file of a run directory; exits when there is none."""
    files = sorted(glob.glob(os.path.join(run, "checkpoints", "checkpoint_*.bin")))
    if not files:
        sys.exit(f"{run}: no checkpoint")
    return files[-1]
