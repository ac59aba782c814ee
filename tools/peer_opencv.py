#!/usr/bin/env python3
"""OpenCV's Debevec calibration and merge on the brackets relume's test writes, scored as the
test scores relume: mean relative error over the pixels well exposed in at least one photo,
after the median scale, and the response's largest error over codes 10-245 after the best
scale. Outside CI (needs opencv-python-headless and numpy).

    RELUME_BRACKETS_OUT=/tmp/brackets cargo test -p relume-capture --test capture brackets
    python3 tools/peer_opencv.py /tmp/brackets
"""
import json, sys
import numpy as np
import cv2

def read_pfm(path):
    with open(path, "rb") as f:
        assert f.readline().strip() == b"PF"
        w, h = map(int, f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    return data.reshape(h, w, 3)[::-1]

def response(e):
    u = np.maximum(e, 0) ** (1 / 2.2)
    return np.minimum(1.15 * u / (1 + 0.15 * u), 1.0)

def inverse(z):
    s = z / 255.0
    return (s / (1.15 - 0.15 * s)) ** 2.2

def scene_error(merged, truth, mask):
    scale = np.median(truth[..., 1][mask] / np.maximum(merged[..., 1][mask], 1e-30))
    err = np.abs(scale * merged - truth) / np.maximum(truth, 1e-30)
    return err.mean(axis=2)[mask].mean()

def curve_error(curve):
    z = np.arange(10, 246)
    worst = 0.0
    for c in range(3):
        ratio = curve[z, c] / inverse(z)
        scale = np.exp(np.log(ratio).mean())
        worst = max(worst, np.abs(ratio / scale - 1).max())
    return worst

def main(folder):
    meta = json.load(open(f"{folder}/bracket.json"))
    times = np.array(meta["times"], dtype=np.float32)
    images = [cv2.imread(f"{folder}/bracket_{j}.jpg") for j in range(len(times))]
    truth = read_pfm(f"{folder}/truth.pfm")
    codes = np.stack([255 * response(truth[..., c:c + 1] * meta["gain"] * t) for t in times for c in range(3)])
    codes = codes.reshape(len(times), 3, *truth.shape[:2])
    mask = np.all(np.any((codes >= 10) & (codes <= 245), axis=0), axis=0)
    # OpenCV aligns nothing by itself: align with its own MTB, as relume does.
    cv2.createAlignMTB().process(images, images)
    calibrate = cv2.createCalibrateDebevec()
    curve = calibrate.process(images, times)[:, 0, ::-1]
    hdr = cv2.createMergeDebevec().process(images, times, calibrate.process(images, times))[..., ::-1]
    relume = read_pfm(f"{folder}/relume.pfm")
    print(f"OpenCV {cv2.__version__} CalibrateDebevec + MergeDebevec: {100 * scene_error(hdr, truth, mask):.2f}% mean error, response within {100 * curve_error(curve):.2f}%")
    print(f"relume: {100 * scene_error(relume, truth, mask):.2f}% mean error (the same pixels)")

if __name__ == "__main__":
    main(sys.argv[1])
