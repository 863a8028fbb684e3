//! Checks on the vibrated plate (docs/engine.md, "Validation"), all with sub_ratio = 0 and f = 70 Hz, σ = 165 µm:
//! a grain at rest lifts off at the drive phase arcsin(1/Γ) (never at Γ < 1); a completely
//! inelastic ball (e = 0.001) flies 1 T at Γ = √(1+π²), 1.734 T once per 2T at Γ = 5, and
//! period-doubles near Γ = √(4+π²) = 3.724, compared with an exact solver of the hard ball
//! ([`inelastic_ball_flights`]); a thin layer's centre of mass is periodic with T at Γ = 3 and
//! with 2T at Γ = 5. Reduced units inside; the drive is SI through [`Scales`].

use std::f64::consts::PI;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::{Lab, Row, on_threads, rms_pairs};
use crate::dem::{DemError, ForceScheme, Material, PairCoeffs, Plate, Restitution, World};
use crate::drive::{DphiProgram, PlateDrive, Strength};
use crate::scene::layer::{BENCH_MATERIAL, LayerScene};
use crate::units::Scales;

const F_HZ: f64 = 70.0;

fn scales() -> Scales {
    Scales::from_grain(165e-6, 8300.0)
}

fn driven_plate(gamma: f64) -> Result<Plate, DemError> {
    Ok(Plate::Driven {
        drive: PlateDrive::new(
            F_HZ,
            Strength::AMaxG(gamma),
            0.0,
            DphiProgram::Const { phi_rad: 0.0 },
        )?,
        scales: scales(),
    })
}

/// Drive period T (τ).
fn period() -> f64 {
    scales().time_to_red(1.0 / F_HZ)
}

/// One unit grain resting on the plate at t = 0 (equilibrium overlap, plate's velocity).
fn ball(gamma: f64, material: Material) -> Result<World, DemError> {
    let plate = driven_plate(gamma)?;
    let (z0, v0) = plate.at(0.0).expect("a plate");
    let lab = Lab {
        gravity: 1.0,
        plate,
        ..Lab::free(material)
    };
    let k = PairCoeffs::new(&material, 1.0).k_n;
    lab.world(&[(
        Vector3::new(5.0, 5.0, z0 + 0.5 - 1.0 / k),
        Vector3::new(0.0, 0.0, v0),
    )])
}

/// Gap between the grain and the plate (σ).
fn gap(w: &World) -> f64 {
    w.particles().pos[0].z - 0.5 - w.plate_now.expect("a plate").0
}

/// Flights (lift-off, landing) in τ over `cycles` periods; flights shorter than 0.02 T
/// (rebounds of the e = 0.001 landing) are dropped.
fn flights(mut w: World, cycles: f64) -> Result<Vec<(f64, f64)>, DemError> {
    let t_end = cycles * period();
    let dt = w.config.dt;
    let mut g_prev = gap(&w);
    let mut off: Option<f64> = None;
    let mut out = Vec::new();
    while w.time < t_end {
        w.step()?;
        let g = gap(&w);
        if g_prev <= 0.0 && g > 0.0 {
            off = Some(w.time - dt * g / (g - g_prev));
        } else if g_prev > 0.0 && g <= 0.0 {
            if let Some(t0) = off.take() {
                let t1 = w.time - dt * (-g) / (g_prev - g);
                if t1 - t0 > 0.02 * period() {
                    out.push((t0, t1));
                }
            }
        }
        g_prev = g;
    }
    Ok(out)
}

/// The drive frequency of the plate checks (Hz); σ = 165 µm, 8,300 kg/m³.
pub const DRIVE_FREQUENCY_HZ: f64 = F_HZ;

/// One drive period T of the plate checks (τ).
pub fn drive_period() -> f64 {
    period()
}

/// One unit grain of `material` resting on the plate driven at Γ = `gamma` (sub_ratio = 0,
/// f = [`DRIVE_FREQUENCY_HZ`]), started co-moving at its equilibrium overlap, run `cycles`
/// periods: its flights as (lift-off, landing) times (τ), interpolated between steps; flights
/// under 0.02 T (rebounds) are dropped. The harness behind [`ball_on_plate`].
pub fn ball_flights(
    gamma: f64,
    material: Material,
    cycles: f64,
) -> Result<Vec<(f64, f64)>, DemError> {
    on_threads(1, || ball(gamma, material).and_then(|w| flights(w, cycles)))
}

