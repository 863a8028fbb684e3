//! The frames of `kinkseg tradeoff track`: two kinematic scenes rendered noiselessly once per
//! pixel scale, then exposed with each blur and noise level, with exact truth.
//!
//! - **isolated**: 16 large glass grains spread over an 80 σ × 60 σ box of bronze (no drift
//!   towards the kink), for the localisation error and the Cramér–Rao bound; each frame is also
//!   drawn with every large grain moved by ±h along x and y, for ∂μ/∂x₀ and ∂μ/∂y₀;
//! - **raft**: 50 large grains started inside the trapping zone of a still kink in the same
//!   box, packed into a raft of touching grains (the `kin-raft` scene, smaller), for the recall
//!   in rafts and the cost of locate + link.
//!
//! The noise model is the one the bound assumes: additive white Gaussian noise of a given
//! standard deviation in counts (the sensor's read noise, shot noise off, no vignetting), then
//! the 8-bit sensor's rounding and clipping. Units: px, ADU; scenes in m.

use kinkseg_sim::kinematic::{KinematicRun, KinematicScene};
use kinkseg_sim::render::sensor::blur;
use kinkseg_sim::render::{Camera, Drawn, Look, Radiance, Sensor, Spheres, draw, expose};
use rayon::prelude::*;

/// Run frames between two study frames (the grains move, the layer is drawn anew).
pub const FRAME_STRIDE: usize = 5;
/// The shift of the large grains for the derivative images (px).
pub const SHIFT_PX: f64 = 0.05;
/// Supersampling of the small grains (the scenes' own).
pub const SUPERSAMPLE: usize = 2;

/// Which of the two scenes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Isolated grains.
    Isolated,
    /// A raft at a still kink.
    Raft,
}

/// One of the study's scenes at one pixel scale, its grains run over every frame.
pub struct StudyScene {
    /// The scene's run (large-grain positions per frame).
    pub run: KinematicRun,
    /// The camera framing the box.
    pub camera: Camera,
    /// The look (the lab's).
    pub look: Look,
    /// The run frames used.
    pub frames: Vec<usize>,
}

/// The scene of `kind` at `px_per_sigma`, with `frames` study frames.
pub fn scene(kind: Kind, px_per_sigma: f64, frames: usize) -> anyhow::Result<StudyScene> {
    let name = match kind {
        Kind::Isolated => "kin-still",
        Kind::Raft => "kin-raft",
    };
    let text = crate::io::scenes::kinematic(name)
        .map(|s| s.toml)
        .ok_or_else(|| anyhow::anyhow!("built-in scene {name} missing"))?;
    let mut s = KinematicScene::from_toml(text)?;
    let sigma = s.layer.sigma_m;
    s.lx_m = 80.0 * sigma;
    s.ly_m = 60.0 * sigma;
    s.kink.program = kinkseg_sim::kinematic::kink::KinkProgram::Still { x0_m: 40.0 * sigma };
    match kind {
        Kind::Isolated => {
            s.large.count = 16;
            s.large.start = "uniform".into();
            s.large.motion.drift_m_s = 0.0;
            s.large.motion.zone_diffusion_factor = 1.0;
        }
        Kind::Raft => s.large.count = 50,
    }
    s.frames = frames.max(1) * FRAME_STRIDE;
    s.camera.px_per_sigma = px_per_sigma;
    s.camera.supersample = SUPERSAMPLE;
    s.validate()?;
    let run = s.run()?;
    Ok(StudyScene {
        camera: s.camera(),
        look: s.look(),
        run,
        frames: (0..frames).map(|j| j * FRAME_STRIDE).collect(),
    })
}

/// One study frame drawn without noise.
pub struct DrawnFrame {
    /// The radiance.
    pub base: Radiance,
    /// The large grains as drawn (px), including those partly out of frame.
    pub grains: Vec<Drawn>,
    /// The radiance with every large grain moved by +h, −h along x, then +h, −h along y
    /// (h = [`SHIFT_PX`]), when asked for.
    pub shifted: Option<[Radiance; 4]>,
}

fn moved(large: &Spheres, dx_m: f64, dy_m: f64) -> Spheres {
    let mut s = large.clone();
    s.x.iter_mut().for_each(|x| *x += dx_m);
    s.y.iter_mut().for_each(|y| *y += dy_m);
    s
}

/// Draws every study frame of `sc` (in parallel); with `shifts`, also the four moved copies.
pub fn draw_all(sc: &StudyScene, shifts: bool) -> Vec<DrawnFrame> {
    sc.frames
        .par_iter()
        .map(|&k| {
            let (layer, large) = sc.run.spheres(k);
            let (base, grains) = draw(&sc.camera, &sc.look, &layer, &large, SUPERSAMPLE);
            let h = SHIFT_PX * sc.camera.m_per_px;
            let shifted = shifts.then(|| {
                [(h, 0.0), (-h, 0.0), (0.0, h), (0.0, -h)].map(|(dx, dy)| {
                    let g = moved(&large, dx, dy);
                    draw(&sc.camera, &sc.look, &layer, &g, SUPERSAMPLE).0
                })
            });
            DrawnFrame {
                base,
                grains,
                shifted,
            }
        })
        .collect()
}

