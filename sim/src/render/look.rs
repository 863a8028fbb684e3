//! What the grains look like and how they are lit: per-species albedo and gloss, and a light at
//! finite distance, low over the layer.
//!
//! Why two flat f/2 domains differ in brightness at a given strobe phase (directional light
//! alone shades only slopes), in the order of their weight here:
//! 1. **dilation**: the domain in flight is looser; gaps between the top grains show grains
//!    lower down, which the neighbours shadow (ambient occlusion: light falls with the depth
//!    below the local top over ±1 σ, the top taken from heights clipped at the local mean + σ
//!    so that a few grains thrown high do not shadow a square; scale
//!    [`Look::occlusion_depth_m`]): a looser layer has a darker, coarser texture;
//! 2. **the slope at the kink** (Lambert shading of the grains' normals) and the dilated
//!    down-flow there; optionally ([`Look::cast_shadows`]) the shadows the surface casts under
//!    the low light ([`crate::render::shadow`]);
//! 3. **a light at finite distance**: irradiance ∝ cos(incidence) / distance², so the higher
//!    domain is lit slightly more (a fraction 2Δz·sin(elevation)/distance).
//!
//! How large the contrast is depends on the strobe phase, as in the lab, where one picks the
//! phase that shows the domains best. Measured on a kinked layer at 5.2 g, 69 Hz (the test
//! `scene::prepare::tests::dem_frames_show_the_kink`): the landed, compact domain is 15–20 %
//! brighter than the flying one between 0.2 T and 0.45 T after the fundamental's upward zero
//! crossing, under 5 % near 0 T; the DEM scenes therefore strobe at 0.35 T (2.2 rad).

use serde::{Deserialize, Serialize};

/// The appearance of one species.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpeciesLook {
    /// Diffuse albedo (0…1): bronze ≈ 0.8, black glass ≈ 0.06.
    pub albedo: f64,
    /// Peak of the specular highlight relative to full white (0 for matte grains; glass ≈ 3,
    /// saturating the sensor as real highlights do).
    pub specular: f64,
    /// Blinn-Phong exponent of the highlight (larger: smaller spot).
    pub shininess: f64,
    /// Relative spread (0…1) of albedo between grains, the "grainy" texture of bronze.
    pub albedo_spread: f64,
}

impl SpeciesLook {
    /// 165 µm bronze: bright, slightly varied, matte.
    pub fn bronze() -> Self {
        Self {
            albedo: 0.8,
            specular: 0.0,
            shininess: 1.0,
            albedo_spread: 0.15,
        }
    }
    /// 650 µm black glass: dark with a small bright highlight.
    pub fn black_glass() -> Self {
        Self {
            albedo: 0.06,
            specular: 3.0,
            shininess: 200.0,
            albedo_spread: 0.0,
        }
    }
}

/// Lighting and appearance of the whole scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Look {
    /// Azimuth of the light in image axes (rad): 0 lights from +x (the right), π/2 from +y (below).
    pub light_azimuth_rad: f64,
    /// Elevation of the light above the layer (rad); low angles (≈ 20°) as in the lab.
    pub light_elevation_rad: f64,
    /// Distance of the light from the centre of the field of view (m).
    pub light_distance_m: f64,
    /// Ambient (sky) light relative to the direct light (0…1).
    pub ambient: f64,
    /// Depth below the local top over which a grain's light falls by 1/e (m).
    pub occlusion_depth_m: f64,
    /// Whether the surface casts shadows under the direct light ([`crate::render::shadow`]):
    /// what makes a step between two f/2 domains, the kink, visible.
    /// Off by default: on DEM frames of a kinked layer it darkens both domains alike and does
    /// not raise their contrast (measured in `scene::prepare`'s `dem_frames_show_the_kink`).
    #[serde(default)]
    pub cast_shadows: bool,
    /// Width of a shadow's soft edge in height (m): the light's finite size.
    #[serde(default)]
    pub shadow_penumbra_m: f64,
    /// Appearance per species index.
    pub species: Vec<SpeciesLook>,
}

impl Look {
    /// The lab's look for bronze (species 0) and black glass (species 1), grains of diameter
    /// `sigma_m` (m), light 20° high from the upper left, 0.3 m away.
    pub fn lab(sigma_m: f64) -> Self {
        Self {
            light_azimuth_rad: -2.3,
            light_elevation_rad: 20f64.to_radians(),
            light_distance_m: 0.3,
            ambient: 0.25,
            occlusion_depth_m: 0.5 * sigma_m,
            cast_shadows: false,
            shadow_penumbra_m: 0.25 * sigma_m,
            species: vec![SpeciesLook::bronze(), SpeciesLook::black_glass()],
        }
    }
}
