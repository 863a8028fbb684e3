#!/usr/bin/env python3
"""The trapping tables (data/paper/trapping/README.md) from finished, analysed runs.

usage: trapping_table.py runs SIMDIR...      > trapping.csv      (one row a run)
       trapping_table.py bands SIMDIR...     > by_distance.csv   (one row a run and band)
       trapping_table.py at T SIMDIR...      > at_T.csv          (one row a run: its state at T periods)
       trapping_table.py tracers SIMDIR...   > tracers.csv       (large grains against small-grain tracers)
       trapping_table.py mean T0 T1 SIMDIR...  > mean.csv        (the trapped count averaged over T0..T1 periods)

Each SIMDIR is a `kinkseg simulate` folder of a scene of this folder on which
`kinkseg analyze SIMDIR --skip 2` has run (SIMDIR/analysis/trapping/: analysis.json,
trap_times.csv, frames.csv). Everything is read from those files; nothing is computed here that
`analyze` does not write, except:

- the diameter ratio (the large grains' diameter over sigma, from SIMDIR/scene.toml);
- the monolayer bound as a count (analysis.json's bound per metre x the kink length);
- the trapped fraction: trapped at the end over the large grains;
- `at T`: the trapped count and segregation index in the frame nearest T periods after the
  first (frames.csv), and the fraction trapped then, so that runs of different lengths are
  compared at one time;
- `at T`'s chance baseline: a grain is trapped within `trap_distance_m` (two of its own
  diameters) of the kink, so the window narrows with the diameter ratio. The fraction that
  window would hold by chance, were the grains spread evenly along x over the box, is
  p = 2 trap_distance / (Lx - d), and the chance-corrected fraction is (f - p) / (1 - p):
  0 for grains that ignore the kink, 1 for all trapped, negative for grains that avoid it;
- `tracers`: the large grains' summary (analysis/trapping/) beside that of the small-grain
  tracers `analyze` writes (analysis/tracers/: the small grains at the surface at the first
  strobe where the large grains started, by the same rules with two small diameters as the trap
  distance): D, the trapped fraction at the end and its chance correction, the leak events a
  grain, the approach speed;
- `mean T0 T1`: the trapped count averaged over the frames T0 to T1 periods after the first
  (the count at one frame fluctuates: grains leave and return), as a fraction and
  chance-corrected as in `at`; its standard error from 5 equal time blocks (the block means'
  standard deviation over sqrt(5)), which understates the error when a block is shorter than the
  count's correlation time;
- `bands`: grains grouped by starting distance in zone half-widths of paper-fig2 (9.5 sigma: the
  bands of the scene are centred at 0, 1, 2, 3, 4 of them), the fraction trapped by the end and
  the median time to trap in each.
"""
import csv, json, math, statistics, sys, tomllib

HALF_WIDTH_SIGMA = 9.5


def load(d):
    scene = tomllib.load(open(f"{d}/scene.toml", "rb"))
    a = json.load(open(f"{d}/analysis/trapping/analysis.json"))
    times = list(csv.DictReader(open(f"{d}/analysis/trapping/trap_times.csv")))
    frames = list(csv.DictReader(open(f"{d}/analysis/trapping/frames.csv")))
    return scene, a, times, frames


def num(v):
    return float("nan") if v is None else float(v)


def chance(trap_distance_m, scene, diameter_m):
    """The fraction a window of +-trap_distance_m about the kink holds for grains of diameter_m
    spread evenly along the box: p = 2 trap distance / (Lx - d), at most 1."""
    return min(1.0, 2 * trap_distance_m / (scene["layer"]["lx_m"] - diameter_m))


def corrected(f, p):
    """The chance-corrected fraction (f - p) / (1 - p)."""
    return (f - p) / (1 - p)


def periods(frames, a):
    """Each frame's time in periods after the first frame."""
    t0 = float(frames[0]["t_s"])
    return [(float(r["t_s"]) - t0) / a["period_s"] for r in frames]


