//! Preparing a layer: random deposition and settling (seeded), the f/2 state, and one kink.
//!
//! 1. **Pack**: small grains on a loose lattice (spacing 1.1 σ, seeded jitter), large grains on
//!    a lattice of their own on top (`surface`) or under them on the plate (`bottom`).
//! 2. **Settle** on the plate at rest with a soft, strongly damped material until the kinetic
//!    energy is below [`SETTLED_KE`] a grain (at most 100 τ).
//! 3. **f/2 state**: drive for `kink.f2_cycles` periods T (rounded up to whole 2T), then to the
//!    composition instant t0 ([`composition_instant`]: the first where the subharmonic term
//!    of z vanishes, θ = πft + Δφ ≡ 0 mod π, so that the plate stands at the same height at t0
//!    and t0 + T; a whole 2T when r = 0 or Δφ = 0). The detector's f/2 field over the 2T before
//!    t0 gives each (x, y) bin its domain (the phase at the left wall or the other).
//! 4. **Kink**: compose the two halves of the f/2 state one period T apart. Left of x_k the layer
//!    must end in the left wall's phase, right of it in the other: a grain in a bin already in
//!    the phase its side wants is taken from t0 + T, one in the other phase from t0. In a
//!    uniform f/2 state that is the plain composition (left from t0 + T, right from t0); kinks
//!    the deposition formed by themselves (at 5.3 g in the narrow Fig. 4 box they did, so that
//!    the check found 0 or 2 kinks) are painted over, so seeding does not depend on luck. The
//!    right half is moved with the plate between the instants (its height and velocity
//!    relative to the plate are kept). Grains of the t0 set that overlap one of the t0 + T set
//!    are removed (their number is reported).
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
    /// Grains removed at the kink's seam (and at the seams of painted-over kinks).
    pub removed_at_seam: usize,
    /// Kinks the f/2 state had formed by itself before seeding, painted over (step 4).
    pub painted_kinks: usize,
    /// The kink found by the check, if one was seeded.
    pub kink: Option<KinkLine>,
    /// Time at the end of preparation (τ).
    pub t_start: f64,
    /// Whether steps 1–2 were skipped for a settled deposit given ([`prepare_from`]).
    pub deposit_reused: bool,
    /// Wall seconds of steps 1–2 (settling; about 0 when reused).
    pub settle_s: f64,
    /// Wall seconds of steps 3–5 (the f/2 periods, the kink and its check).
    pub f2_s: f64,
}

