//! Preparing a layer: random deposition and settling (seeded), the f/2 state, and one kink.
//!
//! 1. **Pack**: small grains on a loose lattice (spacing 1.1 σ, seeded jitter), large grains on
//!    a lattice of their own on top (`surface`) or under them on the plate (`bottom`).
//! 2. **Settle** on the plate at rest with a soft, strongly damped material until the kinetic
//!    energy is below [`SETTLED_KE`] a grain (at most 100 τ).
//! 3. **f/2 state**: drive for `kink.f2_cycles` periods T (rounded up to whole 2T).
//! 4. **Kink**: compose the two halves of the f/2 state one period T apart: grains left of x_k
//!    from the state at t0 + T, grains right of it from the state at t0 (t0 a whole number of
//!    2T, where the subharmonic term of z vanishes, so the plate agrees). Right-hand grains that
//!    overlap a left-hand one at the seam are removed (their number is reported).
//! 5. **Check**: over the next 2T the sim's own detector ([`crate::observe::kinks`]) must see
//!    exactly one kink within Lx/8 of x_k; else the preparation fails with what it found.

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::dem::{CoeffTable, Material, Particles, Plate, Restitution, World, WorldConfig};
use crate::observe::kinks::{F2Accumulator, KinkLine, join_kinks};
use crate::scene::{Scene, SceneError};

/// The settling material: soft, strongly damped (t_c = 0.02 τ, e = 0.3, μ = 0.5).
pub const SETTLE: Material = Material {
    t_c: 0.02,
    restitution: Restitution::Constant(0.3),
    mu: 0.5,
    kt_ratio: 2.0 / 7.0,
    gamma_t_ratio: 1.0,
};

/// Kinetic energy per grain (mgσ) below which the packing counts as settled.
pub const SETTLED_KE: f64 = 1e-4;

/// What the preparation did, for the run's log and resolved scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    /// Grains removed at the kink's seam.
    pub removed_at_seam: usize,
    /// The kink found by the check, if one was seeded.
    pub kink: Option<KinkLine>,
    /// Time at the end of preparation (τ).
    pub t_start: f64,
}

/// Step 1: the packed grains above the plate's height `z0` (σ).
pub fn pack(scene: &Scene, z0: f64) -> Particles {
    let mut rng = ChaCha8Rng::seed_from_u64(scene.file.seed);
    let mut p = Particles::new();
    let mut z_base = z0;
    let place_large = |p: &mut Particles, rng: &mut ChaCha8Rng, z_floor: f64| -> f64 {
        let mut top = z_floor;
        for (k, s) in scene.species.iter().enumerate().skip(1) {
            let g = &scene.file.large[k - 1];
            let to_red = |m: f64| scene.scales.length_to_red(m);
            let (x0, x1) = (
                g.x_min_m.map_or(0.0, to_red),
                g.x_max_m.map_or(scene.lx, to_red),
            );
            let d = s.diameter * 1.1;
            let nx = (((x1 - x0) - d) / d).floor().max(0.0) as usize + 1;
            let ny = ((scene.ly / d).floor() as usize).max(1);
            let dy = scene.ly / ny as f64;
            for n in 0..scene.counts[k] {
                let (ix, iy, iz) = (n % nx, (n / nx) % ny, n / (nx * ny));
                let x = x0
                    + 0.5 * d
                    + ix as f64 * ((x1 - x0) - d) / (nx.max(2) - 1) as f64
                    + rng.random_range(-0.02..0.02);
                let y = (iy as f64 + 0.5) * dy + rng.random_range(-0.02..0.02);
                let z = z_floor + 0.5 * d + iz as f64 * d;
                top = top.max(z + 0.5 * d);
                p.push(s, k as u16, Vector3::new(x, y, z), Vector3::zeros());
            }
        }
        top
    };
    let large_at_bottom = scene.file.large.iter().any(|g| g.start == "bottom");
    if large_at_bottom {
        z_base = place_large(&mut p, &mut rng, z0);
    }
    let s = 1.1;
    let nx = ((scene.lx - 1.1) / s).floor() as usize + 1;
    let ny = ((scene.ly / s).floor() as usize).max(1);
    let dy = scene.ly / ny as f64;
    let mut top = z_base;
    for k in 0..scene.counts[0] {
        let (ix, iy, iz) = (k % nx, (k / nx) % ny, k / (nx * ny));
        let x = 0.55 + ix as f64 * s + rng.random_range(-0.02..0.02);
        let y = (iy as f64 + 0.5) * dy + rng.random_range(-0.02..0.02);
        let z = z_base + 0.55 + iz as f64 * s;
        top = top.max(z + 0.5);
        p.push(
            &scene.species[0],
            0,
            Vector3::new(x, y, z),
            Vector3::zeros(),
        );
    }
    if !large_at_bottom {
        place_large(&mut p, &mut rng, top + 0.1);
    }
    p
}