/// The orbit of a completely inelastic hard ball on a plate z = A sin ωt at Γ = Aω²/g: it
/// sticks until the plate's acceleration falls below −g, flies a parabola, lands with the
/// plate's velocity. Returns `count` flights after `skip` transients as (lift-off, landing)
/// phases ωt (rad).
pub fn inelastic_ball_orbit(gamma: f64, skip: usize, count: usize) -> Vec<(f64, f64)> {
    // Units: time 1/ω, length g/ω²; plate z = Γ sin φ, ball z'' = −1.
    let off = (1.0 / gamma).asin();
    let mut phi = off;
    let mut out = Vec::new();
    let step = 2.0 * PI / 20_000.0;
    for k in 0..skip + count {
        let (z0, v0) = (gamma * phi.sin(), gamma * phi.cos());
        let h = |s: f64| z0 + v0 * (s - phi) - 0.5 * (s - phi).powi(2) - gamma * s.sin();
        let mut a = phi + step;
        while h(a + step) > 0.0 {
            a += step;
        }
        let mut b = a + step;
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if h(m) > 0.0 { a = m } else { b = m }
        }
        let land = 0.5 * (a + b);
        if k >= skip {
            out.push((phi, land));
        }
        phi = if gamma * land.sin() > 1.0 {
            land // the plate falls away faster than g: off again at once
        } else {
            off + 2.0 * PI * ((land - off) / (2.0 * PI)).ceil()
        };
    }
    out
}

/// Flight times (in T) of the completely inelastic hard ball ([`inelastic_ball_orbit`]):
/// `count` flights after `skip` transients.
pub fn inelastic_ball_flights(gamma: f64, skip: usize, count: usize) -> Vec<f64> {
    inelastic_ball_orbit(gamma, skip, count)
        .iter()
        .map(|(lift, land)| (land - lift) / (2.0 * PI))
        .collect()
}

/// Landing speeds relative to the plate, in units of g/ω, of the completely inelastic hard
/// ball ([`inelastic_ball_orbit`]): `count` landings after `skip` transients.
pub fn inelastic_ball_impacts(gamma: f64, skip: usize, count: usize) -> Vec<f64> {
    inelastic_ball_orbit(gamma, skip, count)
        .iter()
        .map(|(lift, land)| (gamma * lift.cos() - (land - lift) - gamma * land.cos()).abs())
        .collect()
}

/// Distinct values of `xs` (relative spacing > 1 %).
#[cfg(test)]
fn distinct(xs: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = xs.to_vec();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| (*a - *b).abs() < 0.01 * b.abs());
    v
}

/// Lift-off phase and the completely inelastic ball.
pub fn ball_on_plate(quick: bool) -> Vec<Row> {
    on_threads(1, || ball_rows(quick))
}

