//! Unit tests of the flow analysis and the zone rule, on constructed profiles and fields.

use super::*;

/// A constructed profile: far field 1 everywhere, a plateau of 5 over bins 20..=29 (10 bins
/// of 0.1 mm) around the kink at 2.5 mm: the 10 % threshold is 1.4, crossed 0.1 of a bin
/// outside bin 19's centre and 0.9 of a bin outside bin 29's (linear interpolation between
/// centres), so the width is 10.8 bins; the quiet window is bins 50–87 (beyond Lx/4 of the
/// kink, 12 σ from the wall); the old rule counts whole bins (10).
#[test]
fn zone_width_of_a_constructed_profile() {
    let dx = 1e-4;
    let mut prof = vec![1.0; 100];
    for v in &mut prof[20..30] {
        *v = 5.0;
    }
    let z = zone_width(&prof, dx, 2.5e-3, 1e-4).unwrap();
    assert!((z.width_m - 1.08e-3).abs() < 1e-12, "{}", z.width_m);
    assert_eq!((z.far_field, z.peak, z.far_bins), (1.0, 5.0, 38));
    assert_eq!(z.far_sd, 0.0);
    assert!((z.threshold() - 1.4).abs() < 1e-12);
    let old = grain_energy_width(&prof, dx, 2.5e-3, 1e-4);
    assert!((old - 1e-3).abs() < 1e-12, "{old}");
    // A flat profile has no zone.
    assert!(zone_width(&[1.0; 100], dx, 2.5e-3, 1e-4).is_none());
}

/// Interpolated ends on a Gaussian profile F + P exp(−x²/2s²): the width at fraction f is
/// 2s √(2 ln(1/f)) exactly; on bins of s/5 the linear interpolation between bin centres is
/// within 1 % of it at 5, 10 and 20 % (its error is second order in the bin over s).
#[test]
fn interpolated_widths_of_a_gaussian_profile_match_the_analytic_widths() {
    let (sigma, s, dx) = (1e-4, 5e-4, 1e-4);
    let n = 300;
    let xk = 150.0 * dx;
    let prof: Vec<f64> = (0..n)
        .map(|i| {
            let x = (i as f64 + 0.5) * dx - xk;
            0.3 + 10.0 * (-x * x / (2.0 * s * s)).exp()
        })
        .collect();
    let z = zone_width(&prof, dx, xk, sigma).unwrap();
    assert!((z.far_field - 0.3).abs() < 1e-9, "{}", z.far_field);
    // Bins 12–74 and 225–287: beyond 75 bins of the kink, 12 σ from each wall.
    assert_eq!(z.far_bins, 2 * 63);
    for (k, f) in THRESHOLDS.iter().enumerate() {
        // The peak bin sits half a bin off the Gaussian's top: P is 10 × exp(−0.5²/50).
        let p = 10.0 * (-(0.5f64 * dx).powi(2) / (2.0 * s * s)).exp();
        let level = f * p / 10.0;
        let exact = 2.0 * s * (2.0 * (1.0 / level).ln()).sqrt();
        let rel = (z.widths_m[k] - exact).abs() / exact;
        assert!(rel < 0.01, "f = {f}: {} vs {exact} ({rel})", z.widths_m[k]);
    }
    assert_eq!(z.width_m, z.widths_m[1]);
}