def runs(dirs):
    w = csv.writer(sys.stdout)
    w.writerow([
        "run", "diameter_ratio", "large_grains", "periods", "trapped_at_start", "trapped_at_end",
        "trapped_fraction", "monolayer_bound_count", "trapped_slope_end_per_T",
        "trapped_slope_end_err_per_T", "saturated", "segregation_index_start",
        "segregation_index_end", "zone_width_mm", "zone_width_err_mm", "approach_speed_mm_s",
        "approach_speed_err_mm_s", "diffusion_m2_s", "diffusion_err_m2_s",
        "time_to_trap_median_T", "leak_events",
    ])
    for d in dirs:
        scene, a, times, frames = load(d)
        sigma = scene["layer"]["sigma_m"]
        ratio = scene["large"][0]["diameter_m"] / sigma
        T = a["period_s"]
        n = a["grains"]
        slope, err = num(a["trapped_slope_end_per_s"]) * T, num(a["trapped_slope_end_err_per_s"]) * T
        w.writerow([
            d.rstrip("/").split("/")[-1], f"{ratio:.3g}", n,
            f"{float(frames[-1]['t_s']) / T:.0f}", a["trapped_at_start"], a["trapped_at_end"],
            f"{a['trapped_at_end'] / n:.3f}",
            f"{num(a['monolayer_bound_per_m']) * a['kink_length_m']:.1f}",
            f"{slope:.3g}", f"{err:.2g}", str(abs(slope) <= 2 * err).lower(),
            f"{num(a['segregation_index_start']):.3g}", f"{num(a['segregation_index_end']):.3g}",
            f"{num(a['zone_width_m']) * 1e3:.3g}", f"{num(a['zone_width_err_m']) * 1e3:.2g}",
            f"{num(a['approach_speed_m_s']) * 1e3:.3g}",
            f"{num(a['approach_speed_err_m_s']) * 1e3:.2g}",
            f"{num(a['diffusion_m2_s']):.3g}", f"{num(a['diffusion_err_m2_s']):.2g}",
            f"{num(a['time_to_trap_median_periods']):.3g}", a["leak_events"],
        ])


def bands(dirs):
    w = csv.writer(sys.stdout)
    w.writerow([
        "run", "diameter_ratio", "band_half_widths", "grains", "trapped_at_end",
        "trapped_fraction", "time_to_trap_median_T", "time_to_trap_min_T", "time_to_trap_max_T",
        "never_trapped",
    ])
    for d in dirs:
        scene, a, times, frames = load(d)
        sigma = scene["layer"]["sigma_m"]
        ratio = scene["large"][0]["diameter_m"] / sigma
        by = {}
        for t in times:
            k = round(float(t["start_distance_m"]) / (HALF_WIDTH_SIGMA * sigma))
            by.setdefault(k, []).append(t)
        for k in sorted(by):
            g = by[k]
            tt = [float(t["time_to_trap_periods"]) for t in g if t["time_to_trap_periods"]]
            trapped = sum(1 for t in g if t["final_state"] == "trapped")
            never = sum(1 for t in g if not t["time_to_trap_periods"] and t["final_state"] != "trapped")
            med = statistics.median(tt) if tt else math.nan
            w.writerow([
                d.rstrip("/").split("/")[-1], f"{ratio:.3g}", k, len(g), trapped,
                f"{trapped / len(g):.2f}", f"{med:.3g}",
                f"{min(tt):.3g}" if tt else "nan", f"{max(tt):.3g}" if tt else "nan", never,
            ])