fn config(scene: &Scene, dt: f64) -> WorldConfig {
    WorldConfig {
        dt,
        ly: scene.ly,
        sidewalls: Some(scene.lx),
        overlap_limit: scene.file.contact.overlap_limit,
        skin: scene.file.contact.neighbor_skin,
        ..WorldConfig::DEFAULT
    }
}

/// Step 2: settles the packed grains on the plate at rest at z_p(0).
pub fn settle(scene: &Scene) -> Result<Particles, SceneError> {
    let z0 = scene.scales.length_to_red(scene.drive.z(0.0));
    let coeffs = CoeffTable::uniform(&scene.species, &SETTLE);
    let cfg = config(scene, SETTLE.t_c / 20.0);
    let mut w = World::new(
        pack(scene, z0),
        scene.species.clone(),
        coeffs,
        cfg,
        Plate::Static { z: z0 },
    )?;
    let per_tau = (1.0 / cfg.dt).round() as u64;
    // The drive re-makes the packing within a few cycles, so a rough rest is enough.
    for tau in 0..100 {
        w.run_steps(per_tau)?;
        let ke = w.particles.kinetic_energy() / w.particles.len().max(1) as f64;
        if tau >= 3 && ke < SETTLED_KE {
            break;
        }
    }
    let mut p = w.particles;
    for i in 0..p.len() {
        p.vel[i] = Vector3::zeros();
        p.omega[i] = Vector3::zeros();
    }
    Ok(p)
}

/// A driven world of `particles` at time `t0` (τ) with the scene's material and dt.
pub fn driven(scene: &Scene, particles: Particles, t0: f64) -> Result<World, SceneError> {
    let plate = Plate::Driven {
        drive: scene.drive.clone(),
        scales: scene.scales,
    };
    Ok(World::new_at(
        particles,
        scene.species.clone(),
        scene.coeffs.clone(),
        config(scene, scene.dt),
        plate,
        t0,
    )?)
}

/// Runs `w` to time `t` (τ).
pub fn run_to(w: &mut World, t: f64) -> Result<(), SceneError> {
    let n = ((t - w.time) / w.config.dt).round().max(0.0) as u64;
    w.run_steps(n)?;
    Ok(())
}

/// The kinks the detector sees over the next 2T of `w` (which it advances), 20 samples per T.
pub fn detect(scene: &Scene, w: &mut World) -> Result<Vec<KinkLine>, SceneError> {
    let period = scene.period();
    let f = 1.0 / period;
    let mut acc = F2Accumulator::new(scene.lx, scene.ly, 1.0, 2.0, f);
    let t0 = w.time;
    for k in 0..40 {
        run_to(w, t0 + k as f64 * period / 20.0)?;
        let p = &w.particles;
        let x: Vec<f64> = p.pos.iter().map(|v| v.x).collect();
        let y: Vec<f64> = p.pos.iter().map(|v| v.y).collect();
        let z: Vec<f64> = p.pos.iter().map(|v| v.z).collect();
        acc.add(w.time, &x, &y, &z);
    }
    let mut next = 0;
    Ok(join_kinks(
        &acc,
        &acc.crossings(0.2),
        &[],
        scene.lx,
        &mut next,
    ))
}

