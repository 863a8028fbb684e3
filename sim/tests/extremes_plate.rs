//! The extremes of the drive on the DEM engine (issue 8, "The extremes"): a_max = 0.8 g (below
//! 1 g nothing leaves the plate), 1.5 g (lift-off at the drive phase arcsin(1/Γ)) and 10 g
//! (beyond the layer's f/4 threshold: the completely inelastic ball's period-doubled flights,
//! and a layer that stays within the guards). sub_ratio = 0, f = 70 Hz, σ = 165 µm; reduced
//! units (σ, m, τ) inside. Each case against an analytic value or an exact solver of the hard
//! ball ([`inelastic_ball_flights`]), with the tolerance argued where it is set.

use std::f64::consts::PI;

use kinkseg_sim::dem::{ForceScheme, Material, Restitution, World};
use kinkseg_sim::scene::layer::{BENCH_MATERIAL, LayerScene};
use kinkseg_sim::validate::plate::{
    DRIVE_FREQUENCY_HZ, ball_flights, drive_period, inelastic_ball_flights,
};

fn constant(e: f64) -> Material {
    Material {
        restitution: Restitution::Constant(e),
        ..Material::PAPER
    }
}

/// A thin layer (8 σ × 4 σ, depth 2: 64 grains, the benchmark material e = 0.7, μ = 0.5),
/// settled and started co-moving with the plate at Γ = `gamma`, on one thread.
fn thin_layer(gamma: f64) -> World {
    let scene = LayerScene {
        name: "extremes-layer",
        lx: 8.0,
        ly: 4.0,
        depth: 2.0,
        frequency_hz: DRIVE_FREQUENCY_HZ,
        a_max_g: gamma,
        sub_ratio: 0.0,
        sigma_m: 165e-6,
        density_kg_m3: 8300.0,
        material: BENCH_MATERIAL,
        dt: 1e-4,
        seed: 5,
    };
    let settled = scene.settle().unwrap();
    scene.driven_world(settled, ForceScheme::HalfList).unwrap()
}

/// Whether any grain touches the plate (bit 0 of its wall flags).
fn on_plate(w: &World) -> bool {
    w.wall_active.iter().any(|&b| b & 1 != 0)
}

/// Drive phase of the fundamental at time `t` (τ), in [0, 2π).
fn phase(t: f64) -> f64 {
    (2.0 * PI * t / drive_period()).rem_euclid(2.0 * PI)
}

/// Γ = 0.8: the plate never pulls away faster than g, so nothing flies. One grain: no flight
/// over 3 T (the exact answer). The thin layer over 3 T: some grain touches the plate at every
/// sample (every 10 steps), and the centre of mass moves with the plate: after the first T
/// (the start's transient: the settled packing's soft-contact overlaps spring out under the
/// stiff material) |v_com − v_p| stays below 0.1 V_max, V_max = Γ g/ω the plate's peak speed.
/// What remains is the packing's slow compaction (≈ 0.01 σ per T) and its rattling on stiff
/// contacts: measured 0.043 V_max, where the same layer at Γ = 1.5, flying, reaches 0.89.
#[test]
fn a_max_0_8g_nothing_leaves_the_plate() {
    let f = ball_flights(0.8, constant(0.7), 3.0).unwrap();
    assert!(f.is_empty(), "flights at Γ = 0.8: {f:?}");
    let mut w = thin_layer(0.8);
    let v_max = 0.8 * drive_period() / (2.0 * PI);
    let mut worst = 0.0f64;
    while w.time < 3.0 * drive_period() {
        w.run_steps(10).unwrap();
        assert!(on_plate(&w), "the layer left the plate at t = {} τ", w.time);
        let p = w.particles();
        let mass: f64 = p.mass.iter().sum();
        let v_com = (0..p.len()).map(|i| p.mass[i] * p.vel[i].z).sum::<f64>() / mass;
        if w.time > drive_period() {
            worst = worst.max((v_com - w.plate_now.unwrap().1).abs() / v_max);
        }
    }
    eprintln!("Γ=0.8 layer: |v_com − v_p| ≤ {worst:.4} V_max after the first T");
    assert!(worst < 0.1, "|v_com − v_p| reached {worst:.3} V_max");
}

