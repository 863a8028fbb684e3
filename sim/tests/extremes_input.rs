//! The extremes of a scene's input (issue 8, "The extremes"): zero grains, one grain, grains
//! overlapping at the start, a layer deeper than the box, and dt above t_c/10. Each either
//! runs and gives the physical answer or stops with an error naming the parameter and what to
//! do. (A run interrupted by SIGKILL and resumed from its last checkpoint is
//! `tests/cli/simulate.rs::sigkill_then_resume_matches_a_straight_run`.) Reduced units inside.

use kinkseg_sim::dem::{
    CoeffTable, DemError, Material, Particles, Plate, Species, World, WorldConfig,
};
use kinkseg_sim::scene::{SceneFile, prepare};
use kinkseg_sim::validate::collisions::unit_head_on;
use nalgebra::Vector3;

/// A small scene: 12 σ × 4 σ, depth DEPTH, coarse contacts (as the CLI's tiny fixture).
const SCENE: &str = r#"
name = "extremes-input"
cycles = 1
[layer]
sigma_m = 165e-6
density_kg_m3 = 8300
lx_m = LX
ly_m = 0.66e-3
depth = DEPTH
[drive]
frequency_hz = 69
a_max_g = 3.0
[contact]
contact_time_s = 4.1e-5
steps_per_contact = STEPS
[kink]
seed = SEED
f2_cycles = 1
"#;

fn scene(lx_sigma: f64, depth: &str, steps: &str, seed: bool) -> String {
    SCENE
        .replace("LX", &format!("{}", lx_sigma * 165e-6))
        .replace("DEPTH", depth)
        .replace("STEPS", steps)
        .replace("SEED", if seed { "true" } else { "false" })
}

fn refusal(text: &str) -> String {
    SceneFile::from_toml(text)
        .unwrap()
        .resolve()
        .unwrap_err()
        .to_string()
}

/// Zero grains: depth 0, or a depth so small that depth · Lx · Ly / σ² rounds to no grain, is
/// refused naming `layer.depth` and the depth that gives one grain.
#[test]
fn zero_grains_are_refused_naming_the_depth() {
    for depth in ["0", "0.01"] {
        let e = refusal(&scene(12.0, depth, "20", false));
        assert!(
            e.contains("layer.depth") && e.contains("rounds to 0") && e.contains("one grain"),
            "depth {depth}: {e}"
        );
    }
}

/// One grain (depth 1/48 in 12 σ × 4 σ): the scene resolves and prepares (settled on the plate,
/// driven through the f/2 preparation) without error, and the grain stays in the box above the
/// plate. The CLI runs the same to its files (`tests/cli/extremes_sim.rs`).
#[test]
fn one_grain_prepares_and_stays_in_the_box() {
    let s = SceneFile::from_toml(&scene(12.0, "0.0209", "20", false))
        .unwrap()
        .resolve()
        .unwrap();
    assert_eq!(s.grains(), 1);
    let (w, prep) = prepare::prepare(&s).unwrap();
    assert_eq!(w.particles().len(), 1);
    assert!(prep.kink.is_none());
    let x = w.particles().pos[0];
    let zp = w.plate_now.unwrap().0;
    assert!(x.x >= 0.5 - 0.05 && x.x <= s.lx - 0.5 + 0.05, "x = {}", x.x);
    assert!(
        x.z >= zp + 0.5 - 0.05,
        "z = {} below the plate at {zp}",
        x.z
    );
}

/// Zero grains in the engine itself (an API call, not a scene): a world with no grain builds
/// and steps; its energy is 0.
#[test]
fn an_empty_world_steps() {
    let species = vec![Species::UNIT];
    let coeffs = CoeffTable::uniform(&species, &Material::PAPER);
    let mut w = World::new(
        Particles::new(),
        species,
        coeffs,
        WorldConfig::DEFAULT,
        Plate::Static { z: 0.0 },
    )
    .unwrap();
    w.run_steps(10).unwrap();
    assert_eq!(w.total_energy(), 0.0);
}

fn two_grains(gap: f64, z0: f64) -> Result<World, DemError> {
    let species = vec![Species::UNIT];
    let coeffs = CoeffTable::uniform(&species, &Material::PAPER);
    let mut p = Particles::new();
    for x in [2.0, 3.0 + gap] {
        p.push(
            &Species::UNIT,
            0,
            Vector3::new(x, 2.0, z0),
            Vector3::zeros(),
        );
    }
    World::new(
        p,
        species,
        coeffs,
        WorldConfig::DEFAULT,
        Plate::Static { z: 0.0 },
    )
}

