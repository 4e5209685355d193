#!/usr/bin/env python3
"""Species picture of a he4sph checkpoint: superfluid blue, normal orange, wall grey.

A stop-gap from before the wgpu renderer (`he4sph render` now draws frames of checkpoints): reads
a checkpoint (tools/he4sph_checkpoint.py) and writes a PNG. Needs numpy and pillow.

    python3 tools/species_png.py RUN/checkpoints/checkpoint_STEP.bin OUT.png [SIZE]
"""
import sys

import numpy as np
from PIL import Image

import he4sph_checkpoint


def main():
    path, out = sys.argv[1], sys.argv[2]
    size = int(sys.argv[3]) if len(sys.argv) > 3 else 700
    h, kind, x, y = he4sph_checkpoint.read(path)
    n = len(x)
    lo = min(x.min(), y.min())
    span = max(x.max(), y.max()) - lo
    img = np.zeros((size, size, 3), np.uint8)
    img[:] = (15, 15, 25)
    colour = {1: (40, 80, 200), 2: (110, 110, 110), 0: (255, 170, 0)}
    r = max(1, int(0.5 * size / np.sqrt(len(x))))
    for k in (1, 2, 0):
        sel = kind == k
        i = ((x[sel] - lo) / span * (size - 1)).astype(int)
        j = ((y[sel] - lo) / span * (size - 1)).astype(int)
        for dx in range(-r, r + 1):
            for dy in range(-r, r + 1):
                if dx * dx + dy * dy <= r * r:
                    img[np.clip(size - 1 - j - dy, 0, size - 1), np.clip(i + dx, 0, size - 1)] = colour[k]
    Image.fromarray(img).save(out)
    print(f"{out}: step {h['step']}, t = {h['time']:.4f} s, {n} particles")


if __name__ == "__main__":
    main()