/// Step 1: the packed grains above the plate's height `z0` (σ).
pub fn pack(scene: &Scene, z0: f64) -> Particles {
    let mut rng = ChaCha8Rng::seed_from_u64(scene.file.seed);
    let mut p = Particles::new();
    let mut z_base = z0;
    let place_large = |p: &mut Particles, rng: &mut ChaCha8Rng, z_floor: f64| -> f64 {
        // Each large species fills its own band above the previous one: sharing one lattice
        // would put two species' grains on the same sites.
        let mut top = z_floor;
        for (k, s) in scene.species.iter().enumerate().skip(1) {
            let band = top;
            let g = &scene.file.large[k - 1];
            let to_red = |m: f64| scene.scales.length_to_red(m);
            let bands = g.start_bands(scene.file.layer.lx_m);
            let d = s.diameter * 1.1;
            let ny = ((scene.ly / d).floor() as usize).max(1);
            let dy = scene.ly / ny as f64;
            for n in 0..scene.counts[k] {
                // Grain n goes to band n mod B, as the m-th grain there; one band (the usual
                // case) gives m = n, the lattice of the single-band placement.
                let (b, m) = (n % bands.len(), n / bands.len());
                let (x0, x1) = (to_red(bands[b][0]), to_red(bands[b][1]));
                let nx = (((x1 - x0) - d) / d).floor().max(0.0) as usize + 1;
                let (ix, iy, iz) = (m % nx, (m / nx) % ny, m / (nx * ny));
                let x = x0
                    + 0.5 * d
                    + ix as f64 * ((x1 - x0) - d) / (nx.max(2) - 1) as f64
                    + rng.random_range(-0.02..0.02);
                let y = (iy as f64 + 0.5) * dy + rng.random_range(-0.02..0.02);
                let z = band + 0.5 * d + iz as f64 * d;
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
        force_dt: scene.file.contact.force_dt,
        ..WorldConfig::DEFAULT
    }
}

/// The settling world's configuration (step 2): the scene's box and contact settings, the
/// settling material's time step.
pub fn settle_config(scene: &Scene) -> WorldConfig {
    config(scene, SETTLE.t_c / 20.0)
}

/// The plate's height at t = 0 (σ), where the grains settle.
fn settle_height(scene: &Scene) -> f64 {
    scene.scales.length_to_red(scene.drive.z(0.0))
}

/// The key of `scene`'s settled deposit ([`super::deposit::key`]): equal for two scenes whose
/// settling gives the same grains.
pub fn deposit_key(scene: &Scene) -> u64 {
    let z0 = settle_height(scene);
    super::deposit::key(scene, &pack(scene, z0), z0)
}

/// Step 2: settles the packed grains on the plate at rest at z_p(0).
pub fn settle(scene: &Scene, stop: Stop) -> Result<Particles, SceneError> {
    let z0 = settle_height(scene);
    let coeffs = CoeffTable::uniform(&scene.species, &SETTLE);
    let cfg = settle_config(scene);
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
        if stop() {
            return Err(SceneError::Interrupted);
        }
        w.run_steps(per_tau)?;
        let ke = w.particles().kinetic_energy() / w.particles().len().max(1) as f64;
        if tau >= 3 && ke < SETTLED_KE {
            break;
        }
    }
    let mut p = w.into_particles();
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

/// Whether the preparation should stop (a signal arrived); checked every [`STOP_CHUNK`] steps.
pub type Stop<'a> = &'a dyn Fn() -> bool;

/// Steps between two looks at [`Stop`] (well under a second on any scene here). Splitting a
/// run into chunks does not change its bits (a resume relies on the same).
pub const STOP_CHUNK: u64 = 2000;

/// Runs `w` to time `t` (τ), in chunks between which `stop` is asked.
pub fn run_to(w: &mut World, t: f64, stop: Stop) -> Result<(), SceneError> {
    let mut n = ((t - w.time) / w.config.dt).round().max(0.0) as u64;
    while n > 0 {
        if stop() {
            return Err(SceneError::Interrupted);
        }
        let k = n.min(STOP_CHUNK);
        w.run_steps(k)?;
        n -= k;
    }
    Ok(())
}

/// The f/2 accumulator of the next 2T of `w` (which it advances), 20 samples per T.
pub fn accumulate(scene: &Scene, w: &mut World, stop: Stop) -> Result<F2Accumulator, SceneError> {
    let period = scene.period();
    let mut acc = F2Accumulator::new(scene.lx, scene.ly, 1.0, 2.0, 1.0 / period);
    let t0 = w.time;
    for k in 0..40 {
        run_to(w, t0 + k as f64 * period / 20.0, stop)?;
        let p = w.particles();
        let x: Vec<f64> = p.pos.iter().map(|v| v.x).collect();
        let y: Vec<f64> = p.pos.iter().map(|v| v.y).collect();
        let z: Vec<f64> = p.pos.iter().map(|v| v.z).collect();
        acc.add(w.time, &x, &y, &z);
    }
    Ok(acc)
}

/// The kink lines of an accumulated window (the detector's rule, as production uses it).
pub fn lines_of(scene: &Scene, acc: &F2Accumulator) -> Vec<KinkLine> {
    let mut next = 0;
    join_kinks(acc, &acc.crossings(0.2), &[], scene.lx, &mut next)
}

/// The kinks the detector sees over the next 2T of `w` (which it advances), 20 samples per T.
pub fn detect(scene: &Scene, w: &mut World, stop: Stop) -> Result<Vec<KinkLine>, SceneError> {
    let acc = accumulate(scene, w, stop)?;
    Ok(lines_of(scene, &acc))
}

/// Steps 1–5: a driven world in the f/2 state, with one checked kink when the scene asks.
pub fn prepare(scene: &Scene) -> Result<(World, Prepared), SceneError> {
    prepare_until(scene, &|| false)
}

/// [`prepare`], stopping with [`SceneError::Interrupted`] within [`STOP_CHUNK`] steps of
/// `stop` turning true (Ctrl-C during a preparation of minutes).
pub fn prepare_until(scene: &Scene, stop: Stop) -> Result<(World, Prepared), SceneError> {
    prepare_from(scene, stop, None).map(|(w, p, _)| (w, p))
}

/// [`prepare_until`] from a settled deposit when one is given (the grains [`settle`] gives for
/// this scene, e.g. read back from a file with [`deposit_key`]'s key: the result is then the
/// same bits), else settling first; returns the world, what was done, and the deposit.
pub fn prepare_from(
    scene: &Scene,
    stop: Stop,
    deposit: Option<Particles>,
) -> Result<(World, Prepared, Particles), SceneError> {
    let started = std::time::Instant::now();
    let reused = deposit.is_some();
    let settled = match deposit {
        Some(p) => p,
        None => settle(scene, stop)?,
    };
    let settle_s = started.elapsed().as_secs_f64();
    let mut p = settled.clone();
    let v0 = scene.scales.velocity_to_red(scene.drive.v(0.0));
    for v in &mut p.vel {
        *v = Vector3::new(0.0, 0.0, v0);
    }
    let mut w = driven(scene, p, 0.0)?;
    let two_t = 2.0 * scene.period();
    let f2_end = (scene.file.kink.f2_cycles * scene.period() / two_t)
        .ceil()
        .max(1.0)
        * two_t;
    let t0 = if scene.kink_x.is_some() {
        composition_instant(scene, f2_end)
    } else {
        f2_end
    };
    let Some(xk) = scene.kink_x else {
        run_to(&mut w, t0, stop)?;
        let t = w.time;
        return Ok((
            w,
            Prepared {
                removed_at_seam: 0,
                painted_kinks: 0,
                kink: None,
                t_start: t,
                deposit_reused: reused,
                settle_s,
                f2_s: started.elapsed().as_secs_f64() - settle_s,
            },
            settled,
        ));
    };
    // The domains of the f/2 state over the 2T before t0: the sign of each (x, y) bin's f/2
    // component (+: the phase at the left wall). Kinks that formed by themselves from the
    // deposition are painted over below.
    run_to(&mut w, t0 - two_t, stop)?;
    let domains = accumulate(scene, &mut w, stop)?;
    run_to(&mut w, t0, stop)?;
    let painted_kinks = lines_of(scene, &domains).len();
    let sign = domains.signed_field();
    // Only a clear sign counts as the other phase (the detector's 0.2 of the median |s|):
    // empty or faint bins, such as a kink's core, go with the left wall's.
    let mut mags: Vec<f64> = sign.iter().map(|v| v.abs()).filter(|v| *v > 0.0).collect();
    mags.sort_by(f64::total_cmp);
    let floor = 0.2 * mags.get(mags.len() / 2).copied().unwrap_or(0.0);
    let in_left_phase = |v: &Vector3<f64>| sign[domains.bin(v.x, v.y)] >= -floor;
    let mut right = w.particles().clone();
    let t_right = w.time;
    run_to(&mut w, t0 + scene.period(), stop)?;
    let left = w.particles().clone();
    // The right half keeps its state relative to the plate: shifted by what the plate moved
    // between the two instants (height: zero up to a step's travel at the chosen t0; velocity:
    // the subharmonic's 2πrAf·|cos θ| changes sign over T).
    let ((zr, vr), (zl, vl)) = (plate_at(scene, t_right), plate_at(scene, w.time));
    if scene.drive.sub_ratio > 0.0 {
        for i in 0..right.len() {
            right.pos[i].z += zl - zr;
            right.vel[i].z += vl - vr;
        }
    }
    // Left of x_k the layer must end in the left wall's phase, right of it in the other. A
    // grain whose bin is already in the phase its side wants is taken from t0 + T (the state
    // the world continues from), one in the other phase from t0 (half a 2T cycle back, which
    // looks like the other phase): the whole layer is then one domain either side of x_k,
    // whatever kinks the f/2 state had. With no such kinks this is the plain composition:
    // left of x_k from t0 + T, right of it from t0.
    let mut composed = Particles::new();
    let mut keep_right = Vec::new();
    for i in 0..left.len() {
        if in_left_phase(&left.pos[i]) == (left.pos[i].x < xk) {
            push_copy(&mut composed, &left, i, scene);
        }
    }
    for i in 0..right.len() {
        if in_left_phase(&right.pos[i]) != (right.pos[i].x < xk) {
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
    let found = detect(scene, &mut w, stop)?;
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
            painted_kinks,
            kink,
            t_start: t,
            deposit_reused: reused,
            settle_s,
            f2_s: started.elapsed().as_secs_f64() - settle_s,
        },
        settled,
    ))
}

/// The first instant t0 ≥ `after` (τ) at which to compose the two halves of the f/2 state: the
/// plate should stand at the same height at t0 and t0 + T. The fundamental repeats with T; the
/// subharmonic r·A·sin θ(t), θ = πft + Δφ(t), changes sign over T, so it must vanish:
/// θ(t0) ≡ 0 (mod π). With Δφ = 0 that is every whole 2T; with a constant Δφ it is
/// t0 = (k − Δφ/π) T. (Composing at whole 2T for every Δφ, as before, put the right half
/// 2rA·|sin Δφ| into the plate when sin Δφ < 0, about 0.03 σ at r = 0.01: the kick threw it out
/// of step and the kink was gone within a few periods, the "no kink seen" of Δφ = 4.19 and
/// 5.24 rad.) Found by bisection on sin θ over the first 2T after `after`, snapped to a step.
pub fn composition_instant(scene: &Scene, after: f64) -> f64 {
    let d = &scene.drive;
    if d.sub_ratio == 0.0 {
        return after;
    }
    let sin_theta = |t: f64| d.sub_phase(scene.scales.time_to_si(t)).phi.sin();
    let n = 400;
    let h = 2.0 * scene.period() / f64::from(n);
    for k in 0..n {
        let (a, b) = (after + f64::from(k) * h, after + f64::from(k + 1) * h);
        let (mut lo, mut hi, mut flo) = (a, b, sin_theta(a));
        if flo.abs() < 1e-9 {
            return a;
        }
        if flo.signum() == sin_theta(b).signum() {
            continue;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let fm = sin_theta(mid);
            if fm.signum() == flo.signum() {
                (lo, flo) = (mid, fm);
            } else {
                hi = mid;
            }
        }
        return (0.5 * (lo + hi) / scene.dt).ceil() * scene.dt;
    }
    after
}

/// The plate's height and velocity at `t` (τ), reduced.
fn plate_at(scene: &Scene, t: f64) -> (f64, f64) {
    let ts = scene.scales.time_to_si(t);
    (
        scene.scales.length_to_red(scene.drive.z(ts)),
        scene.scales.velocity_to_red(scene.drive.v(ts)),
    )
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

    /// A run in chunks between looks at the stop flag is bit-identical to one run, and a stop
    /// that turns true ends the preparation with `Interrupted`.
    #[test]
    fn chunked_runs_are_bit_identical_and_stoppable() {
        let scene = SceneFile::from_toml(KINK_TEST).unwrap().resolve().unwrap();
        let settled = settle(&scene, &|| false).unwrap();
        let mut one = driven(&scene, settled.clone(), 0.0).unwrap();
        let mut chunked = driven(&scene, settled, 0.0).unwrap();
        let n = 2 * STOP_CHUNK + 17;
        one.run_steps(n).unwrap();
        let t = chunked.time + n as f64 * chunked.config.dt;
        run_to(&mut chunked, t, &|| false).unwrap();
        assert_eq!(one.steps, chunked.steps);
        assert_eq!(one.particles().pos, chunked.particles().pos);
        assert_eq!(one.particles().vel, chunked.particles().vel);
        let asked = std::cell::Cell::new(0);
        let stop = || {
            asked.set(asked.get() + 1);
            asked.get() > 3
        };
        assert!(matches!(
            prepare_until(&scene, &stop),
            Err(SceneError::Interrupted)
        ));
    }

    /// A settled deposit reused (through its file bytes) gives the same prepared world, bit for
    /// bit, as settling; its key is the same for another a_max and f (the settling does not
    /// read them) and differs for another seed; a deposit of another key or cut short is
    /// refused.
    #[test]
    fn a_reused_deposit_prepares_the_same_world() {
        let text = KINK_TEST
            .replace("seed = true", "seed = false")
            .replace("f2_cycles = 16", "f2_cycles = 1");
        let scene = SceneFile::from_toml(&text).unwrap().resolve().unwrap();
        let (fresh, prep, deposit) = prepare_from(&scene, &|| false, None).unwrap();
        assert!(!prep.deposit_reused);
        let key = deposit_key(&scene);
        let bytes = crate::scene::deposit::to_bytes(key, &deposit);
        let back = crate::scene::deposit::from_bytes(key, &bytes).unwrap();
        let (reused, prep2, _) = prepare_from(&scene, &|| false, Some(back)).unwrap();
        assert!(prep2.deposit_reused);
        assert_eq!(fresh.steps, reused.steps);
        assert_eq!(fresh.time.to_bits(), reused.time.to_bits());
        assert_eq!(fresh.particles().pos, reused.particles().pos);
        assert_eq!(fresh.particles().vel, reused.particles().vel);
        assert_eq!(fresh.particles().omega, reused.particles().omega);

        let other_drive = text.replace("a_max_g = 5.2", "a_max_g = 4.9\nfrequency_hz = 52");
        let other_drive = other_drive.replace("frequency_hz = 69\n", "");
        let other = SceneFile::from_toml(&other_drive)
            .unwrap()
            .resolve()
            .unwrap();
        assert_eq!(deposit_key(&other), key);
        let seeded = text.replace("name = \"kink-test\"", "name = \"kink-test\"\nseed = 7");
        let other_seed = SceneFile::from_toml(&seeded).unwrap().resolve().unwrap();
        assert_ne!(deposit_key(&other_seed), key);
        use crate::scene::deposit::{DepositError, from_bytes};
        assert!(matches!(
            from_bytes(key ^ 1, &bytes),
            Err(DepositError::OtherKey { .. })
        ));
        assert!(matches!(
            from_bytes(key, &bytes[..bytes.len() - 8]),
            Err(DepositError::Corrupt(_))
        ));
    }

    /// The composition instant puts the plate at the same height one period apart for any
    /// constant Δφ (the old whole-2T instant missed by 2rA·|sin Δφ|), and is the whole 2T
    /// itself at Δφ = 0.
    #[test]
    fn composition_instant_matches_the_plate_one_period_apart() {
        for (k, dphi) in [0.0, 1.0, 2.0944, 4.18879, 5.23599].into_iter().enumerate() {
            let text = KINK_TEST.replace(
                "a_max_g = 5.2",
                &format!("a_max_g = 5.0\nsub_ratio = 0.1\ndphi = \"const:{dphi}\""),
            );
            let scene = SceneFile::from_toml(&text).unwrap().resolve().unwrap();
            let period = scene.period();
            let after = 8.0 * period;
            let t0 = composition_instant(&scene, after);
            assert!(t0 >= after && t0 < after + period, "Δφ = {dphi}: t0 = {t0}");
            let (z0, _) = plate_at(&scene, t0);
            let (z1, _) = plate_at(&scene, t0 + period);
            // Snapping to a step moves the subharmonic term by at most r·V_max·dt at each end.
            let v = scene.scales.velocity_to_red(scene.drive.v_max_m_s());
            assert!(
                (z1 - z0).abs() <= v * scene.dt,
                "Δφ = {dphi}: plate {z0} vs {z1} σ"
            );
            if k == 0 {
                assert_eq!(t0, after);
            } else {
                let (zw0, _) = plate_at(&scene, after);
                let (zw1, _) = plate_at(&scene, after + period);
                assert!(
                    (zw1 - zw0).abs() > 0.01,
                    "Δφ = {dphi}: the old instant was fine?"
                );
            }
        }
    }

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
            w.particles().len(),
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
            run_to(&mut w, next, &|| false).unwrap();
            next += period;
            let mut layer = crate::render::Spheres::default();
            for (i, p) in w.particles().pos.iter().enumerate() {
                layer.push(
                    i as u64,
                    0,
                    [
                        s.length_to_si(p.x),
                        s.length_to_si(p.y.rem_euclid(scene.ly)),
                        s.length_to_si(p.z),
                    ],
                    s.length_to_si(w.particles().radius[i]),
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