/// Grains overlapping at the start past the overlap limit (5 % σ) are refused before the first
/// step, naming both grains and saying the positions are wrong (not the time step, which the
/// in-run overlap guard's advice would suggest); a grain sunk into the plate likewise names
/// the plate. An overlap below the limit (a compressed start) is accepted.
#[test]
fn grains_overlapping_at_the_start_are_refused() {
    let e = two_grains(-0.3, 3.0).unwrap_err();
    assert!(
        matches!(
            e,
            DemError::InitialOverlap {
                particle: 0,
                other: Some(1),
                ..
            }
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("grain 1") && msg.contains("place the grains apart"),
        "{msg}"
    );
    let e = two_grains(0.5, 0.3).unwrap_err();
    assert!(
        matches!(e, DemError::InitialOverlap { other: None, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("plate"), "{e}");
    assert!(two_grains(-0.01, 3.0).is_ok(), "1 % σ is under the limit");
}

/// A layer deeper than the box: over 200 layers is refused; a seeded kink needs the box to be
/// at least one layer depth long on each side of it (the kink is a few depths wide between two
/// flat f/2 states), so depth 8 in a 12 σ box with the kink at the centre is refused naming
/// `layer.depth` and what to change; the same layer without a kink resolves (a deep column is
/// physics the engine can run).
#[test]
fn a_layer_deeper_than_the_box_is_refused_where_it_cannot_work() {
    let e = refusal(&scene(12.0, "250", "20", false));
    assert!(e.contains("layer.depth") && e.contains("200"), "{e}");
    let e = refusal(&scene(12.0, "8", "20", true));
    assert!(
        e.contains("layer.depth") && e.contains("deeper than the box") && e.contains("lx_m"),
        "{e}"
    );
    let ok = SceneFile::from_toml(&scene(12.0, "8", "20", false))
        .unwrap()
        .resolve()
        .unwrap();
    assert_eq!(ok.grains(), 384);
    assert!(
        SceneFile::from_toml(&scene(24.0, "8", "20", true))
            .unwrap()
            .resolve()
            .is_ok(),
        "12 σ on each side of a depth-8 kink"
    );
}

/// Two unit grains closing at 1 √(gσ) (no gravity) with time step `dt`, forced or not:
/// the restitution of their collision (one onset, the first contact 10.5 steps away).
fn forced_head_on(material: Material, dt: f64, force_dt: bool) -> Result<f64, DemError> {
    let species = vec![Species::UNIT];
    let mut p = Particles::new();
    let gap = 10.5 * dt;
    p.push(
        &Species::UNIT,
        0,
        Vector3::new(2.0, 2.0, 2.0),
        Vector3::x() * 0.5,
    );
    p.push(
        &Species::UNIT,
        0,
        Vector3::new(3.0 + gap, 2.0, 2.0),
        -Vector3::x() * 0.5,
    );
    let mut w = World::new(
        p,
        species.clone(),
        CoeffTable::uniform(&species, &material),
        WorldConfig {
            dt,
            gravity: 0.0,
            force_dt,
            ..WorldConfig::DEFAULT
        },
        Plate::None,
    )?;
    let gap = |w: &World| (w.particles().pos[1] - w.particles().pos[0]).norm() - 1.0;
    let mut touched = false;
    for _ in 0..10_000 {
        w.step()?;
        touched |= gap(&w) <= 0.0;
        if touched && gap(&w) > 0.0 {
            break;
        }
    }
    Ok(w.particles().vel[1].x - w.particles().vel[0].x)
}

/// dt above t_c/10: the scene refuses `contact.steps_per_contact` below 10, saying to raise it
/// or set `contact.force_dt`;
/// the engine refuses dt > t_c/10 ([`DemError::TimeStepTooLarge`], which says to lower dt or
/// force it) unless `force_dt` is set. Forced to dt = t_c/8 it runs, and e = 0.7 comes out
/// within 10 %: at 8 steps a contact the dashpot and the contact's end are sampled coarsely
/// (the error docs/engine.md, "Validation" keeps under 1.5 % with 50 steps); the refusal exists to stop that
/// unless asked for.
#[test]
fn dt_above_t_c_over_10_is_refused_unless_forced() {
    let e = refusal(&scene(12.0, "3", "8", false));
    assert!(
        e.contains("contact.steps_per_contact") && e.contains("raise it"),
        "{e}"
    );
    // Forced in the scene (`contact.force_dt`), the same layer resolves and settles; a contact
    // shorter than one step stays refused.
    let forced = scene(12.0, "3", "8", false).replace("[kink]", "force_dt = true\n[kink]");
    let s = SceneFile::from_toml(&forced).unwrap().resolve().unwrap();
    assert!(s.file.contact.force_dt);
    prepare::settle(&s, &|| false).expect("a forced dt = t_c/8 scene settles");
    let e = refusal(&scene(12.0, "3", "0.5", false).replace("[kink]", "force_dt = true\n[kink]"));
    assert!(
        e.contains("contact.steps_per_contact") && e.contains("≥ 1"),
        "{e}"
    );
    let m = Material {
        restitution: kinkseg_sim::dem::Restitution::Constant(0.7),
        ..Material::PAPER
    };
    let e = forced_head_on(m, m.t_c / 8.0, false).unwrap_err();
    assert!(
        matches!(e, DemError::TimeStepTooLarge { .. }) && e.to_string().contains("force it"),
        "{e}"
    );
    assert!(matches!(
        unit_head_on(m, m.t_c / 8.0, 1.0),
        Err(DemError::TimeStepTooLarge { .. })
    ));
    let e8 = forced_head_on(m, m.t_c / 8.0, true).unwrap();
    let e50 = forced_head_on(m, m.t_c / 50.0, false).unwrap();
    eprintln!("forced dt = t_c/8: e = {e8:.4}; dt = t_c/50: e = {e50:.4}");
    assert!((e8 - 0.7).abs() / 0.7 < 0.1, "forced t_c/8: e = {e8}");
    assert!((e50 - 0.7).abs() / 0.7 < 0.015, "t_c/50: e = {e50}");
}

/// Two large species starting in the same band must not be packed into each other: each
/// species fills its own band of the packing lattice (`scene::prepare::pack`; they once shared
/// one, overlapped by up to a diameter, and the settling world refused to start with
/// [`DemError::InitialOverlap`]).
#[test]
fn two_large_species_in_one_band_settle() {
    let text = scene(20.0, "2", "20", false)
        .replace("ly_m = 0.66e-3", "ly_m = 1.65e-3")
        .replace(
            "[drive]",
            r#"[[large]]
name = "a"
diameter_m = 495e-6
density_kg_m3 = 2500
count = 3
[[large]]
name = "b"
diameter_m = 330e-6
density_kg_m3 = 2500
count = 3
[drive]"#,
        );
    let s = SceneFile::from_toml(&text).unwrap().resolve().unwrap();
    let settled = prepare::settle(&s, &|| false);
    assert!(settled.is_ok(), "{}", settled.unwrap_err());
}

/// `bands_m`: one species dealt out over disjoint bands starts on one floor (no band stacked
/// above another, so no grain falls further than in the single-band placement), each grain
/// inside its band; overlapping bands, a band narrower than a diameter, and bands beside
/// `x_min_m` are refused naming `large.bands_m` and the offending band.
#[test]
fn bands_share_one_floor_and_overlaps_are_refused() {
    let with = |bands: &str, extra: &str| {
        scene(40.0, "2", "20", false)
            .replace("ly_m = 0.66e-3", "ly_m = 1.65e-3")
            .replace(
                "[drive]",
                &format!(
                    "[[large]]\nname = \"a\"\ndiameter_m = 495e-6\ndensity_kg_m3 = 2500\ncount = 6\n{extra}bands_m = {bands}\n[drive]"
                ),
            )
    };
    // Three bands of 4 σ (one diameter of 3 σ fits), 6 grains: two in each.
    let (b0, b1, b2) = ([2.0, 6.0], [17.0, 21.0], [33.0, 37.0]);
    let bands = format!(
        "[[{}, {}], [{}, {}], [{}, {}]]",
        b0[0] * 165e-6,
        b0[1] * 165e-6,
        b1[0] * 165e-6,
        b1[1] * 165e-6,
        b2[0] * 165e-6,
        b2[1] * 165e-6
    );
    let s = SceneFile::from_toml(&with(&bands, ""))
        .unwrap()
        .resolve()
        .unwrap();
    let p = prepare::pack(&s, 0.0);
    let large: Vec<_> = (0..p.len()).filter(|&i| p.species[i] == 1).collect();
    assert_eq!(large.len(), 6);
    let z0 = p.pos[large[0]].z;
    for (n, &i) in large.iter().enumerate() {
        let b = [b0, b1, b2][n % 3];
        let x = p.pos[i].x;
        assert!(
            x > b[0] + 1.4 && x < b[1] - 1.4,
            "grain {n} at x = {x} outside {b:?}"
        );
        assert!(
            (p.pos[i].z - z0).abs() < 1e-12,
            "grain {n} not on the floor: {}",
            p.pos[i].z
        );
    }
    assert!(prepare::settle(&s, &|| false).is_ok());

    let refused = |text: &str| refusal(text);
    let e = refused(&with("[[0.3e-3, 1.2e-3], [1.0e-3, 2.0e-3]]", ""));
    assert!(e.contains("large.bands_m") && e.contains("overlap"), "{e}");
    let e = refused(&with("[[0.3e-3, 0.6e-3]]", ""));
    assert!(
        e.contains("large.bands_m") && e.contains("one diameter"),
        "{e}"
    );
    let e = refused(&with("[[0.3e-3, 1.2e-3]]", "x_min_m = 0.0\n"));
    assert!(e.contains("large.bands_m") && e.contains("not both"), "{e}");
    let e = refused(&with("[]", ""));
    assert!(
        e.contains("large.bands_m") && e.contains("at least one band"),
        "{e}"
    );
}
