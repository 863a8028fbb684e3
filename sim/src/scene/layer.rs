//! The engine's layer scenes (`bench-layer`, `paper-fig2`, `bench-mini`) for `kinkseg bench dem`,
//! `kinkseg validate` and the engine benches: a monodisperse layer in a box with sidewalls at
//! x = 0, Lx, periodic y, on a plate driven by [`crate::drive`]; plus packing, settling and a
//! plain-text format for settled starts. `bench-layer` and `paper-fig2` are read from the same
//! scene files as `kinkseg simulate --scene NAME` ([`super::builtin`]): one definition each.
//! SI in the scene's fields that say so, reduced units everywhere else.
//!
//! The settled start is made by [`LayerScene::settle`]: grains on a loose lattice (spacing 1.1 σ,
//! seeded jitter) fall onto the plate at rest at z_p(0) with a soft, strongly damped settling
//! material (t_c = 0.02 τ, e = 0.3) until their kinetic energy is below 10⁻⁵ mgσ per grain.
//! The driven run then starts every grain with the plate's velocity v_p(0) (a co-moving start).
//! `paper-fig2` is the paper's box (12,800 grains, 160 σ × 10 σ, depth 8, a_max = 5.2 g at
//! 69 Hz, the paper's e(v) rule, γ_t = γ_n) without its kink: the bench runs the flat layer.

use std::fmt::Write as _;

use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};

use super::{Scene, SceneFile};
use crate::dem::{
    CoeffTable, DemError, ForceScheme, Material, Particles, Plate, Restitution, Species, World,
    WorldConfig,
};
use crate::drive::{DphiProgram, PlateDrive, Strength};
use crate::units::Scales;

/// A built-in layer scene.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerScene {
    /// Name (`--scene NAME`).
    pub name: &'static str,
    /// Box length Lx (σ), sidewalls at 0 and Lx.
    pub lx: f64,
    /// Periodic width Ly (σ).
    pub ly: f64,
    /// Layer depth N σ²/(Lx Ly) (grains).
    pub depth: f64,
    /// Drive frequency f (Hz).
    pub frequency_hz: f64,
    /// Peak acceleration a_max (g).
    pub a_max_g: f64,
    /// Subharmonic ratio r.
    pub sub_ratio: f64,
    /// σ (m).
    pub sigma_m: f64,
    /// Grain density (kg/m³).
    pub density_kg_m3: f64,
    /// Contact material (grain-grain and grain-wall).
    pub material: Material,
    /// Time step (τ).
    pub dt: f64,
    /// Master seed (packing jitter).
    pub seed: u64,
}

/// The benchmark material: constant e = 0.7, μ = 0.5, t_c = 0.005 τ, k_t = 2/7 k_n,
/// γ_t = γ_n/2 (LAMMPS's default).
pub const BENCH_MATERIAL: Material = Material {
    t_c: 5e-3,
    restitution: Restitution::Constant(0.7),
    mu: 0.5,
    kt_ratio: 2.0 / 7.0,
    gamma_t_ratio: 0.5,
};

/// Names of the built-in scenes.
pub const BUILTIN: [&str; 3] = ["bench-layer", "paper-fig2", "bench-mini"];

/// A built-in scene by name: `bench-layer` and `paper-fig2` from their scene files,
/// `bench-mini` (12 σ × 4 σ, depth 2, for tests) from `bench-layer`.
pub fn builtin(name: &str) -> Option<LayerScene> {
    let from_file = |n: &'static str| {
        let b = super::builtin::dem(n).expect("a built-in scene file");
        let file = SceneFile::from_toml(b.toml).expect("the built-in scene file parses");
        let scene = file.resolve().expect("the built-in scene resolves");
        LayerScene::from_scene(n, &scene)
    };
    match name {
        "bench-layer" => Some(from_file("bench-layer")),
        "paper-fig2" => Some(from_file("paper-fig2")),
        "bench-mini" => Some(LayerScene {
            name: "bench-mini",
            lx: 12.0,
            ly: 4.0,
            depth: 2.0,
            ..from_file("bench-layer")
        }),
        _ => None,
    }
}

/// The settling material: soft and strongly damped (t_c = 0.02 τ, e = 0.3, μ = 0.5).
pub const SETTLE_MATERIAL: Material = Material {
    t_c: 0.02,
    restitution: Restitution::Constant(0.3),
    mu: 0.5,
    kt_ratio: 2.0 / 7.0,
    gamma_t_ratio: 1.0,
};

