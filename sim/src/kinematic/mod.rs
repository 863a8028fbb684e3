//! Kinematic scenes: cheap synthetic experiments without DEM, for large tracker tests and fast
//! fixtures. Large grains diffuse far from a kink line x_k(y, t), drift towards it inside a
//! trapping zone, pack at the kink into a raft of touching grains, and leak out when the kink
//! moves faster than the leak speed; the kink follows a program ([`kink::KinkProgram`]); the
//! bronze layer is synthesised per frame ([`layer`]).
//!
//! What this model leaves out (and DEM frames have; measured by `kinkseg tradeoff kinematic`):
//! grains in flight at the strobe phase, the real convection rolls' paths, partial burial of
//! large grains (43 % of them partly buried in the demo's DEM frames), the f/2 domains swapping
//! brightness every period, and the surface's renewal: a DEM layer's texture decorrelates from
//! one strobe to the next (correlation −0.01 one T apart) where this one keeps 0.4.
//!
//! Units: SI (m, s) in the scene file and here; the renderer turns them into px.

pub mod grains;
pub mod kink;
pub mod layer;

use serde::{Deserialize, Serialize};

use crate::render::{Camera, Look, Sensor, Spheres};
use grains::{Bounds, Grains, Motion};
use kink::{KinkLine, KinkProgram};
use layer::Domains;

/// Errors of a kinematic scene, naming the field and what is allowed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum KinematicError {
    /// The scene file does not parse or has an unknown key.
    #[error("kinematic scene: {0}")]
    Parse(String),
    /// A field is out of range.
    #[error("kinematic scene field `{field}`: {reason}")]
    Field {
        /// The field, dotted (`large.count`).
        field: String,
        /// What is wrong and what is allowed.
        reason: String,
    },
}

/// The large grains of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LargeGrains {
    /// How many.
    pub count: usize,
    /// Diameter (m).
    pub diameter_m: f64,
    /// Their species index (into the look).
    pub species: usize,
    /// Where they start: `uniform` over the box, or `zone` (inside the trapping zone).
    pub start: String,
    /// How they move.
    pub motion: Motion,
}

/// The kink of a scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinkSpec {
    /// Amplitude of the kink line's waviness along y (m), one wavelength across the box.
    pub waviness_m: f64,
    /// How its centre moves.
    pub program: KinkProgram,
}

/// The camera of a scene: it frames the whole box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Pixels per small-grain diameter σ.
    pub px_per_sigma: f64,
    /// Supersampling of the small grains (samples per px along each axis).
    pub supersample: usize,
}

/// A kinematic scene, as its TOML file gives it (SI).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinematicScene {
    /// Name.
    pub name: String,
    /// What it is for.
    pub description: String,
    /// Master seed (per-purpose streams derive from it).
    pub seed: u64,
    /// Number of frames.
    pub frames: usize,
    /// Time between frames (s): 2T = 2/f for a strobe once per f/2 cycle.
    pub frame_interval_s: f64,
    /// Drive frequency f (Hz), for camera.toml.
    pub drive_frequency_hz: f64,
    /// Phase of the fundamental at exposure (rad), for camera.toml.
    pub strobe_phase_rad: f64,
    /// Which period of the f/2 cycle the strobe catches (0/1): picks the landed side.
    pub strobe_parity: u8,
    /// Box length along x (m).
    pub lx_m: f64,
    /// Box width along y (m).
    pub ly_m: f64,
    /// The two domains.
    pub layer: Domains,
    /// The large grains.
    pub large: LargeGrains,
    /// The kink.
    pub kink: KinkSpec,
    /// The camera.
    pub camera: CameraSpec,
    /// Lighting and appearance (default: [`Look::lab`]).
    #[serde(default)]
    pub look: Option<Look>,
    /// Optics and sensor (default: [`Sensor::lab_8bit`]).
    #[serde(default)]
    pub sensor: Option<Sensor>,
}

/// Stream numbers of the per-purpose random streams.
const STREAM_PLACE: u64 = 1;
const STREAM_MOTION: u64 = 2;
const STREAM_LAYER: u64 = 1 << 32;

