//! The LAMMPS bridge's physics, against kinkseg's own engine from the same prepared state
//! (slow: each runs both engines for minutes; docs/lammps.md has the figures):
//!
//! `cargo test --release -p kinkseg --test cli -- --ignored lammps_physics --test-threads 1`
//!
//! - `bench-layer` (constant e: the same contact law in both) over 20 T: the layer's
//!   centre-of-mass height, averaged at each of the 40 phases of the 2T cycle, agrees within
//!   0.5 σ at every phase (a deck written by hand gave 0.37 σ).
//! - a kinked layer (`fig4-narrow`'s 64 σ × 4 σ box with the deck's constant e, 40 T): the kink
//!   survives in LAMMPS, and the zone width, the kink's drift and the down-flow at the kink
//!   agree within 2 combined standard errors.

use crate::common::{kinkseg, scratch, text};
use crate::lammps::run_lammps;
use std::path::Path;

/// series.csv's (t_s, com_z_m) rows.
fn com_series(dir: &Path) -> Vec<(f64, f64)> {
    std::fs::read_to_string(dir.join("series.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[0], v[2])
        })
        .collect()
}

/// The mean of each of `bins` phases of the 2T cycle (by sample index: both series have the
/// same samples a period from the same start).
fn phase_means(s: &[(f64, f64)], bins: usize) -> Vec<f64> {
    let mut sum = vec![0.0; bins];
    let mut n = vec![0usize; bins];
    for (k, (_, z)) in s.iter().enumerate() {
        sum[k % bins] += z;
        n[k % bins] += 1;
    }
    sum.iter().zip(&n).map(|(s, n)| s / *n as f64).collect()
}

#[test]
#[ignore = "slow: 20 T of bench-layer in LAMMPS and in kinkseg (minutes)"]
fn lammps_physics_bench_layer_centre_of_mass() {
    let dir = scratch("lammps-physics-com");
    for args in [
        &[
            "export",
            "lammps",
            "--scene",
            "bench-layer",
            "--out",
            "deck",
            "--cycles",
            "20",
        ][..],
        &[
            "simulate",
            "--scene",
            "bench-layer",
            "--out",
            "native",
            "--cycles",
            "20",
        ][..],
    ] {
        let out = kinkseg(&dir, args);
        assert!(out.status.success(), "{}", text(&out));
    }
    run_lammps(&dir.join("deck"), 2);
    let out = kinkseg(&dir, &["import", "lammps", "deck", "--out", "imported"]);
    assert!(out.status.success(), "{}", text(&out));
    let sigma = 165e-6;
    let (a, b) = (
        com_series(&dir.join("imported")),
        com_series(&dir.join("native")),
    );
    let n = a.len().min(b.len());
    let (ma, mb) = (phase_means(&a[..n], 40), phase_means(&b[..n], 40));
    let worst = ma
        .iter()
        .zip(&mb)
        .map(|(x, y)| (x - y).abs() / sigma)
        .fold(0.0f64, f64::max);
    let range =
        mb.iter().cloned().fold(f64::MIN, f64::max) - mb.iter().cloned().fold(f64::MAX, f64::min);
    eprintln!(
        "bench-layer, 20 T: centre of mass at 40 phases of 2T, largest difference {worst:.3} σ ({:.1} % of the {:.2} σ range)",
        100.0 * worst * sigma / range,
        range / sigma
    );
    assert!(worst <= 0.5, "largest difference {worst:.3} σ");
}

/// fig4-narrow with the constant e = 0.7 that a deck uses, so that both engines run one law.
const NARROW_CONSTANT_E: &str = "name = \"narrow-constant-e\"\n\
description = \"fig4-narrow with constant e = 0.7 (the LAMMPS deck's law)\"\n\
seed = 1\ncycles = 40\n\n[layer]\nsigma_m = 165e-6\ndensity_kg_m3 = 8300\nlx_m = 0.01056\n\
ly_m = 0.00066\ndepth = 8\n\n[drive]\nfrequency_hz = 69\na_max_g = 5.2\n\n[contact]\n\
contact_time_s = 4.1e-5\nsteps_per_contact = 20\nrestitution_model = \"constant\"\n\
restitution = 0.7\nfriction = 0.5\ntangential_damping_ratio = 1.0\nneighbor_skin = 0.3\n\n\
[kink]\nseed = true\nf2_cycles = 8\n\n[output]\nstrobe_every_periods = 1\n";

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("analysis/analysis.json")).unwrap())
        .unwrap()
}

#[test]
#[ignore = "slow: 40 T of a 2,048-grain kinked layer in LAMMPS and in kinkseg"]
fn lammps_physics_kinked_layer_zone() {
    let dir = scratch("lammps-physics-kink");
    std::fs::write(dir.join("narrow.toml"), NARROW_CONSTANT_E).unwrap();
    for args in [
        &[
            "export",
            "lammps",
            "--scene",
            "narrow.toml",
            "--out",
            "deck",
        ][..],
        &["simulate", "--scene", "narrow.toml", "--out", "native"][..],
    ] {
        let out = kinkseg(&dir, args);
        assert!(out.status.success(), "{}", text(&out));
    }
    run_lammps(&dir.join("deck"), 2);
    let out = kinkseg(&dir, &["import", "lammps", "deck", "--out", "imported"]);
    assert!(out.status.success(), "{}", text(&out));
    let mut s = Vec::new();
    for d in ["imported", "native"] {
        let out = kinkseg(&dir, &["analyze", d, "--skip", "2"]);
        assert!(out.status.success(), "{}", text(&out));
        s.push(summary(&dir.join(d)));
    }
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    for (name, v) in ["LAMMPS", "kinkseg"].iter().zip(&s) {
        eprintln!(
            "{name}: zone {:.3} ± {:.3} mm, drift {:.3} mm, down-flow {:.2} mm/s, contrast {:.1}",
            1e3 * f(v, "zone_width_m"),
            1e3 * f(v, "zone_width_err_m"),
            1e3 * f(v, "kink_drift_m"),
            1e3 * f(v, "downflow_at_kink_m_s"),
            f(v, "zone_contrast")
        );
    }
    // The kink survives in LAMMPS: seen at the first and last strobes used.
    assert!(f(&s[0], "kink_drift_m").is_finite(), "LAMMPS lost the kink");
    let (w0, w1) = (f(&s[0], "zone_width_m"), f(&s[1], "zone_width_m"));
    let se = f(&s[0], "zone_width_err_m").hypot(f(&s[1], "zone_width_err_m"));
    assert!(
        (w0 - w1).abs() <= 2.0 * se,
        "zone width {w0} vs {w1} m, 2 combined SE = {}",
        2.0 * se
    );
    assert!(
        f(&s[0], "downflow_at_kink_m_s") < 0.0,
        "grains flow down at the kink in LAMMPS too"
    );
    // The drift and the down-flow within 2 combined standard errors (4 time blocks each).
    for (key, err) in [
        ("kink_drift_m", "kink_drift_err_m"),
        ("downflow_at_kink_m_s", "downflow_at_kink_err_m_s"),
    ] {
        let (a, b) = (f(&s[0], key), f(&s[1], key));
        let se = f(&s[0], err).hypot(f(&s[1], err));
        assert!(
            (a - b).abs() <= 2.0 * se,
            "{key}: {a} vs {b}, 2 combined SE = {}",
            2.0 * se
        );
    }
}
