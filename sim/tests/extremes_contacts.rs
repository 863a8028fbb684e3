//! The extremes of the contact model (issue 8, "The extremes"): restitution e = 0.05 (and the
//! e = 1 box of `validate::energy`), friction μ = 0 and μ = 2 against Walton's theory, and the
//! paper's impurity range (diameter ratio 1.12–11.8, density ratio 0.14–1.4, mass ratio up to
//! 2500) with per-pair coefficients. Each case is compared with an analytic value; the
//! tolerances are those of docs/engine.md, "Validation" or are argued where they are set. Reduced units (σ, m, τ).
//!
//! Harnesses: `kinkseg_sim::validate::{collisions, energy}` (the code `kinkseg validate` runs).

use kinkseg_sim::dem::{Material, Restitution, Species};
use kinkseg_sim::scene::SceneFile;
use kinkseg_sim::validate::collisions::{oblique_plate_impact, species_head_on, unit_head_on};
use kinkseg_sim::validate::energy::closed_box;

fn constant(e: f64, mu: f64) -> Material {
    Material {
        restitution: Restitution::Constant(e),
        mu,
        ..Material::PAPER
    }
}

/// e = 0.05, the most dissipative grains a scene may ask for in practice: a head-on pair (at
/// 0.1, 1 and 5 √(gσ)) and a grain on the plate give e and t_c within docs/engine.md, "Validation"'s tolerances
/// (e 1.5 % at dt = t_c/50, 0.6 % at t_c/100; t_c 1 %). The linear spring-dashpot gives e
/// exactly in continuous time; the discrete one errs most at the contact's end, where the
/// dashpot's tension −m_eff γ_n v_n acts for the whole last step (γ_n dt = −2 ln 0.05/50 =
/// 0.12), which the mean over 8 onset phases averages down to 0.55 % (t_c/50) and 0.51 %
/// (t_c/100) here, independent of the speed as a linear law must be.
#[test]
fn restitution_0_05_head_on_gives_e_and_t_c() {
    let m = constant(0.05, 0.5);
    for v in [0.1, 1.0, 5.0] {
        for (div, tol) in [(50.0, 0.015), (100.0, 0.006)] {
            let (e, tc) = unit_head_on(m, m.t_c / div, v).unwrap();
            assert!((e - 0.05).abs() / 0.05 < tol, "v={v}, t_c/{div}: e = {e}");
            assert!(
                ((tc - m.t_c) / m.t_c).abs() < 0.01,
                "v={v}, t_c/{div}: t_c = {tc}"
            );
        }
    }
    let (e, tc) = species_head_on(m, Species::UNIT, None, 1.0).unwrap();
    assert!((e - 0.05).abs() / 0.05 < 0.015, "grain-plate e = {e}");
    assert!(
        ((tc - m.t_c) / m.t_c).abs() < 0.01,
        "grain-plate t_c = {tc}"
    );
}

/// e = 0.05, μ = 0 in the closed box of the energy check (36 grains, plate, sidewalls, periodic
/// y, gravity; 20 τ at dt = t_c/50). The total energy (kinetic + m g z + elastic) may only
/// fall, the normal dashpot being its one sink: a rise over the lowest value so far bigger
/// than the e = 1 box's integration error at the same dt (< 2e-4 E0, `validate::energy`)
/// fails. With μ = 0 the walls push along x and z only and pair forces are central, so the
/// momentum P_y along the periodic y is conserved and the grains cannot stop: they come to
/// rest in the frame moving with P_y/M, the kinetic energy falling to P_y²/2M (within 1 %;
/// each plate impact keeps e² = 0.25 % of the normal energy, so 20 τ, about 30 fall times of
/// the box's 3 σ, is ample).
#[test]
fn restitution_0_05_closed_box_only_loses_energy_and_comes_to_rest() {
    let s = closed_box(0.05, 0.0, (200_000, 50.0), 20).unwrap();
    let e0 = s[0].total;
    let mut low = e0;
    let mut worst_rise = 0.0f64;
    for x in &s {
        worst_rise = worst_rise.max((x.total - low) / e0);
        low = low.min(x.total);
    }
    assert!(worst_rise < 2e-4, "energy rose by {worst_rise:.2e} E0");
    let end = s[s.len() - 1];
    assert!(
        (end.momentum_y - s[0].momentum_y).abs() < 1e-9 * s[0].momentum_y.abs(),
        "P_y {} → {}",
        s[0].momentum_y,
        end.momentum_y
    );
    let floor = end.momentum_y.powi(2) / (2.0 * end.mass);
    assert!(
        (end.kinetic - floor).abs() < 0.01 * floor,
        "at t = {} τ: KE = {:.6} vs P_y²/2M = {floor:.6} (start {:.3})",
        end.t,
        end.kinetic,
        s[0].kinetic
    );
}