fn ball_rows(quick: bool) -> Vec<Row> {
    let mut rows = Vec::new();
    let m07 = Material {
        restitution: Restitution::Constant(0.7),
        ..Material::PAPER
    };
    let gammas: &[f64] = if quick { &[2.0] } else { &[1.5, 2.0, 4.0] };
    for &g in gammas {
        let name = format!("lift-off phase Γ={g} (rad)");
        match ball(g, m07).and_then(|w| flights(w, 3.0)) {
            Ok(f) if !f.is_empty() => {
                let phase = (2.0 * PI * f[0].0 / period()) % (2.0 * PI);
                rows.push(Row::absolute(name, (1.0 / g).asin(), phase, 0.01, ""));
            }
            Ok(_) => rows.push(Row::text(&name, "a lift-off", "none".into(), "-", false)),
            Err(e) => rows.push(Row::error(&name, &e)),
        }
    }
    if !quick {
        let name = "no lift-off at Γ=0.8 (3 T)";
        match ball(0.8, m07).and_then(|w| flights(w, 3.0)) {
            Ok(f) => rows.push(Row::text(
                name,
                "never",
                if f.is_empty() {
                    "never".into()
                } else {
                    format!("{} flights", f.len())
                },
                "exact",
                f.is_empty(),
            )),
            Err(e) => rows.push(Row::error(name, &e)),
        }
    }
    let inelastic = Material {
        restitution: Restitution::Constant(0.001),
        ..Material::PAPER
    };
    // (Γ, cycles): near the period doubling the map's multiplier nears −1 and transients are
    // slow, hence long runs there.
    let mut cases = vec![(5.0, 12.0)];
    if !quick {
        cases.extend([((1.0 + PI * PI).sqrt(), 12.0), (3.6, 80.0), (3.85, 80.0)]);
    }
    for (g, cycles) in cases {
        let name = format!("inelastic ball Γ={g:.3}");
        let fl = match ball(g, inelastic).and_then(|w| flights(w, cycles)) {
            Ok(f) if f.len() >= 12 || (f.len() >= 4 && cycles < 20.0) => f,
            Ok(f) => {
                rows.push(Row::text(
                    &name,
                    "flights",
                    format!("{} flights", f.len()),
                    "-",
                    false,
                ));
                continue;
            }
            Err(e) => {
                rows.push(Row::error(&name, &e));
                continue;
            }
        };
        // The last flights (the transient dropped), in T, against the hard ball's.
        let keep = if cycles < 20.0 { 4 } else { 8 };
        let t: Vec<f64> = fl[fl.len() - keep..]
            .iter()
            .map(|(a, b)| (b - a) / period())
            .collect();
        let reference = inelastic_ball_flights(g, 400, keep);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        rows.push(Row::relative(
            format!("{name}: mean flight (T)"),
            mean(&reference),
            mean(&t),
            0.01,
        ));
        if !quick {
            // Period doubling: the mean |f_{k+1} − f_k| is 0 on a period-1 orbit, the
            // difference of the two flights on a period-2 orbit.
            let alt = |v: &[f64]| {
                mean(
                    &v.windows(2)
                        .map(|w| (w[1] - w[0]).abs())
                        .collect::<Vec<_>>(),
                )
            };
            rows.push(Row::absolute(
                format!("{name}: flight alternation |Δf| (T)"),
                alt(&reference),
                alt(&t),
                0.02,
                "",
            ));
        }
    }
    rows
}

/// The thin layer's COM heights sampled every 10 steps over `cycles` T: (t, z) in τ, σ;
/// `seed` places the grains before settling.
fn layer_com(gamma: f64, cycles: f64, seed: u64) -> Result<Vec<(f64, f64)>, DemError> {
    let scene = LayerScene {
        name: "validate-layer",
        lx: 8.0,
        ly: 4.0,
        depth: 4.0,
        frequency_hz: F_HZ,
        a_max_g: gamma,
        sub_ratio: 0.0,
        sigma_m: 165e-6,
        density_kg_m3: 8300.0,
        material: BENCH_MATERIAL,
        dt: 1e-4,
        seed,
    };
    let mut w = scene.driven_world(scene.settle()?, ForceScheme::HalfList)?;
    let t_end = cycles * period();
    let mut out = Vec::new();
    while w.time < t_end {
        w.run_steps(10)?;
        out.push((w.time, w.particles().com_z()));
    }
    Ok(out)
}

/// rms of z(t + lag) − z(t) over reference times t in [t0, t1], relative to the standard
/// deviation of z over the same times.
fn lag_mismatch(s: &[(f64, f64)], lag: f64, t0: f64, t1: f64) -> f64 {
    let interp = |t: f64| -> f64 {
        let k = s.partition_point(|p| p.0 < t).clamp(1, s.len() - 1);
        let (a, b) = (s[k - 1], s[k]);
        a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
    };
    let pts: Vec<(f64, f64)> = s
        .iter()
        .filter(|p| p.0 >= t0 && p.0 <= t1)
        .map(|p| (p.1, interp(p.0 + lag)))
        .collect();
    let n = pts.len() as f64;
    let mean = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let var = pts.iter().map(|p| (p.0 - mean).powi(2)).sum::<f64>() / n;
    let d2 = pts.iter().map(|p| (p.1 - p.0).powi(2)).sum::<f64>() / n;
    (d2 / var).sqrt()
}

