#!/usr/bin/env python3
"""Cut a finished simulation folder to its first N strobes, to analyse a window of a long run.

usage: cut_run.py SIMDIR OUTDIR N      (needs pyarrow)

The run is deterministic (the same scene and seed give bit-identical strobes), so the cut holds
the values `kinkseg simulate --cycles N` would give for the run's scene: strobe.parquet,
kinks.csv and series.csv up to the N-th strobe (the parquet rewritten by pyarrow, the CSV rows
copied), scene.toml with `cycles = N`, and a run.toml with the counts.
`kinkseg analyze OUTDIR --skip 2` then analyses those N periods. Used to set the first 100 T of
the 600 T `pbt` run beside the 100 T check at the default contacts (README.md).
OUTDIR must not exist.
"""
import sys, os, csv, re
import pyarrow.parquet as pq, pyarrow.compute as pc
src, dst, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
os.makedirs(dst)
t = pq.read_table(f"{src}/strobe.parquet")
t = t.filter(pc.less(t["frame"], n))
pq.write_table(t, f"{dst}/strobe.parquet")
t_end = max(t["t_s"].to_pylist())
with open(f"{src}/kinks.csv") as f, open(f"{dst}/kinks.csv", "w", newline="") as g:
    r = csv.reader(f); w = csv.writer(g); w.writerow(next(r))
    for row in r:
        if int(row[0]) < n: w.writerow(row)
with open(f"{src}/series.csv") as f, open(f"{dst}/series.csv", "w") as g:
    lines = f.readlines(); g.write(lines[0])
    for l in lines[1:]:
        if float(l.split(",")[0]) <= t_end + 1e-9: g.write(l)
s = open(f"{src}/scene.toml").read()
s = re.sub(r"\ncycles = [0-9.]+\n", f"\ncycles = {n}\n", s, count=1)
open(f"{dst}/scene.toml", "w").write(s)
grains = len(set(t["id"].to_pylist()))
open(f"{dst}/run.toml", "w").write(f"grains = {grains}\nframes = {n}\nstrobe_rows = {t.num_rows}\n")
print(dst, n, "frames", t.num_rows, "rows, t_end", t_end)
