//! A large species' start: where its grains begin (`start`, `x_min_m`/`x_max_m` or `bands_m`)
//! and the checks that the scene's resolver runs on it, each naming the field.

use super::{LargeFile, SceneError, bad};

impl LargeFile {
    /// The bands the species starts in (m): `bands_m`, else the one band of `x_min_m` and
    /// `x_max_m` (default the whole box, `lx_m` wide).
    pub fn start_bands(&self, lx_m: f64) -> Vec<[f64; 2]> {
        match &self.bands_m {
            Some(b) => b.clone(),
            None => vec![[self.x_min_m.unwrap_or(0.0), self.x_max_m.unwrap_or(lx_m)]],
        }
    }
}

/// Checks species `k`'s diameter, density, start and bands in a box `lx_m` long.
pub(super) fn check(k: usize, g: &LargeFile, lx_m: f64) -> Result<(), SceneError> {
    if !(g.diameter_m.is_finite() && g.diameter_m > 0.0) {
        return Err(bad(
            "large.diameter_m",
            g.diameter_m,
            format!("a finite number > 0 (species {k})"),
        ));
    }
    if !(g.density_kg_m3.is_finite() && g.density_kg_m3 > 0.0) {
        return Err(bad(
            "large.density_kg_m3",
            g.density_kg_m3,
            format!("a finite number > 0 (species {k})"),
        ));
    }
    if g.start != "surface" && g.start != "bottom" {
        return Err(bad("large.start", &g.start, "`surface` or `bottom`"));
    }
    if g.bands_m.is_some() && (g.x_min_m.is_some() || g.x_max_m.is_some()) {
        return Err(bad(
            "large.bands_m",
            format!("{:?}", g.bands_m.as_deref().unwrap_or_default()),
            format!("either bands_m or x_min_m/x_max_m, not both (species {k})"),
        ));
    }
    let bands = g.start_bands(lx_m);
    if bands.is_empty() {
        return Err(bad(
            "large.bands_m",
            "[]",
            "at least one band [x_min, x_max]",
        ));
    }
    for (i, &[a, b]) in bands.iter().enumerate() {
        let key = if g.bands_m.is_some() {
            "large.bands_m"
        } else {
            "large.x_min_m"
        };
        if !(a >= 0.0 && b <= lx_m && b - a >= g.diameter_m) {
            return Err(bad(
                key,
                a,
                format!(
                    "a band [x_min_m, x_max_m] = [{a}, {b}] m inside [0, {}] m at least one diameter wide (species {k}, band {i})",
                    lx_m
                ),
            ));
        }
        if let Some(&[a0, b0]) = bands[..i].iter().find(|&&[a0, b0]| a < b0 && a0 < b) {
            return Err(bad(
                key,
                format!("[{a}, {b}]"),
                format!(
                    "bands that do not overlap: band {i} meets [{a0}, {b0}] (species {k}); they share one floor"
                ),
            ));
        }
    }
    Ok(())
}
