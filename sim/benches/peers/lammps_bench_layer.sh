#!/usr/bin/env bash
# kinkseg vs LAMMPS on the `bench-layer` scene (3,200 grains, 40σ × 10σ, depth 8, Γ = 5 at
# 70 Hz for σ = 165 µm, constant e = 0.7, μ = 0.5, t_c = 0.005 τ, dt = t_c/50, k_t = 2/7 k_n,
# γ_t = γ_n/2, sidewalls, periodic y), measured in one run on this machine.
#
#   sim/benches/peers/lammps_bench_layer.sh [CYCLES] [CORES]
#
# CYCLES: drive cycles to run (default 1; one cycle = 34,830 steps). CORES (default 1): also
# compare kinkseg on CORES threads against LAMMPS on CORES MPI ranks. REPEATS (environment,
# default 5): each code runs that many times, interleaved (kinkseg, LAMMPS, kinkseg, ...), and
# the median rate of each counts (shared machines are noisy; interleaving exposes both codes to
# the same load, the median ignores the odd disturbed run; each run's rates and the load
# average are printed to stderr).
# Installs LAMMPS with apt-get if `lmp` is missing. Both codes start from the same settled start
# (written by `kinkseg bench dem --write-lammps`, never timed) with every grain moving with the
# plate. LAMMPS: pair_style gran/hooke/history (the pair's k_n, γ_n), sidewalls as wall/gran and
# the plate as wall/gran/region on a moving plane (the walls' k = 2 k_pair so that e, t_c are the
# same as grain-grain, as in kinkseg). One known difference: LAMMPS caps friction at μ|F_n|,
# kinkseg at μ max(F_n, 0) (no friction in tension); the cost is the same.
# Prints each code's median particle-steps/s and, as the last line, the per-core ratio(s) of
# the medians.
set -euo pipefail
cd "$(dirname "$0")/../../.."
cycles="${1:-1}"
cores="${2:-1}"
repeats="${REPEATS:-5}"

if ! command -v lmp >/dev/null 2>&1; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq lammps
fi
cargo build --release --bin kinkseg >&2
tdir="${CARGO_TARGET_DIR:-target}"
kbin="$tdir/release/kinkseg"
dir="$tdir/lammps-bench"
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
"$kbin" bench dem --scene bench-layer --cycles "$cycles" --write-lammps "$dir" >&2

cat > "$dir/in.bench" <<'LMP'
# bench-layer in LAMMPS (reduced units σ = m = g = 1); parameters from params.lmp
units           lj
atom_style      sphere
dimension       3
boundary        f p f
newton          off
comm_modify     vel yes
read_data       start.data
include         params.lmp
neighbor        0.1 bin
neigh_modify    delay 0 every 1 check yes
pair_style      gran/hooke/history ${kn} ${kt} ${gn} ${gt} ${mu} 1
pair_coeff      * *
timestep        ${dt}
velocity        all set 0.0 0.0 ${v0} units box
fix             integrate all nve/sphere
fix             grav all gravity 1.0 vector 0 0 -1
fix             side all wall/gran hooke/history ${knw} ${ktw} ${gn} ${gt} ${mu} 1 xplane 0.0 ${lx}
variable        zp equal v_amp*sin(v_omega*time)
region          plate plane 0 0 0 0 0 1 side in move NULL NULL v_zp units box
fix             plate all wall/gran/region hooke/history ${knw} ${ktw} ${gn} ${gt} ${mu} 1 region plate
thermo          5000
thermo_style    custom step time atoms ke v_zp
run             ${steps}
LMP

rate() { awk -v n="$1" -v s="$2" -v t="$3" 'BEGIN { printf "%.0f", n * s / t }'; }
grains=$(awk '/variable grains/ {print $4}' "$dir/params.lmp")
steps=$(awk '/variable steps/ {print $4}' "$dir/params.lmp")

lammps_rate() {  # $1 = ranks
  local log="$dir/log.$1.lammps" launcher=()
  if [ "$1" -gt 1 ]; then launcher=(mpirun --allow-run-as-root --oversubscribe -np "$1"); fi
  (cd "$dir" && "${launcher[@]}" lmp -in in.bench -log "$(basename "$log")" -screen none -nocite)
  local secs
  secs=$(awk '/^Loop time of/ {print $4}' "$log")
  [ "$(awk '/^Loop time of/ {print $12}' "$log")" = "$grains" ] || { echo "LAMMPS lost grains" >&2; exit 1; }
  rate "$grains" "$steps" "$secs"
}
kinkseg_rate() {  # $1 = threads
  "$kbin" bench dem --scene bench-layer --cycles "$cycles" --threads "$1" | tail -n 1 \
    | sed -E 's/^particle_steps_per_s=([0-9.]+) .*/\1/'
}

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
echo "LAMMPS: $(lmp -h | grep -m1 'Large-scale' | sed 's/.*Simulator - //')"
echo "kinkseg: $("$kbin" --version)"
echo "scene bench-layer: $grains grains, $steps steps ($cycles cycles)"
median() { tr ' ' '\n' | sed '/^$/d' | sort -g | awk '{ v[NR] = $1 } END { print (NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2) }'; }
best() {  # $1 = cores: medians of $repeats interleaved runs of each; prints "kinkseg lammps"
  local ks="" ls="" k l r
  for r in $(seq 1 "$repeats"); do
    k=$(kinkseg_rate "$1")
    l=$(lammps_rate "$1")
    echo "  run $r on $1 core(s): kinkseg $k, LAMMPS $l, ratio $(awk -v a="$k" -v b="$l" 'BEGIN { printf "%.2f", a / b }') (load $(cut -d' ' -f1 /proc/loadavg))" >&2
    ks="$ks $k"
    ls="$ls $l"
  done
  echo "$(echo "$ks" | median) $(echo "$ls" | median)"
}
read -r k1 l1 < <(best 1)
echo "kinkseg 1 thread: particle_steps_per_s=$k1 (median of $repeats)"
echo "LAMMPS  1 rank:   particle_steps_per_s=$l1 (median of $repeats)"
line="ratio_per_core_1=$(awk -v a="$k1" -v b="$l1" 'BEGIN { printf "%.2f", a / b }')"
if [ "$cores" -gt 1 ]; then
  read -r kn ln < <(best "$cores")
  echo "kinkseg $cores threads: particle_steps_per_s=$kn"
  echo "LAMMPS  $cores ranks:   particle_steps_per_s=$ln"
  line="$line ratio_per_core_$cores=$(awk -v a="$kn" -v b="$ln" 'BEGIN { printf "%.2f", a / (b * 1.0) }')"
fi
echo "$line"
