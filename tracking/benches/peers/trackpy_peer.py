"""trackpy (numba) on the frames `kinkseg bench track` wrote, scored against the same truth.

Usage: python trackpy_peer.py DIR [--processes N]

DIR holds frames/frame_NNNNN.png and bench_truth.csv (frame, id, x, y, radius, in_raft).
trackpy gets good parameters: diameter 17 (odd, just above the grains' 16 px), invert, and the
minmass and separation that score best on frame 0 against the truth (a generous tuning no
real user has). The numba engine is warmed up before timing. Decoding is timed apart; locate
runs per frame (trackpy.batch, processes as given); link is trackpy.link(search_range=6,
memory=3). The last line is machine-readable like kinkseg's.
"""
import argparse
import importlib.util
import glob
import os
import sys
import time

import numpy as np
import pandas as pd
from PIL import Image
from scipy.spatial import cKDTree

import trackpy as tp

tp.quiet()
R = 8.0


def score(truth, found):
    """(recall, precision, rms, raft recall): nearest match within R, one-to-one, truth order."""
    m = raft_m = raft_n = 0
    se = 0.0
    for k, t in truth.groupby("frame"):
        f = found[found.frame == k]
        raft_n += int(t.in_raft.sum())
        if len(f) == 0:
            continue
        tree = cKDTree(f[["x", "y"]].values)
        d, j = tree.query(t[["x", "y"]].values, distance_upper_bound=R)
        taken = set()
        for di, ji, r in zip(d, j, t.in_raft.values):
            if np.isfinite(di) and ji not in taken:
                taken.add(ji)
                m += 1
                se += di * di
                raft_m += int(r)
    return m / len(truth), m / max(len(found), 1), (se / max(m, 1)) ** 0.5, raft_m / max(raft_n, 1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--processes", default="1")
    a = ap.parse_args()
    procs = a.processes if a.processes == "auto" else int(a.processes)
    files = sorted(glob.glob(os.path.join(a.dir, "frames", "*.png")))
    truth = pd.read_csv(os.path.join(a.dir, "bench_truth.csv"))
    t0 = time.perf_counter()
    frames = [np.array(Image.open(p)) for p in files]
    t_decode = time.perf_counter() - t0
    d = 17
    # Tune minmass and separation on frame 0 (best F1 against the truth).
    f0 = tp.locate(frames[0], d, invert=True, minmass=0)
    best = None
    t0truth = truth[truth.frame == 0]
    for sep in (d + 1, 14, 12):
        cand = tp.locate(frames[0], d, invert=True, minmass=0, separation=sep)
        for q in np.linspace(0.0, 0.95, 39):
            mm = float(np.quantile(cand.mass, q))
            f = cand[cand.mass > mm].assign(frame=0)
            r, p, _, _ = score(t0truth, f)
            f1 = 2 * r * p / max(r + p, 1e-12)
            if best is None or f1 > best[0]:
                best = (f1, mm, sep)
    _, minmass, sep = best
    tp.locate(frames[0], d, invert=True, minmass=minmass, separation=sep)  # numba warm-up
    t0 = time.perf_counter()
    feats = tp.batch(frames, d, invert=True, minmass=minmass, separation=sep, processes=procs)
    t_locate = time.perf_counter() - t0
    t0 = time.perf_counter()
    tracks = tp.link(feats, 6, memory=3)
    t_link = time.perf_counter() - t0
    n = len(frames)
    r, p, rms, raft = score(truth, tracks)
    numba_on = importlib.util.find_spec("numba") is not None
    print(f"trackpy {tp.__version__} (numba {'on' if numba_on else 'off'}), "
          f"{n} frames, diameter {d}, minmass {minmass:.1f}, separation {sep}, processes {procs}")
    print("| stage | s | frames/s |")
    print("|---|---|---|")
    print(f"| decode (PIL) | {t_decode:.3f} | {n / t_decode:.1f} |")
    print(f"| locate | {t_locate:.3f} | {n / t_locate:.1f} |")
    print(f"| link | {t_link:.3f} | {n / t_link:.1f} |")
    print(f"| locate+link | {t_locate + t_link:.3f} | {n / (t_locate + t_link):.2f} |")
    print(f"accuracy: recall {r:.4f}, precision {p:.4f}, RMS {rms:.4f} px, raft recall {raft:.4f}")
    print(f"| decode+locate+link | {t_decode + t_locate + t_link:.3f} | "
          f"{n / (t_decode + t_locate + t_link):.2f} |")
    print(f"trackpy_locate_link_frames_per_s={n / (t_locate + t_link):.3f} "
          f"trackpy_with_decode_frames_per_s={n / (t_decode + t_locate + t_link):.3f} "
          f"recall={r:.4f} precision={p:.4f} "
          f"rms_px={rms:.4f} raft_recall={raft:.4f} processes={procs}")


if __name__ == "__main__":
    sys.exit(main())
