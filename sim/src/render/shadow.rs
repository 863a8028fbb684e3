//! Cast shadows of the surface height map under the low-angle light (optional:
//! [`crate::render::Look::cast_shadows`]).
//!
//! At a strobe phase where one f/2 domain has landed and the other is still in flight, the two
//! flat domains differ in height by a few σ, and the kink between them is a step. A light
//! 20° above the layer throws the step's shadow over a band Δz / tan(20°) ≈ 3 Δz wide on the
//! lower domain whenever the light comes from the higher side, and lights the step's face when
//! it comes from the lower side; grains cast shadows on their neighbours too, which is the
//! coarser, darker texture of a dilated domain. Shading the spheres alone cannot show a step:
//! a sphere receives the same light whatever the slope it sits on. On DEM layers the kink is
//! spread over several σ rather than a step, and the shadows darken both domains alike
//! (measured: the domain contrast is the same with and without), so they are off by default.
//!
//! Method: for every sample of the depth buffer, march towards the light over the height map,
//! one sample a step, until the ray rises above the highest surface point; the light reaching
//! the sample is `clamp(½ − excess / penumbra, 0, 1)`, `excess` the largest height (m) by
//! which the surface stands above the ray (a soft edge of width `penumbra`: the light's finite
//! size). Samples where no grain is seen are lit. The light's direction is the look's azimuth
//! and elevation (the light is far compared with the field of view).

/// The fraction (0…1) of the direct light reaching each sample of a `w × h` height map (m,
/// `-inf` where nothing is seen) of sample pitch `m_per_sample` (m), for a light at
/// `azimuth_rad` (image axes: 0 is +x) and `elevation_rad`, with a soft edge `penumbra_m` (m).
pub fn lit_fraction(
    height: &[f32],
    (w, h): (usize, usize),
    m_per_sample: f64,
    (azimuth_rad, elevation_rad): (f64, f64),
    penumbra_m: f64,
) -> Vec<f32> {
    let top = height
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f32::NEG_INFINITY, f32::max);
    let mut lit = vec![1.0f32; height.len()];
    if !top.is_finite() || elevation_rad >= std::f64::consts::FRAC_PI_2 {
        return lit;
    }
    let top = f64::from(top);
    let rise = elevation_rad.tan() * m_per_sample; // ray height gained per step (m)
    let (dx, dy) = (azimuth_rad.cos(), azimuth_rad.sin());
    for (i, out) in lit.iter_mut().enumerate() {
        let z0 = f64::from(height[i]);
        if !z0.is_finite() {
            continue;
        }
        let (x0, y0) = ((i % w) as f64, (i / w) as f64);
        let steps = ((top - z0) / rise).ceil().max(0.0) as usize;
        let mut excess = f64::NEG_INFINITY;
        for s in 1..=steps {
            let (x, y) = (x0 + dx * s as f64, y0 + dy * s as f64);
            let (c, r) = (x.round(), y.round());
            if c < 0.0 || r < 0.0 || c >= w as f64 || r >= h as f64 {
                break; // the ray leaves the field of view: nothing seen blocks it
            }
            let zq = f64::from(height[r as usize * w + c as usize]);
            excess = excess.max(zq - (z0 + rise * s as f64));
        }
        if excess.is_finite() {
            *out = (0.5 - excess / penumbra_m).clamp(0.0, 1.0) as f32;
        }
    }
    lit
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A step of height Δz across x, light from −x at elevation e: the lower side is shadowed
    /// over Δz / tan(e) from the step and lit beyond; the upper side is lit everywhere.
    #[test]
    fn a_step_throws_a_shadow_of_length_dz_over_tan_elevation() {
        let (w, h) = (200, 3);
        let pitch = 1e-5;
        let dz = 2e-4; // 20 samples high
        // Upper domain on the left (x < 50), lower on the right: light from the left (azimuth π).
        let height: Vec<f32> = (0..w * h)
            .map(|i| if i % w < 50 { dz as f32 } else { 0.0 })
            .collect();
        let e = 20f64.to_radians();
        let lit = lit_fraction(&height, (w, h), pitch, (std::f64::consts::PI, e), 1e-6);
        let shadow = dz / e.tan() / pitch; // 54.9 samples
        for c in 0..w {
            let v = lit[w + c];
            if c < 50 || c as f64 > 50.0 + shadow + 1.0 {
                assert!(v > 0.99, "column {c}: lit {v}");
            } else if (c as f64) < 49.0 + shadow {
                assert!(v < 0.01, "column {c}: lit {v}");
            }
        }
        // Light from the right: nothing is shadowed.
        let lit = lit_fraction(&height, (w, h), pitch, (0.0, e), 1e-6);
        assert!(lit.iter().all(|&v| v > 0.99));
    }

    #[test]
    fn a_flat_surface_and_an_empty_map_are_lit() {
        let lit = lit_fraction(&[1.0; 12], (4, 3), 1e-5, (0.3, 0.2), 1e-6);
        assert!(lit.iter().all(|&v| v == 1.0));
        let lit = lit_fraction(&[f32::NEG_INFINITY; 12], (4, 3), 1e-5, (0.3, 0.2), 1e-6);
        assert!(lit.iter().all(|&v| v == 1.0));
    }
}