/// Seeds of the thin layers: one layer of 128 grains is too few for a single run's D to settle
/// (at Γ = 3, D(T)/D(2T) ranged 0.6–2.4 over seeds 1–8, its mean 1.4; at Γ = 5, D(2T)
/// 0.05–0.31), so the check pools four.
const LAYER_SEEDS: [u64; 4] = [3, 4, 5, 6];

/// The thin layer (128 grains, 8 σ × 4 σ, depth 4, bench material; four seeds): after 18 T,
/// the centre of mass over 6 T compared with itself one and two periods later: D(lag) = rms of
/// COM(t + lag) − COM(t) over the COM's standard deviation, pooled over the seeds (rms). The
/// grains' noise sets a floor that is the same for both lags, so the test is their ratio:
/// Γ = 3, T-periodic: D(T)/D(2T) < 2; Γ = 5, 2T-periodic (the f/2 state): D(T)/D(2T) > 5 and
/// D(2T) < 0.2. Full set only; the layers run side by side.
pub fn thin_layer(quick: bool) -> Vec<Row> {
    if quick {
        return Vec::new();
    }
    let t = period();
    let mut rows = Vec::new();
    for g in [3.0, 5.0] {
        let name = format!("thin layer Γ={g}, {} seeds", LAYER_SEEDS.len());
        let runs: Result<Vec<(f64, f64)>, DemError> = LAYER_SEEDS
            .into_par_iter()
            .map(|seed| {
                let s = layer_com(g, 26.0, seed)?;
                let t_last = s.last().map_or(0.0, |p| p.0);
                let (t0, t1) = (t_last - 8.0 * t, t_last - 2.0 * t);
                Ok((
                    lag_mismatch(&s, t, t0, t1),
                    lag_mismatch(&s, 2.0 * t, t0, t1),
                ))
            })
            .collect();
        let d = match runs {
            Ok(d) => d,
            Err(e) => {
                rows.push(Row::error(&name, &e));
                continue;
            }
        };
        let (d1, d2) = rms_pairs(&d);
        let r = d1 / d2;
        let what = format!("{name}: D(T)/D(2T) (D(T)={d1:.3}, D(2T)={d2:.3})");
        if g < 4.0 {
            rows.push(Row::text(
                &what,
                "periodic with T: ≈ 1",
                format!("{r:.2}"),
                "< 2",
                r < 2.0,
            ));
        } else {
            rows.push(Row::text(
                &what,
                "periodic with 2T only: ≫ 1",
                format!("{r:.2}"),
                "> 5",
                r > 5.0,
            ));
            rows.push(Row::text(
                &format!("{name}: D(2T)"),
                "periodic with 2T: ≈ noise",
                format!("{d2:.3}"),
                "< 0.2",
                d2 < 0.2,
            ));
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::super::Verdict;
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn reference_ball_matches_design_numbers() {
        // Γ = √(1+π²): one flight of exactly T; Γ = 5: 1.734 T.
        let f = inelastic_ball_flights((1.0 + PI * PI).sqrt(), 50, 4);
        assert_relative_eq!(f[3], 1.0, max_relative = 1e-4);
        let f = inelastic_ball_flights(5.0, 50, 4);
        assert_relative_eq!(f[3], 1.734, max_relative = 5e-4);
        assert_eq!(distinct(&f).len(), 1);
        // Period doubling near √(4+π²) = 3.724: one flight time below, two above.
        assert_eq!(distinct(&inelastic_ball_flights(3.65, 300, 8)).len(), 1);
        assert_eq!(distinct(&inelastic_ball_flights(3.80, 300, 8)).len(), 2);
    }

    #[test]
    fn ball_quick() {
        for r in ball_on_plate(true) {
            assert_eq!(r.verdict, Verdict::Pass, "{r:?}");
        }
    }

    /// `cargo test -p kinkseg-sim -- --ignored plate_full` (a few minutes).
    #[test]
    #[ignore]
    fn plate_full() {
        for r in ball_on_plate(false).into_iter().chain(thin_layer(false)) {
            assert_eq!(r.verdict, Verdict::Pass, "{r:?}");
        }
    }
}