impl LayerScene {
    /// The flat layer of a resolved scene file (its kink, large grains and outputs left out;
    /// a_max from the file's `a_max_g`, 0 when the file gives the drive another way).
    pub fn from_scene(name: &'static str, scene: &Scene) -> Self {
        let f = &scene.file;
        LayerScene {
            name,
            lx: scene.lx,
            ly: scene.ly,
            depth: f.layer.depth,
            frequency_hz: f.drive.frequency_hz,
            a_max_g: f.drive.a_max_g.unwrap_or(0.0),
            sub_ratio: f.drive.sub_ratio,
            sigma_m: f.layer.sigma_m,
            density_kg_m3: f.layer.density_kg_m3,
            material: scene.material,
            dt: scene.dt,
            seed: f.seed,
        }
    }

    /// Number of grains, depth · Lx · Ly.
    pub fn grains(&self) -> usize {
        (self.depth * self.lx * self.ly).round() as usize
    }

    /// The unit conversion of the scene.
    pub fn scales(&self) -> Scales {
        Scales::from_grain(self.sigma_m, self.density_kg_m3)
    }

    /// The plate drive (SI), Δφ = 0.
    pub fn drive(&self) -> Result<PlateDrive, DemError> {
        Ok(PlateDrive::new(
            self.frequency_hz,
            Strength::AMaxG(self.a_max_g),
            self.sub_ratio,
            DphiProgram::Const { phi_rad: 0.0 },
        )?)
    }

    /// Steps per drive cycle T = 1/f.
    pub fn steps_per_cycle(&self) -> f64 {
        self.scales().time_to_red(1.0 / self.frequency_hz) / self.dt
    }

    /// Grains on a loose lattice (spacing 1.1 σ, seeded jitter 0.02 σ) above z = `z0`.
    pub fn pack(&self, z0: f64) -> Particles {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        let s = 1.1;
        let nx = ((self.lx - 1.1) / s).floor() as usize + 1;
        let ny = (self.ly / s).floor() as usize;
        let dy = self.ly / ny as f64;
        let mut p = Particles::new();
        let n = self.grains();
        for k in 0..n {
            let (ix, iy, iz) = (k % nx, (k / nx) % ny, k / (nx * ny));
            let jit = |r: &mut rand_chacha::ChaCha8Rng| r.random_range(-0.02..0.02);
            let x = 0.55 + ix as f64 * s + jit(&mut rng);
            let y = (iy as f64 + 0.5) * dy + jit(&mut rng);
            let z = z0 + 0.55 + iz as f64 * s;
            p.push(&Species::UNIT, 0, Vector3::new(x, y, z), Vector3::zeros());
        }
        p
    }

    /// A compressed start for checks that need every grain to carry several contacts from the
    /// first step: a simple cubic lattice of spacing 0.995 σ (1 σ across y) with seeded jitter
    /// of ±0.003 σ and velocities in ±1 √(gσ); overlaps ≲ 0.01 σ, so the layer springs apart
    /// chaotically.
    pub fn pack_compressed(&self, z0: f64) -> Particles {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed ^ 0x9e37_79b9);
        let s = 0.995;
        let nx = ((self.lx - 1.0) / s).floor() as usize + 1;
        let ny = self.ly.round() as usize;
        let mut p = Particles::new();
        for k in 0..self.grains() {
            let (ix, iy, iz) = (k % nx, (k / nx) % ny, k / (nx * ny));
            let mut jit = || rng.random_range(-0.003..0.003);
            let x = Vector3::new(
                0.5 + ix as f64 * s + jit(),
                (iy as f64 + 0.5) * (self.ly / ny as f64) + jit(),
                z0 + 0.5 + iz as f64 * s + jit(),
            );
            let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
            p.push(&Species::UNIT, 0, x, v);
        }
        p
    }

    /// The settled start: packed, then relaxed on the plate at rest at z_p(0) (module docs).
    pub fn settle(&self) -> Result<Particles, DemError> {
        let z0 = self.scales().length_to_red(self.drive()?.z(0.0));
        let species = vec![Species::UNIT];
        let coeffs = CoeffTable::uniform(&species, &SETTLE_MATERIAL);
        let config = WorldConfig {
            dt: SETTLE_MATERIAL.t_c / 40.0,
            ly: self.ly,
            sidewalls: Some(self.lx),
            ..WorldConfig::DEFAULT
        };
        let mut w = World::new(
            self.pack(z0),
            species,
            coeffs,
            config,
            Plate::Static { z: z0 },
        )?;
        let per_tau = (1.0 / config.dt).round() as u64;
        for tau in 0..200 {
            w.run_steps(per_tau)?;
            let ke = w.particles().kinetic_energy() / w.particles().len() as f64;
            if tau >= 5 && ke < 1e-5 {
                break;
            }
        }
        let mut p = w.into_particles();
        for i in 0..p.len() {
            p.vel[i] = Vector3::zeros();
            p.omega[i] = Vector3::zeros();
            p.force[i] = Vector3::zeros();
            p.torque[i] = Vector3::zeros();
        }
        Ok(p)
    }

    /// The driven world from a settled start: every grain given the plate's v_p(0), the
    /// scene's material, dt and drive, on the current rayon pool's threads.
    pub fn driven_world(&self, settled: Particles, scheme: ForceScheme) -> Result<World, DemError> {
        let drive = self.drive()?;
        let scales = self.scales();
        let v0 = scales.velocity_to_red(drive.v(0.0));
        let mut p = settled;
        for v in &mut p.vel {
            *v = Vector3::new(0.0, 0.0, v0);
        }
        let species = vec![Species::UNIT];
        let coeffs = CoeffTable::uniform(&species, &self.material);
        let config = WorldConfig {
            dt: self.dt,
            ly: self.ly,
            sidewalls: Some(self.lx),
            scheme,
            ..WorldConfig::DEFAULT
        };
        World::new(p, species, coeffs, config, Plate::Driven { drive, scales })
    }
}