fn field(field: &str, reason: String) -> KinematicError {
    KinematicError::Field {
        field: field.into(),
        reason,
    }
}

fn positive(name: &str, v: f64) -> Result<(), KinematicError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(field(name, format!("{v}: must be a finite number > 0")))
    }
}

impl KinematicScene {
    /// Parses a scene file's text.
    pub fn from_toml(text: &str) -> Result<Self, KinematicError> {
        let scene: Self = toml::from_str(text).map_err(|e| KinematicError::Parse(e.to_string()))?;
        scene.validate()?;
        Ok(scene)
    }

    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), KinematicError> {
        positive("lx_m", self.lx_m)?;
        positive("ly_m", self.ly_m)?;
        positive("frame_interval_s", self.frame_interval_s)?;
        positive("drive_frequency_hz", self.drive_frequency_hz)?;
        positive("layer.sigma_m", self.layer.sigma_m)?;
        positive("layer.kink_width_m", self.layer.kink_width_m)?;
        positive("large.diameter_m", self.large.diameter_m)?;
        positive("camera.px_per_sigma", self.camera.px_per_sigma)?;
        if self.frames == 0 || self.frames > 1_000_000 {
            return Err(field(
                "frames",
                format!("{}: allowed 1…1000000", self.frames),
            ));
        }
        if self.strobe_parity > 1 {
            return Err(field(
                "strobe_parity",
                format!("{}: allowed 0 or 1", self.strobe_parity),
            ));
        }
        for (name, v) in [
            ("layer.fill_landed", self.layer.fill_landed),
            ("layer.fill_flight", self.layer.fill_flight),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(field(name, format!("{v}: allowed 0…1")));
            }
        }
        if !(1..=8).contains(&self.camera.supersample) {
            return Err(field(
                "camera.supersample",
                format!("{}: allowed 1…8", self.camera.supersample),
            ));
        }
        if self.large.start != "uniform" && self.large.start != "zone" {
            return Err(field(
                "large.start",
                format!("`{}`: allowed `uniform` or `zone`", self.large.start),
            ));
        }
        let m = &self.large.motion;
        for (name, v) in [
            ("large.motion.diffusion_m2_s", m.diffusion_m2_s),
            ("large.motion.zone_half_width_m", m.zone_half_width_m),
            ("large.motion.drift_m_s", m.drift_m_s),
            ("large.motion.leak_speed_m_s", m.leak_speed_m_s),
            (
                "large.motion.zone_diffusion_factor",
                m.zone_diffusion_factor,
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(field(name, format!("{v}: must be a finite number ≥ 0")));
            }
        }
        let area = self.large.count as f64 * self.large.diameter_m.powi(2);
        if area > 0.7 * self.lx_m * self.ly_m {
            return Err(field(
                "large.count",
                format!(
                    "{} grains of {} m cannot fit in the box without overlap",
                    self.large.count, self.large.diameter_m
                ),
            ));
        }
        let look = self.look();
        if self.large.species >= look.species.len() {
            return Err(field(
                "large.species",
                format!(
                    "{}: the look has {} species",
                    self.large.species,
                    look.species.len()
                ),
            ));
        }
        self.sensor()
            .validate()
            .map_err(|e| field("sensor", e.to_string()))?;
        self.kink_line()?;
        Ok(())
    }

    /// The look in force.
    pub fn look(&self) -> Look {
        self.look
            .clone()
            .unwrap_or_else(|| Look::lab(self.layer.sigma_m))
    }

    /// The sensor in force.
    pub fn sensor(&self) -> Sensor {
        self.sensor.clone().unwrap_or_else(Sensor::lab_8bit)
    }

    /// The kink line.
    pub fn kink_line(&self) -> Result<KinkLine, KinematicError> {
        let margin = 2.0 * self.large.diameter_m;
        KinkLine::new(
            self.kink.program.clone(),
            self.kink.waviness_m,
            self.ly_m,
            [margin, self.lx_m - margin],
        )
    }

    /// The camera framing the box: pixel (0, 0) centred half a pixel inside the corner.
    pub fn camera(&self) -> Camera {
        let m_per_px = self.layer.sigma_m / self.camera.px_per_sigma;
        let w = (self.lx_m / m_per_px).round() as usize;
        let h = (self.ly_m / m_per_px).round() as usize;
        Camera::new(w, h, m_per_px, [0.5 * m_per_px, 0.5 * m_per_px]).expect("validated sizes")
    }

    fn bounds(&self) -> Bounds {
        Bounds {
            lx_m: self.lx_m,
            ly_m: self.ly_m,
        }
    }

    /// Runs the large grains' motion over every frame (sequential, seeded).
    pub fn run(&self) -> Result<KinematicRun, KinematicError> {
        self.validate()?;
        let kink = self.kink_line()?;
        let mut rng = grains::stream(self.seed, STREAM_PLACE);
        let mut g = grains::place(
            self.large.count,
            self.large.diameter_m,
            self.bounds(),
            &mut rng,
        )
        .ok_or_else(|| {
            field(
                "large.count",
                format!(
                    "could not place {} grains without overlap",
                    self.large.count
                ),
            )
        })?;
        if self.large.start == "zone" {
            // Squeeze the uniform placement into the zone, keeping y; overlaps are then removed.
            let xk = kink.centre(0.0);
            let hw = self.large.motion.zone_half_width_m;
            for x in &mut g.x {
                *x = xk + (*x / self.lx_m - 0.5) * 2.0 * hw;
            }
            let still = Motion {
                diffusion_m2_s: 0.0,
                drift_m_s: 0.0,
                ..self.large.motion.clone()
            };
            grains::advance(&mut g, &kink, &still, self.bounds(), (0.0, 0.0), &mut rng);
        }
        let mut rng = grains::stream(self.seed, STREAM_MOTION);
        let mut frames = Vec::with_capacity(self.frames);
        for k in 0..self.frames {
            if k > 0 {
                let t = (k - 1) as f64 * self.frame_interval_s;
                grains::advance(
                    &mut g,
                    &kink,
                    &self.large.motion,
                    self.bounds(),
                    (t, self.frame_interval_s),
                    &mut rng,
                );
            }
            frames.push(g.clone());
        }
        Ok(KinematicRun {
            scene: self.clone(),
            kink,
            frames,
        })
    }
}

