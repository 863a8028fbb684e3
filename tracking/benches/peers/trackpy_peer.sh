#!/usr/bin/env bash
# The trackpy peer of `kinkseg bench track`, measured in one run on the same frames:
#   bash tracking/benches/peers/trackpy_peer.sh [FRAMES] [DIR]
# 1. builds kinkseg (release) and runs `kinkseg bench track` (it writes the frames + truth and
#    times the whole `kinkseg track` run);
# 2. installs trackpy 0.7 with numba in a virtual environment (pip; once, under target/);
# 3. runs trackpy on the same frames with tuned parameters (trackpy_peer.py), 1 process and
#    all cores, and prints both tables and the speed ratio.
set -euo pipefail
cd "$(dirname "$0")/../../.."
FRAMES=${1:-40}
DIR=${2:-target/bench-track}
VENV=${TRACKPY_VENV:-target/trackpy-venv}
cargo build --release --bin kinkseg
./target/release/kinkseg bench track --frames "$FRAMES" --dir "$DIR" | tee "$DIR.kinkseg.txt"
if [ ! -x "$VENV/bin/python" ]; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q "trackpy==0.7" numba pandas scipy pillow
fi
"$VENV/bin/python" tracking/benches/peers/trackpy_peer.py "$DIR" --processes 1 | tee "$DIR.trackpy1.txt"
"$VENV/bin/python" tracking/benches/peers/trackpy_peer.py "$DIR" --processes auto | tee "$DIR.trackpyN.txt"
ours=$(tail -1 "$DIR.kinkseg.txt" | sed -E 's/.*locate_link_frames_per_s=([0-9.]+).*/\1/')
for f in "$DIR.trackpy1.txt" "$DIR.trackpyN.txt"; do
  theirs=$(tail -1 "$f" | sed -E 's/.*trackpy_locate_link_frames_per_s=([0-9.]+).*/\1/')
  python3 -c "print(f'locate+link speed ratio kinkseg/trackpy ({\"$f\".rsplit(\".\",2)[-2]}): {$ours/$theirs:.1f}x')"
done
echo "machine: $(nproc) cores, $(uname -m); rustc $(rustc --version | cut -d' ' -f2)"
