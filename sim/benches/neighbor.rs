//! The neighbour rebuild alone: `sim::dem::neighbor::rebuild` on one configuration, repeated,
//! to measure what a rebuild costs per grain apart from the step around it (in the paper's
//! bidisperse box the rebuilds took half the step: docs/engine.md).
//!
//! `cargo bench -p kinkseg-sim --bench neighbor -- [FILE|bed] [REBUILDS] [SKIN]`
//! (defaults: bed 200 0.1). FILE: a first line `# ly LY`, then one grain a line,
//! `radius x y z` in σ (a strobe of a run, say). `bed`: a jittered lattice bed of the paper's
//! box, 160 σ × 13 σ × 8 deep (16,640 grains of σ) with 36 grains of 2 σ on its surface.
//! Prints the grains, the list's entries and the median ns per grain per rebuild of 5 rounds.

use std::time::Instant;

use kinkseg_sim::dem::neighbor::{ListKind, NeighborList, rebuild};
use kinkseg_sim::dem::{Particles, Species};
use nalgebra::Vector3;

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let what = args.first().map_or("bed", |s| s.as_str());
    let rebuilds: usize = args.get(1).map_or(200, |s| s.parse().expect("rebuilds"));
    let skin: f64 = args.get(2).map_or(0.1, |s| s.parse().expect("skin"));
    let (mut p, ly) = if what == "bed" { bed() } else { read(what) };
    let mut list = NeighborList::new(ListKind::Half, skin);
    rebuild(&mut list, &mut p, ly);
    let mut per_grain = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        for _ in 0..rebuilds {
            rebuild(&mut list, &mut p, ly);
        }
        per_grain.push(t.elapsed().as_secs_f64() * 1e9 / (rebuilds * p.len()) as f64);
    }
    per_grain.sort_by(f64::total_cmp);
    println!(
        "grains={} entries={} skin={skin} threads={} rebuild_ns_per_grain={:.1} (rounds {:?})",
        p.len(),
        list.len(),
        rayon::current_num_threads(),
        per_grain[2],
        per_grain
            .iter()
            .map(|x| (x * 10.0).round() / 10.0)
            .collect::<Vec<_>>()
    );
}

/// Grains of radius `a` at `x`.
fn grain(p: &mut Particles, a: f64, x: Vector3<f64>) {
    let s = Species {
        diameter: 2.0 * a,
        density: 1.0,
    };
    p.push(&s, u16::from(a > 0.5), x, Vector3::zeros());
}

/// A packed bed of the paper's box with large grains on top (deterministic jitter).
fn bed() -> (Particles, f64) {
    let (lx, ly, depth) = (160.0, 13.0, 8usize);
    let mut p = Particles::new();
    let mut h: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut jitter = || {
        h ^= h << 13;
        h ^= h >> 7;
        h ^= h << 17;
        (h >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    // Square layers of σ spacing, 0.8 σ apart and offset by half a cell: each grain has 12
    // neighbours within 1.07 σ (a denser list than a driven layer's).
    let (nx, ny) = (lx as usize, ly as usize);
    for k in 0..depth {
        for iy in 0..ny {
            for ix in 0..nx {
                let off = 0.5 * (k % 2) as f64;
                let (x, y, z) = (
                    ix as f64 + off + 0.5,
                    iy as f64 + off + 0.5,
                    0.5 + 0.8 * k as f64,
                );
                grain(
                    &mut p,
                    0.5,
                    Vector3::new(
                        x + 0.1 * jitter(),
                        (y + 0.1 * jitter()).rem_euclid(ly),
                        z + 0.1 * jitter(),
                    ),
                );
            }
        }
    }
    let top = 0.5 + 0.8 * depth as f64;
    for l in 0..36 {
        let x = 20.0 + 120.0 * (l as f64 + 0.5) / 36.0;
        grain(
            &mut p,
            1.0,
            Vector3::new(x, (3.7 * l as f64) % ly, top + 0.6),
        );
    }
    (p, ly)
}

/// A configuration file (module docs).
fn read(path: &str) -> (Particles, f64) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut lines = text.lines();
    let ly: f64 = lines
        .next()
        .and_then(|l| l.strip_prefix("# ly "))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("{path}: the first line must be `# ly LY`"));
    let mut p = Particles::new();
    for (k, l) in lines.enumerate() {
        let v: Vec<f64> = l
            .split_whitespace()
            .map(|t| {
                t.parse()
                    .unwrap_or_else(|_| panic!("{path}:{}: {l}", k + 2))
            })
            .collect();
        assert_eq!(v.len(), 4, "{path}:{}: radius x y z", k + 2);
        grain(&mut p, v[0], Vector3::new(v[1], v[2].rem_euclid(ly), v[3]));
    }
    (p, ly)
}