/// μ = 0: smooth spheres. Walton's rule with μ = 0 gives β = min(β0, −1) = −1, g_t' = g_t: no
/// tangential impulse at any ψ = g_t/g_n, so no change in v_t and no spin, exactly (no
/// tangential force is ever computed), and the normal e is the head-on one (docs/engine.md, "Validation"'s 1.5 %).
#[test]
fn friction_0_oblique_impact_keeps_the_tangential_velocity() {
    let m = constant(0.7, 0.0);
    for psi in [0.5, 5.0] {
        let r = oblique_plate_impact(m, 1.0, psi).unwrap();
        assert_eq!(r.dv_t, 0.0, "ψ={psi}: Δv_t");
        assert_eq!(r.d_omega, 0.0, "ψ={psi}: Δω");
        assert!((r.beta + 1.0).abs() < 1e-12, "ψ={psi}: β = {}", r.beta);
        assert!((r.e - 0.7).abs() / 0.7 < 0.015, "ψ={psi}: e = {}", r.e);
    }
}

/// μ = 2, e = 0.7, q = 2/5: Walton's rule slides only for ψ > μ(1+e)(1+1/q)/(1+β0) = 8.8 and
/// below sticks with the constant β = β0 = 0.35. The soft model at μ = 2 for ψ ≤ 2: the
/// impulse ratio |J_t|/J_n stays below μ, and β is within 2 % of β0 (the calibration γ_t = γ_n
/// of docs/physics.md) and the same at every ψ within 1 % (the tangential law is linear in g_t
/// until the cap bites; it does only in the last instants of the contact, where F_n → 0),
/// where at μ = 0.5 the same impact at ψ = 1 already slides in part (β 0.29). Sliding regime
/// (ψ = 20, well past 8.8): Δv_t = μ(1+e)v_n and Δω = (5/2)μ(1+e)v_n/a within docs/engine.md, "Validation"'s 2 %.
#[test]
fn friction_2_sticks_at_small_psi_and_slides_at_large() {
    let m = constant(0.7, 2.0);
    let vn = 1.0;
    let mut betas = Vec::new();
    for psi in [0.5, 1.0, 2.0] {
        let r = oblique_plate_impact(m, vn, psi * vn).unwrap();
        let ratio = r.dv_t / ((1.0 + r.e) * vn);
        assert!(ratio < 2.0, "ψ={psi}: |J_t|/J_n = {ratio} ≥ μ");
        assert!(
            (r.beta - 0.35).abs() / 0.35 < 0.02,
            "ψ={psi}: β = {}",
            r.beta
        );
        betas.push(r.beta);
    }
    for b in &betas {
        assert!(
            (b - betas[0]).abs() < 0.01 * betas[0],
            "β depends on ψ while sticking: {betas:?}"
        );
    }
    let half = oblique_plate_impact(constant(0.7, 0.5), vn, vn).unwrap();
    assert!(
        half.beta < 0.95 * betas[1],
        "μ = 0.5, ψ = 1: β = {}",
        half.beta
    );
    let r = oblique_plate_impact(m, vn, 20.0 * vn).unwrap();
    let dv = 2.0 * (1.0 + 0.7) * vn;
    assert!(
        (r.dv_t - dv).abs() / dv < 0.02,
        "sliding Δv_t = {} vs {dv}",
        r.dv_t
    );
    assert!(
        (r.d_omega - 2.5 * dv / 0.5).abs() / (2.5 * dv / 0.5) < 0.02,
        "sliding Δω = {}",
        r.d_omega
    );
}