/// Strobes of grains whose mean velocity is a Gaussian roll field around the kink,
/// |ū| = U exp(−ξ²/4s²), plus zero-mean noise of 0.6 U rms on every grain and component:
/// the true profile is U² exp(−ξ²/2s²) times the layer's φh, so the zone at 10 % is
/// 2s √(2 ln 10) = 21.5 σ for s = 5 σ. `kink_speed` moves the kink (and the field with it)
/// by that many σ per strobe. The noise makes every grain's own |u|² 0.36 × 3 U² larger than
/// |ū|² everywhere: the old rule's baseline.
fn roll_strobes(kink_speed: f64) -> (Vec<Strobe>, Vec<f64>, FlowParams) {
    let (sigma, period) = (1e-4, 1e-4);
    let (nx, ny, nz) = (200usize, 4usize, 3usize);
    let (lx, ly) = (nx as f64 * sigma, ny as f64 * sigma);
    let (u0, s) = (0.01, 5.0 * sigma);
    let dt = 2.0 * period;
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut noise = || {
        // Sum of 4 uniforms: near-Gaussian, zero mean, variance 4/12.
        let mut t = 0.0;
        for _ in 0..4 {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            t += (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
        }
        t * 3f64.sqrt()
    };
    let strobes_n = 31;
    let kinks: Vec<f64> = (0..strobes_n)
        .map(|k| 0.5 * lx + (k as f64 - 15.0) * kink_speed * sigma)
        .collect();
    let mut base = vec![];
    for ix in 0..nx {
        for iy in 0..ny {
            for iz in 0..nz {
                base.push([
                    (ix as f64 + 0.5) * sigma,
                    (iy as f64 + 0.5) * sigma,
                    (iz as f64 + 0.5) * sigma,
                ]);
            }
        }
    }
    // Each strobe's positions: the last strobe's plus (ū + noise) dt, ū along x (any
    // direction gives the same |ū|). With dt = 2T = 2e-4 s a grain moves at most 0.6 σ
    // over the run, so it stays near its lattice site.
    let mut strobes = vec![];
    let mut pos = base;
    for (k, &xk) in kinks.iter().enumerate() {
        if k > 0 {
            let xk_mid = 0.5 * (xk + kinks[k - 1]);
            for p in pos.iter_mut() {
                let xi = p[0] - xk_mid;
                let mean = [u0 * (-xi * xi / (4.0 * s * s)).exp(), 0.0, 0.0];
                for c in 0..3 {
                    p[c] += (mean[c] + 0.6 * u0 * noise()) * dt;
                }
            }
        }
        strobes.push(Strobe {
            t_s: k as f64 * dt,
            x_m: pos.iter().map(|p| p[0]).collect(),
            y_m: pos.iter().map(|p| p[1]).collect(),
            z_m: pos.iter().map(|p| p[2]).collect(),
            radius_m: vec![0.5 * sigma; pos.len()],
            species: vec![0; pos.len()],
        });
    }
    let params = FlowParams {
        lx_m: lx,
        ly_m: ly,
        sigma_m: sigma,
        layer_depth_m: nz as f64 * sigma,
        period_s: period,
        lag: 1,
        skip: 0,
        kink_x_fallback_m: 0.5 * lx,
        v_max_m_s: 0.1,
        until_s: None,
    };
    (strobes, kinks, params)
}

/// The mean-field rule on the roll field: the zone comes out 21.5 σ within one bin (measured
/// 21.6 σ; the noise on 30 pairs of 2,400 grains is the tolerance's reason), the far
/// field within 2 % of the peak above zero (the noise averaged out and its bias removed),
/// the contrast high and the point resolved; the old rule's grain-energy baseline carries
/// the noise (over half of its peak).
#[test]
fn the_mean_field_rule_recovers_a_constructed_roll_zone() {
    let (strobes, kinks, params) = roll_strobes(0.0);
    let f = analyse(&strobes, &kinks, &params, "t").unwrap();
    let exact = 2.0 * 5.0 * (2.0 * 10f64.ln()).sqrt();
    let w = f.summary.zone_width_sigma;
    assert!((w - exact).abs() < 1.0, "{w} σ vs {exact} σ");
    assert!(
        f.summary.zone_width_err_m < 1.0e-4,
        "{}",
        f.summary.zone_width_err_m
    );
    assert!(f.zone.far_field.abs() < 0.02 * f.zone.peak, "{:?}", f.zone);
    assert!(
        f.summary.zone_resolved,
        "{}",
        f.summary.zone_unresolved_reason
    );
    assert!(f.summary.zone_contrast > 5.0);
    let old = f.field.grain_energy_profile(f.pairs);
    let (edge, mid) = (old[20], old.iter().copied().fold(0.0, f64::max));
    assert!(edge > 0.5 * mid, "old rule: far {edge}, peak {mid}");
    // The widths at 5 % and 20 % bracket the rule's.
    let s = &f.summary;
    assert!(s.zone_width_5pct_m > s.zone_width_m && s.zone_width_m > s.zone_width_20pct_m);
}

/// The same field carried by a kink moving 0.5 σ a strobe (15 σ over the run): in
/// kink-centred coordinates the zone stays 21.5 σ within one bin (measured 20.8 σ; in lab x,
/// without the kink's positions, it is smeared over the 15 σ the kink travelled); the drift
/// (15 σ, 0.7 zones) marks it unresolved, with the reason.
#[test]
fn a_moving_kink_keeps_its_zone_width_and_is_marked_for_its_drift() {
    let (strobes, kinks, params) = roll_strobes(0.5);
    let f = analyse(&strobes, &kinks, &params, "t").unwrap();
    let exact = 2.0 * 5.0 * (2.0 * 10f64.ln()).sqrt();
    let w = f.summary.zone_width_sigma;
    assert!((w - exact).abs() < 1.0, "{w} σ vs {exact} σ");
    // Without the kink's positions (lab x) the same strobes give a smeared zone.
    let lab = analyse(&strobes, &vec![f64::NAN; kinks.len()], &params, "t").unwrap();
    let wl = lab.summary.zone_width_sigma;
    assert!(wl > exact + 4.0, "lab x: {wl} σ");
    assert!(!f.summary.zone_resolved);
    assert!(
        f.summary.zone_unresolved_reason.contains("drifted"),
        "{}",
        f.summary.zone_unresolved_reason
    );
}

/// The flow's window (`analyze --flow-until`): the moving kink of the test above read over
/// its first 8 strobes only (7 pairs, t ≤ 7 × 2T) drifts 3.5 σ, 0.16 zone widths, so the
/// same field is resolved there, with the same width within one bin, and the summary says
/// which pairs it read; a window that ends before the first pair is refused with its times.
#[test]
fn the_flow_window_reads_only_the_pairs_that_end_in_it() {
    let (strobes, kinks, mut params) = roll_strobes(0.5);
    let until = strobes[7].t_s + 1e-9;
    params.until_s = Some(until);
    let f = analyse(&strobes, &kinks, &params, "t").unwrap();
    let s = &f.summary;
    assert_eq!(s.pairs_used, 7);
    assert_eq!(s.flow_until_s, until);
    assert!(
        (s.kink_x_end_m - kinks[7]).abs() < 1e-12,
        "{}",
        s.kink_x_end_m
    );
    assert!(
        (s.kink_drift_zone_widths - 0.16).abs() < 0.02,
        "{}",
        s.kink_drift_zone_widths
    );
    let exact = 2.0 * 5.0 * (2.0 * 10f64.ln()).sqrt();
    assert!(
        (s.zone_width_sigma - exact).abs() < 1.0,
        "{} σ",
        s.zone_width_sigma
    );
    assert!(s.zone_resolved, "{}", s.zone_unresolved_reason);
    params.until_s = Some(0.5 * strobes[1].t_s);
    let e = analyse(&strobes, &kinks, &params, "t").unwrap_err();
    assert!(matches!(e, FlowError::EmptyWindow { .. }), "{e}");
    assert!(e.to_string().contains("--flow-until"), "{e}");
}

/// The resolution rule: each failure named, several joined.
#[test]
fn resolution_names_each_reason() {
    let z = Zone {
        width_m: 1e-3,
        widths_m: [1.2e-3, 1e-3, 0.8e-3],
        far_field: 1.0,
        far_sd: 1.0,
        far_bins: 10,
        peak: 4.0,
    };
    let (ok, why) = resolution(&z, 1e-4);
    assert!(!ok && why.starts_with("contrast 3.00 < 5"), "{why}");
    let z = Zone { peak: 11.0, ..z };
    assert_eq!(resolution(&z, 2e-4), (true, String::new()));
    let (ok, why) = resolution(&Zone { far_bins: 1, ..z }, 5e-4);
    assert!(
        !ok && why.contains("no quiet far field") && why.contains("drifted 0.50"),
        "{why}"
    );
    let (ok, why) = resolution(&z, f64::NAN);
    assert!(!ok && why.contains("drift is unknown"), "{why}");
}

/// A grain at z = 1e80 m would ask for 10⁸⁴ grid rows: refused with the value named, not
/// allocated (it was a `capacity overflow` panic).
#[test]
fn refuses_a_grid_too_tall_to_allocate() {
    let s = Strobe {
        t_s: 0.0,
        x_m: vec![1e-3, 1.02e-3], // one column: the high grain is 1e80 m above its bottom
        y_m: vec![0.0; 2],
        z_m: vec![0.0, 1e80],
        radius_m: vec![1e-4; 2],
        species: vec![0; 2],
    };
    let p = FlowParams {
        lx_m: 4e-3,
        ly_m: 1e-3,
        sigma_m: 1e-4,
        layer_depth_m: 5e-4,
        period_s: 0.01,
        lag: 1,
        skip: 0,
        kink_x_fallback_m: 2e-3,
        v_max_m_s: 0.1,
        until_s: None,
    };
    let e = analyse(&[s.clone(), s.clone(), s], &[f64::NAN; 3], &p, "t").unwrap_err();
    assert!(
        matches!(
            e,
            FlowError::Geometry {
                name: "layer height",
                ..
            }
        ),
        "{e}"
    );
}

/// A grain that moves 1e160 m between two strobes has |u|² = inf (the profile plot then
/// spun in plotters): refused, naming the strobe and the grain, before anything is made.
#[test]
fn refuses_a_velocity_that_is_not_finite() {
    let s = |y: f64, t: f64| Strobe {
        t_s: t,
        x_m: vec![1e-3, 3e-3],
        y_m: vec![0.0, y],
        z_m: vec![1e-4; 2],
        radius_m: vec![5e-5; 2],
        species: vec![0; 2],
    };
    let p = FlowParams {
        lx_m: 4e-3,
        ly_m: 1e-3,
        sigma_m: 1e-4,
        layer_depth_m: 5e-4,
        period_s: 0.01,
        lag: 1,
        skip: 0,
        kink_x_fallback_m: 2e-3,
        v_max_m_s: 0.1,
        until_s: None,
    };
    let e = analyse(
        &[s(0.0, 0.0), s(1e160, 0.02), s(0.0, 0.04)],
        &[f64::NAN; 3],
        &p,
        "t",
    )
    .unwrap_err();
    assert!(matches!(e, FlowError::Velocity { grain: 1, .. }), "{e}");
}

#[test]
fn block_errors_are_the_spread_over_root_n() {
    // SD of 1, 2, 3, 4 is √(5/3) = 1.29099; over √4: 0.645497. Fewer than two values: NaN.
    assert!((super::standard_error(&[1.0, 2.0, 3.0, 4.0]) - 0.645_497).abs() < 1e-6);
    assert!(super::standard_error(&[1.0]).is_nan());
}