/// Writes positions of a settled start as text: a `#` header naming the scene and the count,
/// then `x y z` per grain (σ, shortest round-trip decimal).
pub fn start_to_text(scene: &LayerScene, p: &Particles) -> String {
    let mut s = format!(
        "# kinkseg settled start v1 scene={} grains={} (x y z in σ)\n",
        scene.name,
        p.len()
    );
    for x in &p.pos {
        let _ = writeln!(s, "{} {} {}", x.x, x.y, x.z);
    }
    s
}

/// Reads [`start_to_text`]'s format back into unit grains at rest; `None` if malformed or the
/// count does not match the scene.
pub fn start_from_text(scene: &LayerScene, text: &str) -> Option<Particles> {
    let mut lines = text.lines();
    let head = lines.next()?;
    if !head.starts_with("# kinkseg settled start v1")
        || !head.contains(&format!("scene={} ", scene.name))
    {
        return None;
    }
    let mut p = Particles::new();
    for l in lines {
        let v: Vec<f64> = l
            .split_whitespace()
            .map(|t| t.parse().ok())
            .collect::<Option<_>>()?;
        if v.len() != 3 {
            return None;
        }
        p.push(
            &Species::UNIT,
            0,
            Vector3::new(v[0], v[1], v[2]),
            Vector3::zeros(),
        );
    }
    (p.len() == scene.grains()).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `bench-layer` read from its scene file is the engine benchmark it always was (the
    /// benchmark figures in docs/benchmarks.md are of this layer).
    #[test]
    fn bench_layer_from_its_file_is_the_benchmark_layer() {
        let s = builtin("bench-layer").unwrap();
        assert_eq!(
            (s.lx, s.ly, s.depth, s.frequency_hz, s.a_max_g, s.sub_ratio),
            (40.0, 10.0, 8.0, 70.0, 5.0, 0.0)
        );
        assert_eq!((s.sigma_m, s.density_kg_m3, s.seed), (165e-6, 8300.0, 1));
        assert_eq!(s.material, BENCH_MATERIAL);
        assert!((s.dt - 1e-4).abs() < 1e-18, "{}", s.dt);
        assert_eq!(s.grains(), 3200);
        // paper-fig2: the paper's box and drive, as `simulate --scene paper-fig2` runs it.
        let p = builtin("paper-fig2").unwrap();
        assert_eq!((p.lx, p.ly, p.depth), (160.0, 10.0, 8.0));
        assert_eq!((p.frequency_hz, p.a_max_g, p.sub_ratio), (69.0, 5.2, 0.0));
        assert_eq!(p.material, Material::PAPER);
        assert_eq!(p.grains(), 12_800);
        assert_eq!(builtin("bench-mini").unwrap().grains(), 96);
        assert!(builtin("nope").is_none());
    }
}
