#!/usr/bin/env python3
"""The Fig. 4 grid's checks (issue 21): the check point p002 (5.1 g, 69 Hz) at other seeds and
at the default contacts, and the 10-deep lab point, against the grid and its line.

    python3 data/paper/fig4/checks.py [DIR]

DIR (default: this file's folder) holds `sweep.csv` and `fit.json` of the grid (`sweep.toml`)
and the `sweep.csv` of each check's sweep folder, copied as `seeds.csv` (`seeds.toml`),
`fine.csv` (`fine.toml`), `lab10.csv` (`lab10.toml`) and, if there, `seeds-b.csv`
(`seeds-b.toml`), `seeds-c.csv` (`seeds-c.toml`), `long400.csv` (`long400.toml`) and
`drive92.csv` (`drive92.toml`): `kinkseg sweep gather DIR` writes them. Plain Python 3 (no numpy). Prints the tables of docs/sweeps.md ("Checks") and writes
`checks.csv`.

- Seeds: the widths of p002 at seeds 1-4 (seed 1 is the grid's), their mean, standard deviation
  (n - 1) and standard error, against each run's own error from 4 time blocks. The ratio
  k = SD / (median block error) says how far the block errors understate the scatter between
  realisations at this point.
- More points at other seeds (`seeds-b.csv`: seed 2, `seeds-c.csv`: seeds 3 and 4): each
  one's k from its seeds (SD with n - 1, over the median block error), and k pooled with
  p002's by degrees of freedom.
- Long blocks (`long400.csv`): p002 run for 400 T, so that each of the 4 time blocks is longer
  than its roll circuit: its block error against the seeds' SD, the issue's second way of
  measuring the realisation error at one point.
- The grid's line refitted with every point's error multiplied by k (p002's, and the pooled
  one; a ratio measured at a few points applied to all: an assumption, stated), with the weights of `sweep gather`
  (1 / (err^2 + sigma^2 / 12)): chi^2/dof and the median relative error, the issue's two tests.
- Fine: the default-contact run of p002 against the coarse seeds' mean, in units of the
  combined error (the seeds' SD as the coarse realisation error, the fine run's block error
  scaled by k as its own).
- The realisation floor: the seeds' scatter beyond the block errors as a fraction c of the
  width (c^2 = (SD^2 - block^2) / width^2), pooled over the same points; the error model
  block ⊕ c·width is the third way of scaling the errors (it follows the measured k: large where
  block errors are small).
- A plane, width = a V_max + b + c (a_max - 5.1 g), with the pooled k and with the floor:
  whether the widths depend on a_max at one V_max, and by how much.
- Lab point: the 10-deep point's width in sigma against the 16-24 sigma band (its block error
  with the floor added in quadrature), and the line's width at the lab's V_max
  (0.087 m/s); the 8-deep box at the same drive (`drive92.csv`, if there) against the plane and
  against the 10-deep point (depth or drive).
"""
import csv
import json
import math
import os
import statistics
import sys

SIGMA_M = 165e-6
LAB_V = 0.087


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def num(r, key):
    v = r.get(key, "")
    return float(v) if v not in ("", None) else float("nan")


def run_row(check, r, seed, note=""):
    """A row of checks.csv for one run of a gathered sweep.csv."""
    return {"check": check, "name": r["name"], "seed": seed, "status": r["status"],
            "zone_width_m": num(r, "zone_width_m"), "zone_width_err_m": num(r, "zone_width_err_m"),
            "zone_contrast": num(r, "zone_contrast"),
            "kink_drift_zone_widths": num(r, "kink_drift_zone_widths"), "note": note}


def line_fit(x, y, s):
    """Weighted least-squares y = a x + b, weights 1/s^2: (a, b, var_a, var_b, cov, chi2)."""
    w = [1.0 / (si * si) for si in s]
    sw = sum(w)
    sx = sum(wi * xi for wi, xi in zip(w, x))
    sy = sum(wi * yi for wi, yi in zip(w, y))
    sxx = sum(wi * xi * xi for wi, xi in zip(w, x))
    sxy = sum(wi * xi * yi for wi, xi, yi in zip(w, x, y))
    det = sw * sxx - sx * sx
    a = (sw * sxy - sx * sy) / det
    b = (sxx * sy - sx * sxy) / det
    chi2 = sum(wi * (yi - a * xi - b) ** 2 for wi, xi, yi in zip(w, x, y))
    return a, b, sw / det, sxx / det, -sx / det, chi2