/// Γ = 1.5: a grain resting on the plate leaves it when the plate's acceleration −Γ g sin φ
/// passes −g, at φ = arcsin(1/Γ) = 0.7297 rad. The soft contact lets go about one contact
/// time later (the spring unloads over ~t_c/π ≈ 0.003 rad of phase), hence 0.01 rad. The thin
/// layer, stiff on the drive's time scale, leaves (its last plate contact ends) at the same
/// phase within 0.05 rad: its load reaches the bottom through 2 layers of contacts, a few
/// t_c (0.009 rad each) of delay.
#[test]
fn a_max_1_5g_lifts_off_at_arcsin_one_over_gamma() {
    let expected = (1.0f64 / 1.5).asin();
    let f = ball_flights(1.5, constant(0.7), 2.0).unwrap();
    assert!(!f.is_empty(), "no flight at Γ = 1.5");
    let got = phase(f[0].0);
    eprintln!("Γ=1.5 grain lift-off {got:.4} rad vs arcsin(1/Γ) = {expected:.4}");
    assert!(
        (got - expected).abs() < 0.01,
        "grain lift-off at {got} rad vs {expected}"
    );
    let mut w = thin_layer(1.5);
    let mut off = None;
    while w.time < drive_period() && off.is_none() {
        w.step().unwrap();
        if !on_plate(&w) {
            off = Some(phase(w.time));
        }
    }
    let got = off.expect("the layer never left the plate in the first T");
    eprintln!("Γ=1.5 layer lift-off {got:.4} rad vs arcsin(1/Γ) = {expected:.4}");
    assert!(
        (got - expected).abs() < 0.05,
        "layer lift-off at {got} rad vs {expected}"
    );
}

/// Γ = 10, past the layer's f/4 threshold (Γ ≈ 7.5 for the completely inelastic ball, whose
/// flights then exceed 2T). The physics checked: a DEM grain with e = 0.001 is the completely
/// inelastic ball; the exact hard-ball solver gives, at Γ = 10, flights alternating between
/// 3.086 T and 2.784 T. The DEM's last 4 flights: mean within 1 % (as `kinkseg validate` at
/// Γ = 5) and the alternation |Δf| within 0.02 T. Landing at up to ~15 √(gσ), the overlap
/// stays below the 5 % σ guard (v t_c/π ≈ 0.02 σ).
#[test]
fn a_max_10g_inelastic_ball_period_doubles_as_the_hard_ball() {
    let fl = ball_flights(10.0, constant(0.001), 30.0).unwrap();
    assert!(fl.len() >= 8, "{} flights", fl.len());
    let t: Vec<f64> = fl[fl.len() - 4..]
        .iter()
        .map(|(a, b)| (b - a) / drive_period())
        .collect();
    let reference = inelastic_ball_flights(10.0, 400, 4);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let alt = |v: &[f64]| {
        mean(
            &v.windows(2)
                .map(|w| (w[1] - w[0]).abs())
                .collect::<Vec<_>>(),
        )
    };
    eprintln!("Γ=10 inelastic ball flights (T) {t:.4?}, hard ball {reference:.4?}");
    assert!(
        (mean(&t) - mean(&reference)).abs() / mean(&reference) < 0.01,
        "flights {t:?} vs {reference:?}"
    );
    assert!(
        (alt(&t) - alt(&reference)).abs() < 0.02,
        "alternation {t:?} vs {reference:?}"
    );
}

/// Γ = 10 on the thin layer for 6 T: the run stays within its guards (no error: every value
/// finite, the largest overlap under the 5 % σ limit), and the layer flies as the completely
/// inelastic ball does. The hard ball's orbit at Γ = 10: a 3.086 T flight landing where the
/// plate already falls faster than g (off again at once), a 2.784 T flight, a short rest, back
/// at the lift-off phase after a whole 6 T: in flight 5.870/6 = 0.978 of the time. The layer's
/// share of samples with no grain on the plate must agree within 0.05 (it is not a point: its
/// grains land one after another over a fraction of a period; measured 0.984). Its kinetic
/// energy per grain stays below ½ (2 V_max)², V_max = Γ g/ω: a grain can leave a landing at
/// most at the plate's speed plus its own rebound.
#[test]
fn a_max_10g_layer_stays_within_the_guards() {
    let mut w = thin_layer(10.0);
    let t_end = 6.0 * drive_period();
    let (mut flying, mut samples) = (0usize, 0usize);
    let v_max = 10.0 * drive_period() / (2.0 * PI);
    let mut ke_max = 0.0f64;
    while w.time < t_end {
        w.run_steps(10).unwrap();
        samples += 1;
        if !on_plate(&w) {
            flying += 1;
        }
        ke_max = ke_max.max(w.particles().kinetic_energy() / w.particles().len() as f64);
    }
    assert!(w.overlap_max < w.config.overlap_limit);
    let ball = inelastic_ball_flights(10.0, 400, 2);
    let orbit: f64 = ball.iter().sum();
    let ball_share = orbit / orbit.ceil();
    let share = flying as f64 / samples as f64;
    eprintln!(
        "Γ=10 layer: in flight {share:.3} (ball {ball_share:.3}), largest overlap {:.4} σ, KE max {ke_max:.2} (bound {:.2})",
        w.overlap_max,
        0.5 * (2.0 * v_max).powi(2)
    );
    assert!(
        (share - ball_share).abs() < 0.05,
        "in flight {share:.3} of the time, the ball {ball_share:.3}"
    );
    assert!(
        ke_max < 0.5 * (2.0 * v_max).powi(2),
        "KE per grain {ke_max}"
    );
}