/// The study's sensor: the lab's 8-bit camera with a Gaussian PSF of `blur_px`, additive white
/// Gaussian noise of `noise_adu` (ADU rms), no shot noise, no vignetting.
pub fn sensor(blur_px: f64, noise_adu: f64) -> Sensor {
    let lab = Sensor::lab_8bit();
    Sensor {
        psf_sigma_px: blur_px,
        vignetting: 0.0,
        shot_noise: false,
        read_noise_e: noise_adu / lab.gain_adu_per_e,
        ..lab
    }
}

/// The noiseless mean counts of `rad` through `sensor` (blur, gain, offset, clipping at 0 and
/// full scale; no rounding): μ of the bound.
pub fn mean_counts(rad: &Radiance, sensor: &Sensor) -> Vec<f64> {
    let b = blur(rad, sensor.psf_sigma_px);
    let k = sensor.gain_adu_per_e * sensor.electrons_per_unit;
    b.data
        .iter()
        .map(|&i| (sensor.offset_adu + k * i.max(0.0)).clamp(0.0, sensor.max_count()))
        .collect()
}

/// A noisy exposure of `rad` as a tracker frame numbered `number`.
pub fn exposure(
    rad: &Radiance,
    sensor: &Sensor,
    seed: u64,
    number: usize,
) -> kinkseg_tracking::Frame {
    let f = expose(rad, sensor, seed);
    kinkseg_tracking::Frame::new(
        number,
        f.width,
        f.height,
        sensor.max_count() as f32,
        f.data.iter().map(|&v| f32::from(v)).collect(),
    )
}

/// The grain–background contrast (ADU) of noiseless frames through `sensor`: the median count of
/// the layer (pixels farther than r + 3 px from every large grain) minus the median count
/// inside 0.6 r of the grains' centres (glass is dark on bronze).
pub fn contrast(frames: &[DrawnFrame], sensor: &Sensor) -> f64 {
    let (mut layer, mut grain) = (Vec::new(), Vec::new());
    for f in frames {
        let mu = mean_counts(&f.base, sensor);
        let w = f.base.width;
        for (i, &v) in mu.iter().enumerate() {
            let (c, r) = ((i % w) as f64, (i / w) as f64);
            let mut near = f64::INFINITY;
            let mut inside = false;
            for g in &f.grains {
                let d = ((c - g.x_px).powi(2) + (r - g.y_px).powi(2)).sqrt();
                near = near.min(d - g.r_px);
                inside |= d < 0.6 * g.r_px;
            }
            if inside {
                grain.push(v);
            } else if near > 3.0 {
                layer.push(v);
            }
        }
    }
    median(&mut layer) - median(&mut grain)
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The truth of a drawn frame: grains with at least half their disk visible (as the renderer's
/// `truth_particles.csv`), as (x, y) px, with their index into `grains`.
pub fn truth(f: &DrawnFrame) -> Vec<(usize, f64, f64)> {
    f.grains
        .iter()
        .enumerate()
        .filter(|(_, g)| g.visible >= kinkseg_sim::render::MIN_VISIBLE)
        .map(|(i, g)| (i, g.x_px, g.y_px))
        .collect()
}

/// Whether grain `i` of `f` is isolated: no other large grain's centre within `clearance` px,
/// and its centre `margin` px or more inside the frame.
pub fn isolated(f: &DrawnFrame, i: usize, clearance: f64, margin: f64) -> bool {
    let g = &f.grains[i];
    let (w, h) = (f.base.width as f64, f.base.height as f64);
    let inside = g.x_px >= margin
        && g.y_px >= margin
        && g.x_px <= w - 1.0 - margin
        && g.y_px <= h - 1.0 - margin;
    inside
        && f.grains.iter().enumerate().all(|(j, o)| {
            j == i || (o.x_px - g.x_px).powi(2) + (o.y_px - g.y_px).powi(2) > clearance.powi(2)
        })
}

/// Whether grain `i` of `f` is in a raft: another large grain's centre within 1.1 diameters.
pub fn in_raft(f: &DrawnFrame, i: usize) -> bool {
    let g = &f.grains[i];
    let reach = 1.1 * 2.0 * g.r_px;
    f.grains.iter().enumerate().any(|(j, o)| {
        j != i && (o.x_px - g.x_px).powi(2) + (o.y_px - g.y_px).powi(2) < reach * reach
    })
}
