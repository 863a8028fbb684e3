#!/usr/bin/env python3
"""The harvesting table (docs/kink-steering.md, "Harvesting") from finished runs.

usage: harvest_table.py SIMDIR... > harvest.csv

Each SIMDIR is a `kinkseg simulate` folder of a harvest scene on which `kinkseg analyze SIMDIR`
has run (it writes SIMDIR/analysis/trapping/grains.csv and analysis.json). A large grain is delivered when
it ends trapped by the kink (`analyze`'s rule) within 16 σ (a quarter of the 64 σ box) of the
right sidewall; grains that end within 16 σ of a wall untrapped were carried there by the
wall's own roll;
the sweep speed is the kink's mean speed over the sweep (after the Δφ step at 0.72 s) from
SIMDIR/kinks.csv, in m/s and in layer depths per 2T.
"""
import csv, json, math, sys, tomllib

rows = []
for d in sys.argv[1:]:
    scene = tomllib.load(open(f"{d}/scene.toml", "rb"))
    sigma = scene["layer"]["sigma_m"]
    lx = scene["layer"]["lx_m"]
    depth = scene["layer"]["depth"]
    f = scene["drive"]["frequency_hz"]
    last = {}
    for r in csv.DictReader(open(f"{d}/analysis/trapping/grains.csv")):
        t = float(r["t_s"])
        if r["particle"] not in last or t >= last[r["particle"]][0]:
            last[r["particle"]] = (t, float(r["x_m"]), r["state"])
    n = len(last)
    delivered = sum(1 for t, x, s in last.values() if x >= lx - 16 * sigma and s == "trapped")
    right_roll = sum(1 for t, x, s in last.values() if x >= lx - 16 * sigma and s != "trapped")
    left_roll = sum(1 for t, x, s in last.values() if x <= 16 * sigma and s != "trapped")
    trapped = sum(1 for t, x, s in last.values() if s == "trapped")
    # Kink speed over the sweep: the least-squares slope of the mean kink x after 0.75 s
    # until it comes within 6 σ of a wall.
    by_t = {}
    for r in csv.DictReader(open(f"{d}/kinks.csv")):
        by_t.setdefault(float(r["t_s"]), []).append(float(r["x_m"]))
    pts = [(t, sum(v) / len(v)) for t, v in sorted(by_t.items()) if t > 0.75]
    pts2 = []
    for t, x in pts:
        if x > lx - 6 * sigma or x < 6 * sigma:
            break
        pts2.append((t, x))
    if len(pts2) >= 3:
        mt = sum(p[0] for p in pts2) / len(pts2)
        mx = sum(p[1] for p in pts2) / len(pts2)
        v = sum((p[0] - mt) * (p[1] - mx) for p in pts2) / sum((p[0] - mt) ** 2 for p in pts2)
    else:
        v = math.nan
    a = json.load(open(f"{d}/analysis/trapping/analysis.json"))
    num = lambda k: math.nan if a.get(k) is None else a[k]
    rows.append({
        "run": d.rstrip("/").split("/")[-1],
        "a_max_g": scene["drive"]["a_max_g"],
        "sub_ratio": scene["drive"]["sub_ratio"],
        "sweep_speed_m_s": f"{v:.4e}",
        "sweep_speed_depths_per_2t": f"{v * 2 / f / (depth * sigma):.4f}",
        "large_grains": n,
        "delivered": delivered,
        "delivered_fraction": f"{delivered / n:.2f}" if n else "nan",
        "trapped_at_end": trapped,
        "untrapped_at_right_wall": right_roll,
        "untrapped_at_left_wall": left_roll,
        "kink_last_x_sigma": f"{pts[-1][1] / sigma:.1f}" if pts else "nan",
        "leak_events": a["leak_events"],
        "leak_kink_speed_depths_per_2t": f"{num('leak_kink_speed_depths_per_2t'):.3f}",
        "leak_kink_speed_err_depths_per_2t": f"{num('leak_kink_speed_err_depths_per_2t'):.3f}",
        "max_held_kink_speed_depths_per_2t": f"{num('max_held_kink_speed_depths_per_2t'):.3f}",
    })
w = csv.DictWriter(sys.stdout, fieldnames=list(rows[0].keys()))
w.writeheader()
w.writerows(rows)