/// The paper's impurity range (docs/physics.md, "The paper's setups"): trapping seen for diameter ratios 1.12 to 11.8,
/// density ratios 0.14 to 1.4, mass ratios up to 2500. Its four corners and the heaviest
/// (d = 11.8, mass 2500: density 1.52) against a small grain, each other and the plate: per-pair
/// coefficients (m_eff in k_n) give the same e = 0.7 and t_c for every pair, so dt = t_c/50
/// resolves the fastest contact. docs/engine.md, "Validation"'s tolerances (e 1.5 %, t_c 1 %).
#[test]
fn impurity_range_gives_the_same_e_and_t_c_for_every_pair() {
    let m = constant(0.7, 0.5);
    let small = Species::UNIT;
    let large = |d: f64, rho_ratio: f64| Species {
        diameter: d,
        density: rho_ratio * Species::UNIT.density,
    };
    let heaviest_rho = 2500.0 / 11.8f64.powi(3);
    for (d, r) in [
        (1.12, 0.14),
        (1.12, 1.4),
        (11.8, 0.14),
        (11.8, 1.4),
        (11.8, heaviest_rho),
    ] {
        let big = large(d, r);
        for (name, b) in [("small", Some(small)), ("same", Some(big)), ("plate", None)] {
            let (e, tc) = species_head_on(m, big, b, 1.0).unwrap();
            let case = format!("d={d} ρ={r:.3} (mass {:.3}) vs {name}", big.mass());
            assert!((e - 0.7).abs() / 0.7 < 0.015, "{case}: e = {e}");
            assert!(((tc - m.t_c) / m.t_c).abs() < 0.01, "{case}: t_c = {tc}");
        }
    }
}

const MIXED: &str = r#"
name = "mixed-extreme"
cycles = 1
[layer]
sigma_m = 165e-6
density_kg_m3 = 8300
lx_m = 0.00990
ly_m = LY
depth = 1
[[large]]
name = "big"
diameter_m = 1.947e-3
density_kg_m3 = 12620
count = 1
[drive]
frequency_hz = 69
a_max_g = 5.2
[kink]
seed = false
"#;

/// The scene side of the range: a grain of 11.8 σ (1.947 mm) at density ratio 1.52 (mass
/// 2500 m) resolves with every pair's t_c equal (ω0² the same in the whole coefficient table)
/// and dt = t_c/50; Ly below 3 × (11.8 σ + the skin) = 35.7 σ is refused naming `layer.ly_m`
/// (docs/physics.md: ≥ 3 large diameters; the engine's cell list needs the skin too).
#[test]
fn impurity_scene_resolves_and_enforces_ly() {
    let sigma = 165e-6;
    let ok = SceneFile::from_toml(&MIXED.replace("LY", &format!("{}", 36.0 * sigma)))
        .unwrap()
        .resolve()
        .unwrap();
    assert!(
        (ok.species[1].mass() - 2500.0).abs() < 3.0,
        "{:?}",
        ok.species
    );
    let w0 = ok.coeffs.pair[0].omega0_sq;
    for c in ok.coeffs.pair.iter().chain(&ok.coeffs.wall) {
        assert!(
            (c.omega0_sq - w0).abs() < 1e-9 * w0,
            "ω0² {} vs {w0}",
            c.omega0_sq
        );
    }
    assert!((ok.dt - ok.coeffs.min_t_c / 50.0).abs() < 1e-15);
    for ly in [30.0, 35.5] {
        let e = SceneFile::from_toml(&MIXED.replace("LY", &format!("{}", ly * sigma)))
            .unwrap()
            .resolve()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("layer.ly_m") && e.contains("3 ×"),
            "Ly = {ly} σ: {e}"
        );
    }
}
