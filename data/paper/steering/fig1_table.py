#!/usr/bin/env python3
"""The numbers of the Fig. 1a and Fig. 1b rows of docs/paper.md, from a finished run.

    python3 data/paper/steering/fig1_table.py step SIMDIR [T_STEP_S]   # Fig. 1a (default 1.8 s)
    python3 data/paper/steering/fig1_table.py sine SIMDIR [F_MR_HZ]    # Fig. 1b (default 0.1 Hz)

Reads SIMDIR/analysis/kink_trace.csv (`kinkseg kink-speed --trace SIMDIR`) and
SIMDIR/analysis/trapping/{grains,frames}.csv (`kinkseg analyze SIMDIR --skip 2`); standard
library only. Positions in σ = 165 µm (the scenes' small grain).

step: the kink's speed (least squares, σ/s, with its standard error) before the step, after it,
and over the first and second halves after it; the large grains trapped at the step and, for
each, its state and x at the end (carried: still trapped; left behind: leaked).
sine: the kink's x fitted as a + b t + c sin(2π f t) + d cos(2π f t): the swing √(c² + d²) and
its phase against Δφ(t), the drift b; the same fit of the trapped grains' mean x, so that
"the grains follow the kink" is a number (their swing over the kink's).
"""
import csv
import math
import sys
from collections import defaultdict

SIGMA = 165e-6


def lstsq(cols, y):
    """Least squares y ≈ Σ β_j cols_j; returns β, their standard errors and the residual sd."""
    n, k = len(y), len(cols)
    a = [[sum(cols[i][r] * cols[j][r] for r in range(n)) for j in range(k)] for i in range(k)]
    b = [sum(cols[i][r] * y[r] for r in range(n)) for i in range(k)]
    # Invert the normal matrix by Gauss-Jordan.
    m = [row[:] + [1.0 if i == j else 0.0 for j in range(k)] for i, row in enumerate(a)]
    for c in range(k):
        p = max(range(c, k), key=lambda r: abs(m[r][c]))
        m[c], m[p] = m[p], m[c]
        piv = m[c][c]
        m[c] = [v / piv for v in m[c]]
        for r in range(k):
            if r != c:
                f = m[r][c]
                m[r] = [v - f * w for v, w in zip(m[r], m[c])]
    inv = [row[k:] for row in m]
    beta = [sum(inv[i][j] * b[j] for j in range(k)) for i in range(k)]
    res = [y[r] - sum(beta[j] * cols[j][r] for j in range(k)) for r in range(n)]
    s2 = sum(v * v for v in res) / max(n - k, 1)
    return beta, [math.sqrt(s2 * inv[i][i]) for i in range(k)], math.sqrt(s2)


def kink_trace(simdir):
    t, x, phi = [], [], []
    for r in csv.DictReader(open(f"{simdir}/analysis/kink_trace.csv")):
        v = float(r["kink_x_m"])
        if v == v:
            t.append(float(r["t_s"]))
            x.append(v / SIGMA)
            phi.append(float(r["dphi_rad"]))
    return t, x, phi


def speed(t, x, a, b):
    pts = [(ti, xi) for ti, xi in zip(t, x) if a <= ti < b]
    tt = [p[0] for p in pts]
    beta, se, sd = lstsq([[1.0] * len(tt), tt], [p[1] for p in pts])
    return f"{beta[1]:+.2f} ± {se[1]:.2f} σ/s over {a:.2f}–{b:.2f} s ({len(pts)} strobes, residual {sd:.1f} σ)"


def grains(simdir):
    g = defaultdict(list)
    for r in csv.DictReader(open(f"{simdir}/analysis/trapping/grains.csv")):
        g[r["particle"]].append((float(r["t_s"]), r["state"], float(r["x_m"]) / SIGMA))
    return g


def step(simdir, t_step):
    t, x, _ = kink_trace(simdir)
    end = t[-1]
    mid = 0.5 * (t_step + end)
    print(f"{simdir}: kink followed over {t[0]:.2f}–{end:.2f} s, step at {t_step} s")
    print("  before the step:", speed(t, x, t[0], t_step))
    print("  after it:       ", speed(t, x, t_step + 0.05, end + 1e-9))
    print("    first half:   ", speed(t, x, t_step + 0.05, mid))
    print("    second half:  ", speed(t, x, mid, end + 1e-9))
    g = grains(simdir)
    at = []
    for p, rows in g.items():
        before = [r for r in rows if r[0] <= t_step]
        if before and before[-1][1] == "trapped":
            at.append((p, before[-1][2], rows[-1][1], rows[-1][2]))
    carried = [a for a in at if a[2] == "trapped"]
    print(f"  large grains: {len(g)}; trapped at the step: {len(at)}; still trapped at the end "
          f"(carried): {len(carried)}; left: {len(at) - len(carried)}")
    for p, x0, state, x1 in sorted(at, key=lambda a: a[1]):
        print(f"    grain {p}: x {x0:.1f} σ at the step → {x1:.1f} σ at the end, {state}")