def at(args):
    T_at = float(args[0])
    w = csv.writer(sys.stdout)
    w.writerow(["run", "diameter_ratio", "large_grains", "at_T", "trapped", "trapped_fraction",
                "segregation_index", "trapped_by_then_ever", "chance_fraction",
                "chance_corrected_fraction"])
    for d in args[1:]:
        scene, a, times, frames = load(d)
        ratio = scene["large"][0]["diameter_m"] / scene["layer"]["sigma_m"]
        t_row, row = min(zip(periods(frames, a), frames), key=lambda tr: abs(tr[0] - T_at))
        n = a["grains"]
        ever = sum(1 for t in times if t["time_to_trap_periods"] and float(t["time_to_trap_periods"]) <= t_row)
        f = int(row["trapped"]) / n
        p = chance(a["trap_distance_m"], scene, scene["large"][0]["diameter_m"])
        w.writerow([d.rstrip("/").split("/")[-1], f"{ratio:.3g}", n, f"{t_row:.1f}", row["trapped"],
                    f"{f:.3f}", f"{num(row['segregation_index']):.3g}", ever, f"{p:.3f}",
                    f"{corrected(f, p):.3f}"])


def mean(args):
    T0, T1 = float(args[0]), float(args[1])
    w = csv.writer(sys.stdout)
    w.writerow(["run", "diameter_ratio", "large_grains", "from_T", "to_T", "frames",
                "trapped_mean", "trapped_mean_err", "trapped_fraction_mean", "chance_fraction",
                "chance_corrected_fraction_mean"])
    for d in args[2:]:
        scene, a, times, frames = load(d)
        ratio = scene["large"][0]["diameter_m"] / scene["layer"]["sigma_m"]
        c = [int(r["trapped"]) for t, r in zip(periods(frames, a), frames) if T0 <= t <= T1]
        if len(c) < 5:
            sys.exit(f"{d}: {len(c)} frames between {T0} and {T1} T; at least 5 are needed")
        k = len(c) // 5
        blocks = [statistics.mean(c[i * k:(i + 1) * k]) for i in range(5)]
        m, n = statistics.mean(c), a["grains"]
        err = statistics.stdev(blocks) / math.sqrt(5)
        p = chance(a["trap_distance_m"], scene, scene["large"][0]["diameter_m"])
        f = m / n
        w.writerow([d.rstrip("/").split("/")[-1], f"{ratio:.3g}", n, f"{T0:g}", f"{T1:g}", len(c),
                    f"{m:.2f}", f"{err:.2f}", f"{f:.3f}", f"{p:.3f}", f"{corrected(f, p):.3f}"])


def tracers(dirs):
    w = csv.writer(sys.stdout)
    w.writerow(["run", "diameter_ratio", "who", "grains", "diffusion_m2_s", "diffusion_err_m2_s",
                "trapped_fraction_end", "chance_fraction", "chance_corrected_fraction",
                "leak_events_per_grain", "approach_speed_mm_s"])
    for d in dirs:
        scene = tomllib.load(open(f"{d}/scene.toml", "rb"))
        ratio = scene["large"][0]["diameter_m"] / scene["layer"]["sigma_m"]
        for who, sub, diam in (("large", "trapping", scene["large"][0]["diameter_m"]),
                               ("tracers", "tracers", scene["layer"]["sigma_m"])):
            a = json.load(open(f"{d}/analysis/{sub}/analysis.json"))
            n = a["grains"]
            f = a["trapped_at_end"] / n
            p = chance(a["trap_distance_m"], scene, diam)
            w.writerow([d.rstrip("/").split("/")[-1], f"{ratio:.3g}", who, n,
                        f"{num(a['diffusion_m2_s']):.3g}", f"{num(a['diffusion_err_m2_s']):.2g}",
                        f"{f:.3f}", f"{p:.3f}", f"{corrected(f, p):.3f}",
                        f"{a['leak_events'] / n:.2f}",
                        f"{num(a['approach_speed_m_s']) * 1e3:.3g}"])


if __name__ == "__main__":
    modes = {"runs": runs, "bands": bands, "at": at, "tracers": tracers, "mean": mean}
    if len(sys.argv) < 3 or sys.argv[1] not in modes:
        sys.exit(__doc__)
    modes[sys.argv[1]](sys.argv[2:])