def plane_fit(x, g, y, s):
    """Weighted least squares y = a x + b + c (g - 5.1): (a, b, c, covariance rows, chi2)."""
    cols = [x, [1.0] * len(x), [gi - 5.1 for gi in g]]
    w = [1.0 / (si * si) for si in s]
    n = [[sum(wi * p * q for wi, p, q in zip(w, cols[i], cols[j])) for j in range(3)]
         for i in range(3)]
    rhs = [sum(wi * p * yi for wi, p, yi in zip(w, cols[i], y)) for i in range(3)]
    # Invert the 3 x 3 normal matrix by Gauss-Jordan elimination.
    m = [row[:] + [1.0 if i == j else 0.0 for j in range(3)] for i, row in enumerate(n)]
    for c in range(3):
        piv = max(range(c, 3), key=lambda r: abs(m[r][c]))
        m[c], m[piv] = m[piv], m[c]
        d = m[c][c]
        m[c] = [v / d for v in m[c]]
        for r in range(3):
            if r != c:
                f = m[r][c]
                m[r] = [vr - f * vc for vr, vc in zip(m[r], m[c])]
    cov = [row[3:] for row in m]
    coef = [sum(cov[i][j] * rhs[j] for j in range(3)) for i in range(3)]
    chi2 = sum(wi * (yi - coef[0] * p - coef[1] - coef[2] * q) ** 2
               for wi, yi, p, q in zip(w, y, cols[0], cols[2]))
    return coef, cov, chi2