/// The large grains of every frame of a kinematic scene, ready to render.
#[derive(Debug, Clone)]
pub struct KinematicRun {
    /// The scene.
    pub scene: KinematicScene,
    /// Its kink line.
    pub kink: KinkLine,
    /// Large-grain positions per frame (m).
    pub frames: Vec<Grains>,
}

impl KinematicRun {
    /// Time of frame `k` (s).
    pub fn time(&self, k: usize) -> f64 {
        k as f64 * self.scene.frame_interval_s
    }

    /// The small and large spheres of frame `k` (the layer synthesised from the frame's own
    /// stream, so any frame can be made alone, on any thread).
    pub fn spheres(&self, k: usize) -> (Spheres, Spheres) {
        let s = &self.scene;
        let t = self.time(k);
        let mut rng = grains::stream(s.seed, STREAM_LAYER + k as u64);
        let layer = layer::synthesise(
            &s.layer,
            &self.kink,
            (s.lx_m, s.ly_m, t),
            s.strobe_parity,
            &mut rng,
        );
        let g = &self.frames[k];
        let mut large = Spheres::default();
        for i in 0..g.x.len() {
            let h =
                layer::surface_height(&s.layer, &self.kink, (g.x[i], g.y[i], t), s.strobe_parity);
            large.push(
                i as u64,
                s.large.species,
                [g.x[i], g.y[i], h + 0.2 * g.diameter_m],
                g.diameter_m / 2.0,
            );
        }
        (layer, large)
    }

    /// The kink line of frame `k` as (y, x) points (m), one every σ along y.
    pub fn kink_points(&self, k: usize) -> Vec<(f64, f64)> {
        let s = &self.scene;
        let n = (s.ly_m / s.layer.sigma_m).ceil() as usize;
        (0..=n)
            .map(|i| {
                let y = (i as f64 * s.layer.sigma_m).min(s.ly_m);
                (y, self.kink.x_at(y, self.time(k)))
            })
            .collect()
    }
}

#[cfg(test)]
mod tests;
