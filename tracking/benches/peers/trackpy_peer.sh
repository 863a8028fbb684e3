#!/usr/bin/env bash
# The trackpy peer of `kinkseg bench track`, measured in one run on the same frames:
#   bash tracking/benches/peers/trackpy_peer.sh [FRAMES] [DIR] [REPEATS]
# 1. builds kinkseg (release) and runs `kinkseg bench track` (it writes the frames + truth,
#    times the whole `kinkseg track` run and scores it);
# 2. installs trackpy 0.7 with numba in a virtual environment (pip; once, under target/);
# 3. REPEATS rounds (default 3), alternating: `kinkseg track` with the bench's arguments,
#    trackpy (trackpy_peer.py) with 1 process, trackpy with processes=auto; then the medians
#    of locate+link frames/s and their ratios, and the whole-process ratio: the whole
#    `kinkseg track` run against trackpy's decoding (PIL) + locate + link (the machine's load
#    changes between rounds: compare within this run only).
set -euo pipefail
cd "$(dirname "$0")/../../.."
FRAMES=${1:-40}
DIR=${2:-target/bench-track}
REPEATS=${3:-3}
VENV=${TRACKPY_VENV:-target/trackpy-venv}
BIN=${CARGO_TARGET_DIR:-target}/release/kinkseg
cargo build --release --bin kinkseg
"$BIN" bench track --frames "$FRAMES" --dir "$DIR" | tee "$DIR.kinkseg.txt"
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q "trackpy==0.7" numba pandas scipy pillow
fi
: > "$DIR.rounds.txt"
for r in $(seq 1 "$REPEATS"); do
  echo "round $r: load average $(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$DIR.rounds.txt"
  "$BIN" track "$DIR/frames" --out "$DIR/kinkseg-out" --force --diameter 16 --invert yes \
    --search-range 6 --memory 3 > /dev/null
  python3 - "$DIR/kinkseg-out/track.toml" "$FRAMES" >> "$DIR.rounds.txt" <<'EOF'
import sys, tomllib
t = tomllib.load(open(sys.argv[1], "rb"))["timings_s"]
n = int(sys.argv[2])
print(f"kinkseg locate_link_frames_per_s={n / (t['locate'] + t['link'] + t['resolve']):.3f} "
      f"whole_run_frames_per_s={n / t['total']:.3f}")
EOF
  "$VENV/bin/python" tracking/benches/peers/trackpy_peer.py "$DIR" --processes 1 | tee "$DIR.trackpy1.txt" | tail -1 >> "$DIR.rounds.txt"
  "$VENV/bin/python" tracking/benches/peers/trackpy_peer.py "$DIR" --processes auto | tee "$DIR.trackpyN.txt" | tail -1 >> "$DIR.rounds.txt"
  tail -3 "$DIR.rounds.txt"
done
python3 - "$DIR.rounds.txt" <<'EOF'
import re, statistics, sys
text = open(sys.argv[1]).read()
def med(pattern):
    v = [float(x) for x in re.findall(pattern, text)]
    return statistics.median(v), v
ours, ov = med(r"kinkseg locate_link_frames_per_s=([0-9.]+)")
whole, wv = med(r"whole_run_frames_per_s=([0-9.]+)")
tp1, t1 = med(r"trackpy_locate_link_frames_per_s=([0-9.]+)[^\n]*processes=1\b")
tpn, tn = med(r"trackpy_locate_link_frames_per_s=([0-9.]+)[^\n]*processes=auto")
td1, d1 = med(r"trackpy_with_decode_frames_per_s=([0-9.]+)[^\n]*processes=1\b")
tdn, dn = med(r"trackpy_with_decode_frames_per_s=([0-9.]+)[^\n]*processes=auto")
print(f"medians of {len(ov)} rounds, locate+link frames/s: kinkseg {ours:.2f} {ov}, "
      f"trackpy 1 process {tp1:.2f} {t1}, trackpy processes=auto {tpn:.2f} {tn}")
print(f"kinkseg whole run frames/s: {whole:.2f} {wv}")
print(f"locate+link speed ratio kinkseg/trackpy: {ours / tp1:.1f}x (1 process), "
      f"{ours / tpn:.1f}x (processes=auto); per round: "
      + ", ".join(f"{a / b:.1f}x" for a, b in zip(ov, t1)))
print(f"trackpy decode+locate+link frames/s: 1 process {td1:.2f} {d1}, processes=auto {tdn:.2f} {dn}")
print(f"whole-process ratio, the whole kinkseg track run (decode, locate, kink profiles, link, "
      f"kinks, write) / trackpy decode+locate+link: {whole / td1:.1f}x (1 process), "
      f"{whole / tdn:.1f}x (processes=auto); per round: "
      + ", ".join(f"{a / b:.1f}x" for a, b in zip(wv, d1)))
EOF
echo "machine: $(nproc) cores, $(uname -m); rustc $(rustc --version | cut -d' ' -f2); load average now $(cut -d' ' -f1-3 /proc/loadavg)"