/// Steps 1–5: a driven world in the f/2 state, with one checked kink when the scene asks.
pub fn prepare(scene: &Scene) -> Result<(World, Prepared), SceneError> {
    let settled = settle(scene)?;
    let mut p = settled;
    let v0 = scene.scales.velocity_to_red(scene.drive.v(0.0));
    for v in &mut p.vel {
        *v = Vector3::new(0.0, 0.0, v0);
    }
    let mut w = driven(scene, p, 0.0)?;
    let two_t = 2.0 * scene.period();
    let t0 = (scene.file.kink.f2_cycles * scene.period() / two_t)
        .ceil()
        .max(1.0)
        * two_t;
    run_to(&mut w, t0)?;
    let Some(xk) = scene.kink_x else {
        let t = w.time;
        return Ok((
            w,
            Prepared {
                removed_at_seam: 0,
                kink: None,
                t_start: t,
            },
        ));
    };
    let right = w.particles.clone();
    run_to(&mut w, t0 + scene.period())?;
    let left = w.particles.clone();
    let mut composed = Particles::new();
    let mut keep_right = Vec::new();
    for i in 0..left.len() {
        if left.pos[i].x < xk {
            push_copy(&mut composed, &left, i, scene);
        }
    }
    for i in 0..right.len() {
        if right.pos[i].x >= xk {
            keep_right.push(i);
        }
    }
    let n_left = composed.len();
    let mut removed = 0;
    for &i in &keep_right {
        let (pi, ri) = (right.pos[i], right.radius[i]);
        let clash = (0..n_left).any(|j| {
            let mut d = composed.pos[j] - pi;
            d.y -= scene.ly * (d.y / scene.ly).round();
            d.norm() < composed.radius[j] + ri
        });
        if clash {
            removed += 1;
        } else {
            push_copy(&mut composed, &right, i, scene);
        }
    }
    let mut w = driven(scene, composed, w.time)?;
    let found = detect(scene, &mut w)?;
    let near: Vec<&KinkLine> = found
        .iter()
        .filter(|k| (k.mean_x() - xk).abs() <= scene.lx / 8.0)
        .collect();
    if found.len() != 1 || near.len() != 1 {
        let xs: Vec<String> = found
            .iter()
            .map(|k| format!("{:.1} σ", k.mean_x()))
            .collect();
        return Err(SceneError::Prepare(format!(
            "kink seeding failed: the detector sees {} kink(s) at [{}], wanted one within {:.1} σ of x = {:.1} σ; check that a_max = {:.2} g puts the layer in its f/2 state (about 4.5–5.5 g) and that kink.f2_cycles ({}) is long enough",
            found.len(),
            xs.join(", "),
            scene.lx / 8.0,
            xk,
            scene.drive.gamma(),
            scene.file.kink.f2_cycles
        )));
    }
    let kink = found.into_iter().next();
    let t = w.time;
    Ok((
        w,
        Prepared {
            removed_at_seam: removed,
            kink,
            t_start: t,
        },
    ))
}