def sine(simdir, f_mr):
    t, x, phi = kink_trace(simdir)
    w = 2 * math.pi * f_mr
    cols = lambda ts: [[1.0] * len(ts), ts, [math.sin(w * v) for v in ts], [math.cos(w * v) for v in ts]]
    beta, se, sd = lstsq(cols(t), x)
    amp = math.hypot(beta[2], beta[3])
    amp_se = math.hypot(beta[2] * se[2], beta[3] * se[3]) / max(amp, 1e-12)
    lag = math.atan2(beta[3], beta[2])  # x ∝ sin(wt + lag); Δφ ∝ sin(wt)
    print(f"{simdir}: kink followed over {t[0]:.2f}–{t[-1]:.2f} s ({len(t)} strobes), f_mr = {f_mr} Hz")
    print(f"  kink x = a + b t + swing · sin(2π f_mr t + lag): swing {amp:.2f} ± {amp_se:.2f} σ, "
          f"lag {lag:+.2f} rad against Δφ, drift b = {beta[1]:+.2f} ± {se[1]:.2f} σ/s, residual {sd:.1f} σ")
    # The kink's speed in windows of 1/(10 f_mr) against Δφ at the window's middle, fitted by
    # the law of docs/kink-steering.md, v = v0 + v1 sin(Δφ − φ0) = v0 + B sin Δφ + C cos Δφ.
    win = 0.1 / f_mr
    vs, ph = [], []
    k0 = t[0]
    while k0 + win <= t[-1] + 1e-9:
        idx = [i for i in range(len(t)) if k0 <= t[i] < k0 + win]
        if len(idx) >= 8:
            tt_ = [t[i] for i in idx]
            b_, _, _ = lstsq([[1.0] * len(tt_), tt_], [x[i] for i in idx])
            vs.append(b_[1])
            ph.append(phi[idx[len(idx) // 2]])
        k0 += win
    if len(vs) >= 4:
        bl, sl, sdl = lstsq([[1.0] * len(vs), [math.sin(p) for p in ph], [math.cos(p) for p in ph]], vs)
        v1 = math.hypot(bl[1], bl[2])
        phi0 = math.atan2(-bl[2], bl[1]) % (2 * math.pi)
        print(f"  speed in {len(vs)} windows of {win:.2f} s against Δφ: v = v0 + v1 sin(Δφ − φ0) with "
              f"v0 = {bl[0]:+.2f} ± {sl[0]:.2f} σ/s, v1 = {v1:.2f} σ/s, φ0 = {phi0:.2f} rad "
              f"(window residual {sdl:.2f} σ/s)")
        for v, p in zip(vs, ph):
            print(f"    Δφ {p:+.2f} rad: {v:+.2f} σ/s")
    g = grains(simdir)
    by_t = defaultdict(list)
    for rows in g.values():
        for tt, state, xx in rows:
            if state == "trapped":
                by_t[tt].append(xx)
    tt = sorted(k for k in by_t if len(by_t[k]) >= 3)
    if len(tt) > 8:
        mx = [sum(by_t[k]) / len(by_t[k]) for k in tt]
        b2, s2, sd2 = lstsq(cols(tt), mx)
        a2 = math.hypot(b2[2], b2[3])
        l2 = math.atan2(b2[3], b2[2])
        print(f"  trapped grains' mean x (≥ 3 trapped, {len(tt)} strobes): swing {a2:.2f} σ, "
              f"lag {l2:+.2f} rad, drift {b2[1]:+.2f} ± {s2[1]:.2f} σ/s; "
              f"swing over the kink's {a2 / max(amp, 1e-12):.2f}")
    counts = [len(by_t[k]) for k in sorted(by_t)]
    if counts:
        print(f"  trapped count: {counts[0]} at the start, {max(counts)} at most, {counts[-1]} at the end")


if __name__ == "__main__":
    kind, simdir = sys.argv[1], sys.argv[2]
    if kind == "step":
        step(simdir, float(sys.argv[3]) if len(sys.argv) > 3 else 1.8)
    elif kind == "sine":
        sine(simdir, float(sys.argv[3]) if len(sys.argv) > 3 else 0.1)
    else:
        sys.exit("usage: fig1_table.py step|sine SIMDIR [T_STEP_S|F_MR_HZ]")
