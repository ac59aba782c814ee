#!/usr/bin/env python3
"""Seven bracketed JPEGs of a given size with EXIF times, for timing `relume hdr merge` at the
issue's 24 megapixels (outside CI; needs numpy and Pillow):

    python3 tools/make_brackets.py OUT_DIR [WIDTH HEIGHT]
    time relume hdr merge OUT_DIR/*.jpg -o merged.exr
"""
import sys
import numpy as np
from PIL import Image
from PIL.TiffImagePlugin import IFDRational

def main(out, width=6000, height=4000):
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    # Smooth shapes, texture and a bright window: about 14 stops in all.
    light = 0.05 + np.exp2(10 * (x / width)) * (1 + 0.3 * np.sin(x * 0.013) * np.cos(y * 0.017))
    light[(abs(x - 0.8 * width) < width / 20) & (abs(y - 0.3 * height) < height / 20)] *= 8
    rng = np.random.default_rng(1)
    for j in range(7):
        t = 2.0 ** (-12 + 2 * j)
        e = np.clip(light * t, 0, 1) ** (1 / 2.2) * 255 + rng.normal(0, 0.6, light.shape)
        codes = np.clip(np.round(e), 0, 255).astype(np.uint8)
        rgb = np.stack([codes, codes, codes], axis=2)
        exif = Image.Exif()
        ifd = exif.get_ifd(0x8769)
        ifd[0x829A] = IFDRational(1, int(round(1 / t))) if t < 1 else IFDRational(int(t), 1)
        ifd[0x829D] = IFDRational(8, 1)
        ifd[0x8827] = 100
        Image.fromarray(rgb).save(f"{out}/bracket_{j}.jpg", quality=95, exif=exif)
        print(f"{out}/bracket_{j}.jpg: {t} s")

if __name__ == "__main__":
    args = sys.argv[1:]
    main(args[0], *(int(a) for a in args[1:3]))
