#!/usr/bin/env bash
# The busy-machine table of docs/benchmarks.md ("Busy machine: the region width"): kinkseg's
# DEM on 1 and 2 threads, idle and beside one CPU-bound busy process (`bench dem --contend 1`),
# with the region width measured (auto) or fixed to the pool, in interleaved rounds; prints
# each run, then the medians and the median of the per-round ratios.
#
#   sim/benches/peers/busy_machine.sh [ROUNDS] [KINKSEG]
#
# ROUNDS defaults to 5; KINKSEG to target/release/kinkseg (build it first: cargo build --release).
# Run it on an otherwise idle machine: about 15 minutes on 2 cores.
set -euo pipefail
rounds=${1:-5}
K=${2:-target/release/kinkseg}
[ -x "$K" ] || { echo "no $K: cargo build --release first" >&2; exit 1; }
log=$(mktemp)
trap 'rm -f "$log"' EXIT

one() { # round scene cycles cond threads width
  local args=(bench dem --scene "$2" --cycles "$3" --width "$6" --threads "$5")
  [ "$4" = busy ] && args+=(--contend 1)
  local load rate
  load=$(cut -d' ' -f1 /proc/loadavg)
  rate=$("$K" "${args[@]}" 2>/dev/null | tail -1 | sed -E 's/^particle_steps_per_s=([0-9]+) .*/\1/')
  echo "$1 $2 $4 $5 $6 $rate $load" | tee -a "$log"
}

echo "round scene machine threads width particle_steps_per_s load"
for r in $(seq "$rounds"); do
  one "$r" paper-fig2 0.2 idle 1 auto
  one "$r" paper-fig2 0.2 idle 2 auto
  one "$r" paper-fig2 0.2 idle 2 pool
done
for r in $(seq "$rounds"); do
  one "$r" bench-layer 6 idle 1 auto
  one "$r" bench-layer 6 idle 2 auto
  one "$r" bench-layer 6 idle 2 pool
  one "$r" bench-layer 6 busy 1 auto
  one "$r" bench-layer 6 busy 2 auto
done

median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
rate_of() { awk -v s="$1" -v m="$2" -v t="$3" -v w="$4" '$2==s && $3==m && $4==t && $5==w {print $1, $6}' "$log"; }
echo
echo "medians (particle-steps/s):"
for k in "paper-fig2 idle 1 auto" "paper-fig2 idle 2 auto" "paper-fig2 idle 2 pool" \
  "bench-layer idle 1 auto" "bench-layer idle 2 auto" "bench-layer idle 2 pool" \
  "bench-layer busy 1 auto" "bench-layer busy 2 auto"; do
  set -- $k
  printf '%-40s %s\n' "$k" "$(rate_of "$@" | awk '{print $2}' | median)"
done
ratio() { # scene machine: 2 threads auto over 1 thread, paired by round
  join <(rate_of "$1" "$2" 2 auto | sort) <(rate_of "$1" "$2" 1 auto | sort) |
    awk '{print $2 / $3}' | median
}
echo
echo "paired 2 threads / 1 thread (median over rounds):"
echo "bench-layer idle $(ratio bench-layer idle)"
echo "bench-layer busy $(ratio bench-layer busy)   (requirement >= 0.90)"
echo "paper-fig2  idle $(ratio paper-fig2 idle)   (target >= 1.8)"