fn push_copy(out: &mut Particles, from: &Particles, i: usize, scene: &Scene) {
    let s = from.species[i] as usize;
    out.push(&scene.species[s], s as u16, from.pos[i], from.vel[i]);
    let k = out.len() - 1;
    out.omega[k] = from.omega[i];
    out.image_y[k] = from.image_y[i];
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::SceneFile;

    const KINK_TEST: &str = r#"
name = "kink-test"
cycles = 0
[layer]
sigma_m = 165e-6
density_kg_m3 = 8300
lx_m = 9.9e-3
ly_m = 0.66e-3
depth = 6
[drive]
frequency_hz = 69
a_max_g = 5.2
[contact]
contact_time_s = 4.1e-5
steps_per_contact = 20
[kink]
seed = true
f2_cycles = 16
"#;

    /// A narrow, coarse kinked layer: the preparation seeds one kink where asked and the
    /// detector finds it. Slow (about a minute): `cargo test -p kinkseg-sim --release -- --ignored kink_seeding`.
    #[test]
    #[ignore]
    fn kink_seeding_makes_one_kink_where_asked() {
        let scene = SceneFile::from_toml(KINK_TEST).unwrap().resolve().unwrap();
        let t = std::time::Instant::now();
        let (w, prep) = prepare(&scene).unwrap();
        let k = prep.kink.unwrap();
        eprintln!(
            "{} grains, removed {}, kink at {:.2} σ, {:.1} s",
            w.particles.len(),
            prep.removed_at_seam,
            k.mean_x(),
            t.elapsed().as_secs_f64()
        );
        assert!((k.mean_x() - 30.0).abs() < 7.5);
    }

    /// Rendered DEM frames of the kinked layer show the kink: strobed at 0.35 T (the DEM
    /// scenes' strobe phase), the two domains either side of the detected kink differ in mean
    /// brightness by at least 5 % and swap from one strobe to the next (one T apart: the f/2
    /// state). Measured: 15–20 % (under 5 % at 0 T, hence the phase); cast shadows change it by
    /// under a third of that and are printed for the record. Slow (about two minutes):
    /// `cargo test -p kinkseg-sim --release -- --ignored dem_frames_show`.
    #[test]
    #[ignore]
    fn dem_frames_show_the_kink() {
        let scene = SceneFile::from_toml(KINK_TEST).unwrap().resolve().unwrap();
        let (mut w, prep) = prepare(&scene).unwrap();
        let k = prep.kink.unwrap();
        let s = scene.scales;
        let (width, height, px) = (360usize, 24usize, 6.0);
        let cam = crate::render::Camera::new(
            width,
            height,
            s.sigma_m / px,
            [s.sigma_m / (2.0 * px), s.sigma_m / (2.0 * px)],
        )
        .unwrap();
        let sensor = crate::render::Sensor {
            shot_noise: false,
            read_noise_e: 0.0,
            vignetting: 0.0,
            psf_sigma_px: 0.0,
            ..crate::render::Sensor::lab_8bit()
        };
        let period = scene.period();
        let mut next = ((w.time / period).floor() + 1.35) * period;
        let kx = (k.mean_x() * px) as usize;
        let mut contrast = Vec::new();
        for _ in 0..3 {
            run_to(&mut w, next).unwrap();
            next += period;
            let mut layer = crate::render::Spheres::default();
            for (i, p) in w.particles.pos.iter().enumerate() {
                layer.push(
                    i as u64,
                    0,
                    [
                        s.length_to_si(p.x),
                        s.length_to_si(p.y.rem_euclid(scene.ly)),
                        s.length_to_si(p.z),
                    ],
                    s.length_to_si(w.particles.radius[i]),
                );
            }
            let mut per_look = Vec::new();
            for cast_shadows in [false, true] {
                let look = crate::render::Look {
                    occlusion_depth_m: 1.5 * s.sigma_m,
                    ambient: 0.4,
                    cast_shadows,
                    ..crate::render::Look::lab(s.sigma_m)
                };
                let r = crate::render::render_frame(
                    &cam,
                    &look,
                    &sensor,
                    (&layer, &crate::render::Spheres::default()),
                    2,
                    0,
                )
                .unwrap();
                // Mean brightness of the columns [a, b), 5 σ clear of the walls and the kink.
                let mean = |a: usize, b: usize| {
                    (a..b)
                        .flat_map(|c| (0..height).map(move |row| row * width + c))
                        .map(|i| f64::from(r.frame.data[i]))
                        .sum::<f64>()
                        / ((b - a) * height) as f64
                };
                let (left, right) = (mean(30, kx - 30), mean(kx + 30, width - 30));
                per_look.push(2.0 * (left - right) / (left + right));
            }
            eprintln!(
                "t = {:.2} T: (left − right)/mean = {:+.3} ({:+.3} with cast shadows), kink at {:.1} σ",
                w.time / period,
                per_look[0],
                per_look[1],
                k.mean_x()
            );
            contrast.push(per_look[0]);
        }
        assert!(
            contrast.iter().all(|c| c.abs() >= 0.05),
            "the domains differ by under 5 %: {contrast:?}"
        );
        assert!(
            contrast.windows(2).all(|d| d[0] * d[1] < 0.0),
            "the brighter domain does not swap from one T to the next: {contrast:?}"
        );
    }
}
