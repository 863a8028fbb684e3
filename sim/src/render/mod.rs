//! The renderer: synthetic top-view camera frames of a granular layer with exact ground truth
//! (docs/physics.md, "Conventions" for the pixel convention, §3 for the files).
//!
//! Stages of one frame:
//! 1. [`raster::draw`]: depth buffer of the small grains (supersampled), shading by a low light
//!    at finite distance with occlusion from the depth map ([`look`]), then the large grains
//!    composited with an anti-aliased edge that keeps their drawn centre exact;
//! 2. [`sensor::expose`]: PSF blur, vignetting, shot and read noise, gain and offset, 8/16 bits;
//! 3. truth: every large grain with at least half its disk visible ([`TruthGrain`]).
//!
//! Only what the camera sees is drawn: grains below the top of the layer are hidden by the depth
//! buffer. Units: m and the lab frame in, px out.

pub mod camera;
pub mod look;
pub mod raster;
pub mod sensor;
pub mod shadow;

pub use camera::Camera;
pub use look::{Look, SpeciesLook};
pub use raster::{Drawn, Radiance, Spheres, draw};
pub use sensor::{Frame, Sensor, expose};

/// Errors of the renderer, each naming the value and what is allowed.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RenderError {
    /// A camera setting is out of range.
    #[error("camera: {0}")]
    BadCamera(String),
    /// A sensor setting is out of range.
    #[error("sensor: {0}")]
    BadSensor(String),
    /// A species index has no look.
    #[error("species {species} has no entry in the look's species list ({count} entries)")]
    NoLook {
        /// The species index.
        species: usize,
        /// How many looks there are.
        count: usize,
    },
}

/// A large grain of the truth: the file row `frame, id, x, y, radius, species` (px).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthGrain {
    /// Grain id.
    pub id: u64,
    /// Column of the centre (px).
    pub x: f64,
    /// Row of the centre (px).
    pub y: f64,
    /// Radius (px).
    pub radius: f64,
    /// Species index.
    pub species: usize,
}

/// The least visible fraction of a disk for a grain to count as seen (docs/file-formats.md: half).
pub const MIN_VISIBLE: f64 = 0.5;

/// One rendered frame and its truth.
#[derive(Debug, Clone, PartialEq)]
pub struct Rendered {
    /// The counts.
    pub frame: Frame,
    /// The large grains seen.
    pub truth: Vec<TruthGrain>,
}

/// Renders one frame of `layer` (small grains) and `large` (the tracked grains).
pub fn render_frame(
    camera: &Camera,
    look: &Look,
    sensor: &Sensor,
    spheres: (&Spheres, &Spheres),
    supersample: usize,
    noise_seed: u64,
) -> Result<Rendered, RenderError> {
    sensor.validate()?;
    let (layer, large) = spheres;
    for &s in layer.species.iter().chain(&large.species) {
        if s >= look.species.len() {
            return Err(RenderError::NoLook {
                species: s,
                count: look.species.len(),
            });
        }
    }
    let (radiance, drawn) = draw(camera, look, layer, large, supersample);
    let frame = expose(&radiance, sensor, noise_seed);
    let truth = drawn
        .iter()
        .filter(|d| d.visible >= MIN_VISIBLE)
        .map(|d| TruthGrain {
            id: large.id[d.index],
            x: d.x_px,
            y: d.y_px,
            radius: d.r_px,
            species: large.species[d.index],
        })
        .collect();
    Ok(Rendered { frame, truth })
}