def main():
    here = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    grid = rows(os.path.join(here, "sweep.csv"))
    fit = json.load(open(os.path.join(here, "fit.json")))
    seeds = rows(os.path.join(here, "seeds.csv"))
    fine = rows(os.path.join(here, "fine.csv"))
    lab = rows(os.path.join(here, "lab10.csv"))
    out = []

    p002 = next(r for r in grid if r["name"].startswith("p002_"))
    runs = [("1", p002)] + [(r.get("seed", "?"), r) for r in seeds]
    print("## p002 (5.1 g, 69 Hz), coarse contacts, by seed")
    print("| seed | status | width (mm) | block error (mm) | width (σ) | contrast | drift (zones) |")
    print("|---|---|---|---|---|---|---|")
    for seed, r in runs:
        w, e = num(r, "zone_width_m"), num(r, "zone_width_err_m")
        print(f"| {seed} | {r['status']} | {w * 1e3:.3f} | {e * 1e3:.3f} | {w / SIGMA_M:.1f} "
              f"| {num(r, 'zone_contrast'):.1f} | {num(r, 'kink_drift_zone_widths'):.2f} |")
        out.append(run_row("seed", r, seed))
    ok = [(num(r, "zone_width_m"), num(r, "zone_width_err_m")) for _, r in runs
          if r["status"] == "ok"]
    widths = [w for w, _ in ok]
    mean = statistics.fmean(widths)
    sd = statistics.stdev(widths) if len(widths) > 1 else float("nan")
    se = sd / math.sqrt(len(widths))
    block = statistics.median(e for _, e in ok)
    k = sd / block
    print(f"\n{len(widths)} resolved seeds: mean {mean * 1e3:.3f} mm ({mean / SIGMA_M:.1f} σ), "
          f"SD {sd * 1e3:.3f} mm ({100 * sd / mean:.1f} %), SE {se * 1e3:.3f} mm; "
          f"median block error {block * 1e3:.3f} mm: k = SD / block error = {k:.1f}")
    out.append({"check": "seeds", "name": "p002 seeds", "seed": f"{len(widths)} resolved",
                "status": "", "zone_width_m": mean, "zone_width_err_m": se,
                "note": f"mean and SE of the resolved seeds; SD {sd:.6g} m, median block "
                        f"error {block:.6g} m, k = {k:.3g}"})

    # Long blocks (`long400.toml`, optional): the same point over 400 T, 4 blocks of ~98 T each.
    long = os.path.join(here, "long400.csv")
    if os.path.exists(long):
        r = rows(long)[0]
        w, e = num(r, "zone_width_m"), num(r, "zone_width_err_m")
        print(f"\np002 over 400 T ({r['status']}): {w * 1e3:.3f} ± {e * 1e3:.3f} mm "
              f"({w / SIGMA_M:.1f} ± {e / SIGMA_M:.2f} σ) from 4 blocks of "
              f"{num(r, 'block_periods'):.0f} T (roll circuit "
              f"{num(r, 'roll_circulation_periods'):.0f} T), contrast {num(r, 'zone_contrast'):.1f}, "
              f"drift {num(r, 'kink_drift_zone_widths'):.2f} zones; the seeds' SD {sd * 1e3:.3f} mm "
              f"is {sd / e:.1f} × this block error; its width is "
              f"{(w - mean) / math.hypot(se, e):+.1f} combined errors from the seeds' mean")
        out.append(run_row("long400", r, "1", f"4 blocks of {num(r, 'block_periods'):.4g} T; "
                           f"seeds' SD / this block error = {sd / e:.3g}"))

    # More points at a second seed (`seeds-b.toml`, optional): each point's ratio of the two
    # seeds' scatter to its block errors, pooled over the points with p002's (by degrees of
    # freedom, n - 1 a point) into the k used for the line.
    ratios = [(len(widths) - 1, k)]
    # The realisation floor: the scatter between seeds beyond the block errors, relative to the
    # width, c^2 = (SD^2 - block^2) / width^2, per point (dof, c^2).
    floors = [(len(widths) - 1, max(sd * sd - block * block, 0.0) / (mean * mean))]
    extras = [f for f in ("seeds-b.csv", "seeds-c.csv") if os.path.exists(os.path.join(here, f))]
    if extras:
        by_point = {}
        for f in extras:
            for r in rows(os.path.join(here, f)):
                key = r["name"].split("_seed")[0].split("_", 1)[1]
                seed = r["name"].split("_seed")[1] if "_seed" in r["name"] else "?"
                by_point.setdefault(key, []).append((seed, r))
        print(f"\n## More points at other seeds ({', '.join(extras)}), with the grid's seed 1")
        print("| point | seeds | widths (σ) | block errors (σ) | SD (σ) | k |")
        print("|---|---|---|---|---|---|")
        for key, more in by_point.items():
            g = next(x for x in grid if x["name"].split("_", 1)[1] == key)
            okr = [(sd_, r) for sd_, r in [("1", g)] + sorted(more, key=lambda t: t[0])
                   if r["status"] == "ok"]
            if len(okr) < 2:
                print(f"| {key} | {len(okr)} resolved | | | | |")
                continue
            ws = [num(r, "zone_width_m") for _, r in okr]
            es = [num(r, "zone_width_err_m") for _, r in okr]
            sd_i, em = statistics.stdev(ws), statistics.median(es)
            k_i = sd_i / em
            ratios.append((len(ws) - 1, k_i))
            floors.append((len(ws) - 1, max(sd_i * sd_i - em * em, 0.0)
                           / statistics.fmean(ws) ** 2))
            print(f"| {key} | {', '.join(sd_ for sd_, _ in okr)} | "
                  f"{', '.join(f'{w / SIGMA_M:.1f}' for w in ws)} | "
                  f"{', '.join(f'{e / SIGMA_M:.2f}' for e in es)} | {sd_i / SIGMA_M:.2f} "
                  f"| {k_i:.1f} |")
            for sd_, r in more:
                out.append(run_row("seed", r, sd_, f"with the grid's seed 1 and the other "
                                   f"seeds: SD {sd_i:.6g} m, k = {k_i:.3g}"))
        dof = sum(n for n, _ in ratios)
        k_pool = math.sqrt(sum(n * kk * kk for n, kk in ratios) / dof)
        print(f"\nk per point: {', '.join(f'{kk:.1f}' for _, kk in ratios)}; pooled "
              f"(by n - 1 = {dof}): k = {k_pool:.1f}")
        out.append({"check": "k", "name": "pooled", "seed": f"{dof} dof", "status": "",
                    "note": f"k per point {[round(kk, 3) for _, kk in ratios]}, pooled "
                            f"{k_pool:.3g}"})
        scales = [(f"block errors × k = {k:.1f} (p002)", k),
                  (f"block errors × pooled k = {k_pool:.1f}", k_pool)]
    else:
        scales = [(f"block errors × k = {k:.1f}", k)]

    c_pool = math.sqrt(sum(n * c2 for n, c2 in floors) / sum(n for n, _ in floors))
    print(f"\nrealisation floor c per point: "
          f"{', '.join(f'{100 * math.sqrt(c2):.1f} %' for _, c2 in floors)}; pooled "
          f"c = {100 * c_pool:.1f} % of the width, added to the block error in quadrature")
    out.append({"check": "floor", "name": "pooled", "seed": "", "status": "",
                "note": f"c per point {[round(math.sqrt(c2), 4) for _, c2 in floors]}, pooled "
                        f"{c_pool:.4g}"})
    # Error models: (label, total error of a point from its block error e and width w).
    models = [("block errors (as gathered)", lambda e, w: e)]
    models += [(label, lambda e, w, kk=kk: kk * e) for label, kk in scales]
    floor_label = f"block errors ⊕ {100 * c_pool:.1f} % of the width"
    models.append((floor_label, lambda e, w: math.hypot(e, c_pool * w)))

    used = [r for r in grid if r["name"] in fit["points_used"]]
    x = [num(r, "v_max_m_s") for r in used]
    y = [num(r, "zone_width_m") for r in used]
    err = [num(r, "zone_width_err_m") for r in used]
    for label, total in models:
        s = [math.sqrt(total(e, w) ** 2 + SIGMA_M ** 2 / 12) for e, w in zip(err, y)]
        a, b, va, vb, cab, chi2 = line_fit(x, y, s)
        dof = len(x) - 2
        rel = statistics.median(si / yi for si, yi in zip(s, y))
        at = a * LAB_V + b
        at_err = math.sqrt(va * LAB_V ** 2 + 2 * cab * LAB_V + vb)
        print(f"\nline with {label}: width = ({a * 1e3:.1f} ± {math.sqrt(va) * 1e3:.1f}) "
              f"mm/(m/s) · V_max + ({b * 1e3:.2f} ± {math.sqrt(vb) * 1e3:.2f}) mm, "
              f"χ²/dof = {chi2 / dof:.2f} ({dof} dof), median relative error {100 * rel:.1f} %; "
              f"at {LAB_V} m/s: {at / SIGMA_M:.1f} ± {at_err / SIGMA_M:.1f} σ")
        out.append({"check": "line", "name": label, "seed": "", "status": "",
                    "zone_width_m": at, "zone_width_err_m": at_err,
                    "note": f"the line's width at {LAB_V} m/s; slope {a:.6g} s, intercept "
                            f"{b:.6g} m, chi2/dof {chi2 / dof:.3g} ({dof} dof), median "
                            f"relative error {rel:.3g}"})

    # The width against V_max and a_max together (the grid's widths differ by a_max at one
    # V_max): a plane, with the last scale's errors; its a_max term says by how much.
    g = [num(r, "a_max_g") for r in used]
    for label, total in models[-2:]:
        s = [math.sqrt(total(e, w) ** 2 + SIGMA_M ** 2 / 12) for e, w in zip(err, y)]
        (pa, pb, pc), cov, chi2p = plane_fit(x, g, y, s)
        dofp = len(x) - 3
        print(f"\nplane with {label}: width = ({pa * 1e3:.1f} ± "
              f"{math.sqrt(cov[0][0]) * 1e3:.1f}) mm/(m/s) · V_max + ({pb * 1e3:.2f} ± "
              f"{math.sqrt(cov[1][1]) * 1e3:.2f}) mm + ({pc * 1e3:.2f} ± "
              f"{math.sqrt(cov[2][2]) * 1e3:.2f}) mm/g · (a_max - 5.1 g), "
              f"χ²/dof = {chi2p / dofp:.2f} ({dofp} dof); the a_max term "
              f"{pc / math.sqrt(cov[2][2]):+.1f} errors from 0, {0.1 * pc / SIGMA_M:+.2f} σ per 0.1 g")
        out.append({"check": "plane", "name": label, "seed": "", "status": "",
                    "note": f"width = a V_max + b + c (a_max - 5.1 g): a {pa:.6g} s, b {pb:.6g} "
                            f"m, c {pc:.6g} m/g (± {math.sqrt(cov[2][2]):.3g}), chi2/dof "
                            f"{chi2p / dofp:.3g} ({dofp} dof)"})
    # (The last plane, with the floor, predicts the points at the lab's drive below.)

    def plane_at(v, a_max):
        vec = [v, 1.0, a_max - 5.1]
        val = pa * v + pb + pc * (a_max - 5.1)
        var = sum(vec[i] * cov[i][j] * vec[j] for i in range(3) for j in range(3))
        return val, math.sqrt(var)

    for r in fine:
        w, e = num(r, "zone_width_m"), num(r, "zone_width_err_m")
        z = (w - mean) / math.sqrt(sd ** 2 + (k * e) ** 2)
        print(f"\nfine contacts ({r['name']}, {r['status']}): {w * 1e3:.3f} ± {e * 1e3:.3f} mm "
              f"({w / SIGMA_M:.1f} σ), contrast {num(r, 'zone_contrast'):.1f}, drift "
              f"{num(r, 'kink_drift_zone_widths'):.2f} zones; against the coarse seeds' mean: "
              f"{(w - mean) * 1e3:+.3f} mm = {z:+.1f} combined errors")
        out.append(run_row("fine", r, "1"))
    for r in lab:
        w, e = num(r, "zone_width_m"), num(r, "zone_width_err_m")
        # Its block error is already large (low contrast): the realisation floor is added in
        # quadrature rather than scaling it by k (the floor model fits the three measured k).
        tot = math.hypot(e, c_pool * w)
        print(f"\n10-deep lab point ({r['name']}, {r['status']}, V_max "
              f"{num(r, 'v_max_m_s'):.4f} m/s): {w * 1e3:.3f} ± {e * 1e3:.3f} mm = "
              f"{w / SIGMA_M:.1f} ± {e / SIGMA_M:.1f} σ (blocks; with the floor "
              f"in quadrature ± {tot / SIGMA_M:.1f} σ), contrast {num(r, 'zone_contrast'):.1f}, "
              f"drift {num(r, 'kink_drift_zone_widths'):.2f} zones; the band: 16-24 σ, "
              f"{(w - 24 * SIGMA_M) / tot:+.1f} errors from its top")
        out.append(run_row("lab10", r, "1"))
        lab_w, lab_tot = w, tot
        # The 8-deep box at the same drive (`drive92.toml`), if run: depth against drive.
        d92 = os.path.join(here, "drive92.csv")
        for q in rows(d92) if os.path.exists(d92) else []:
            w8, e8 = num(q, "zone_width_m"), num(q, "zone_width_err_m")
            tot8 = math.hypot(e8, c_pool * w8)
            pw, pe = plane_at(num(q, "v_max_m_s"), num(q, "a_max_g"))
            print(f"\n8-deep at the lab point's drive ({q['name']}, {q['status']}): "
                  f"{w8 / SIGMA_M:.1f} ± {tot8 / SIGMA_M:.1f} σ (block error ⊕ the floor), "
                  f"contrast {num(q, 'zone_contrast'):.1f}, drift "
                  f"{num(q, 'kink_drift_zone_widths'):.2f} zones; the plane predicts "
                  f"{pw / SIGMA_M:.1f} ± {pe / SIGMA_M:.1f} σ there ({(w8 - pw) / math.hypot(tot8, pe):+.1f}"
                  f" combined errors); 10 deep minus 8 deep: {(lab_w - w8) / SIGMA_M:+.1f} ± "
                  f"{math.hypot(lab_tot, tot8) / SIGMA_M:.1f} σ")
            out.append(run_row("drive92", q, "1",
                               f"the plane predicts {pw:.6g} ± {pe:.3g} m; 10 deep - 8 deep "
                               f"{lab_w - w8:.6g} ± {math.hypot(lab_tot, tot8):.3g} m"))

    with open(os.path.join(here, "checks.csv"), "w", newline="") as f:
        keys = ["check", "name", "seed", "status", "zone_width_m", "zone_width_err_m",
                "zone_contrast", "kink_drift_zone_widths", "note"]
        wr = csv.DictWriter(f, fieldnames=keys, restval="")
        wr.writeheader()
        wr.writerows(out)
    print("\nwrote checks.csv")


if __name__ == "__main__":
    main()
