//! Rasterising spheres seen from above: a depth buffer of the small grains at `supersample`²
//! samples per pixel, shaded and box-averaged to pixels; then the large grains composited on
//! top at pixel resolution with an anti-aliased edge whose weight is a function of the distance
//! to the true centre alone (coverage = clamp(r − d + ½, 0, 1), d and r in px), so that their
//! drawn centre is the truth to well under 0.05 px.
//!
//! Units: m for positions and heights (lab frame, z up), px for image coordinates.

use crate::render::camera::Camera;
use crate::render::look::{Look, SpeciesLook};

/// Spheres to draw (m), as plain columns. `id` names a grain across frames.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Spheres {
    /// Grain ids.
    pub id: Vec<u64>,
    /// Species index into [`Look::species`].
    pub species: Vec<usize>,
    /// x (m).
    pub x: Vec<f64>,
    /// y (m).
    pub y: Vec<f64>,
    /// z of the centre, lab frame (m).
    pub z: Vec<f64>,
    /// Radius (m).
    pub radius: Vec<f64>,
}

impl Spheres {
    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Appends one sphere.
    pub fn push(&mut self, id: u64, species: usize, xyz: [f64; 3], radius: f64) {
        self.id.push(id);
        self.species.push(species);
        self.x.push(xyz[0]);
        self.y.push(xyz[1]);
        self.z.push(xyz[2]);
        self.radius.push(radius);
    }
}

/// A large grain as drawn: its centre and radius in px, and how much of its disk shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drawn {
    /// Index into the large-grain list given to [`draw`].
    pub index: usize,
    /// Column of the centre (px).
    pub x_px: f64,
    /// Row of the centre (px).
    pub y_px: f64,
    /// Radius (px).
    pub r_px: f64,
    /// Fraction of the disk's area visible: inside the frame and not covered (0…1).
    pub visible: f64,
}

/// Irradiance image (linear, 1 = full white under the direct light), row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Radiance {
    /// Width (px).
    pub width: usize,
    /// Height (px).
    pub height: usize,
    /// Values, row-major.
    pub data: Vec<f64>,
}

/// Radiance of deep gaps where no grain is seen (the dark plate far below).
pub const GAP_RADIANCE: f64 = 0.02;

/// A cheap deterministic hash of a grain id to [−1, 1] (its albedo varies from grain to grain).
fn id_jitter(id: u64) -> f64 {
    let mut h = id.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ 0xD1B5_4A32_D192_ED03;
    h ^= h >> 31;
    h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    h ^= h >> 29;
    (h >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// Light reaching a surface point `p` (m) with outward normal `n`, for a grain of look `s`.
fn shade(
    look: &Look,
    light_pos: [f64; 3],
    p: [f64; 3],
    n: [f64; 3],
    s: &SpeciesLook,
    albedo: f64,
    (occlusion, lit): (f64, f64),
) -> f64 {
    let l = [
        light_pos[0] - p[0],
        light_pos[1] - p[1],
        light_pos[2] - p[2],
    ];
    let dist = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
    let l = [l[0] / dist, l[1] / dist, l[2] / dist];
    let falloff = (look.light_distance_m / dist).powi(2) * lit;
    let ndl = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0);
    let diffuse = albedo * occlusion * (look.ambient + (1.0 - look.ambient) * ndl * falloff);
    if s.specular == 0.0 {
        return diffuse;
    }
    let h = [l[0], l[1], l[2] + 1.0];
    let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
    let ndh = ((n[0] * h[0] + n[1] * h[1] + n[2] * h[2]) / hn).max(0.0);
    diffuse + s.specular * ndh.powf(s.shininess) * falloff * occlusion
}

/// Where the light is (m): at the look's azimuth (image axes) and elevation, at its distance
/// from the centre of the field of view, the layer's top at `z_ref_m`.
pub fn light_position(look: &Look, camera: &Camera, z_ref_m: f64) -> [f64; 3] {
    let (xc, yc) = camera.to_m(
        (camera.width as f64 - 1.0) / 2.0,
        (camera.height as f64 - 1.0) / 2.0,
    );
    let (ce, se) = (
        look.light_elevation_rad.cos(),
        look.light_elevation_rad.sin(),
    );
    let d = look.light_distance_m;
    [
        xc + d * ce * look.light_azimuth_rad.cos(),
        yc + d * ce * look.light_azimuth_rad.sin(),
        z_ref_m + d * se,
    ]
}

/// Local mean of the surface height over a (2 half + 1)² box (running sums along rows, then
/// columns; O(1) a sample). Samples where no grain is seen count at the lowest height seen.
fn mean_filter(data: &[f32], w: usize, h: usize, half: usize) -> Vec<f32> {
    let floor = data
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f32::INFINITY, f32::min);
    let floor = if floor.is_finite() {
        f64::from(floor)
    } else {
        0.0
    };
    let val = |v: f32| if v.is_finite() { f64::from(v) } else { floor };
    let mut tmp = vec![0.0f64; data.len()];
    let mut prefix = vec![0.0f64; w.max(h) + 1];
    for r in 0..h {
        for c in 0..w {
            prefix[c + 1] = prefix[c] + val(data[r * w + c]);
        }
        for c in 0..w {
            let (a, b) = (c.saturating_sub(half), (c + half + 1).min(w));
            tmp[r * w + c] = (prefix[b] - prefix[a]) / (b - a) as f64;
        }
    }
    let mut out = vec![0.0f32; data.len()];
    for c in 0..w {
        for r in 0..h {
            prefix[r + 1] = prefix[r] + tmp[r * w + c];
        }
        for r in 0..h {
            let (a, b) = (r.saturating_sub(half), (r + half + 1).min(h));
            out[r * w + c] = ((prefix[b] - prefix[a]) / (b - a) as f64) as f32;
        }
    }
    out
}

/// Sliding maximum over a (2 half + 1)² box, separable.
fn max_filter(data: &[f32], w: usize, h: usize, half: usize) -> Vec<f32> {
    let mut tmp = vec![f32::NEG_INFINITY; data.len()];
    for r in 0..h {
        let row = &data[r * w..(r + 1) * w];
        for c in 0..w {
            let (a, b) = (c.saturating_sub(half), (c + half + 1).min(w));
            tmp[r * w + c] = row[a..b].iter().copied().fold(f32::NEG_INFINITY, f32::max);
        }
    }
    let mut out = vec![f32::NEG_INFINITY; data.len()];
    for c in 0..w {
        for r in 0..h {
            let (a, b) = (r.saturating_sub(half), (r + half + 1).min(h));
            out[r * w + c] = (a..b)
                .map(|k| tmp[k * w + c])
                .fold(f32::NEG_INFINITY, f32::max);
        }
    }
    out
}

/// The local top of the surface that shadows a sample: the maximum over ±`half` samples of the
/// heights clipped at the local mean + `clip` (m), so that a few grains thrown high above the
/// layer do not darken a whole square around them, while a step in the surface (a kink between
/// a landed and a flying domain) still shadows the grains beside it.
fn local_top(height: &[f32], w: usize, h: usize, half: usize, clip: f64) -> Vec<f32> {
    let mean = mean_filter(height, w, h, half);
    let clipped: Vec<f32> = height
        .iter()
        .zip(&mean)
        .map(|(&v, &m)| {
            if v.is_finite() {
                v.min(m + clip as f32)
            } else {
                v
            }
        })
        .collect();
    max_filter(&clipped, w, h, half)
}

/// Draws the small grains (`layer`) and the large grains (`large`) into a radiance image.
/// Returns the image and, for each large grain touching the frame, how it was drawn.
pub fn draw(
    camera: &Camera,
    look: &Look,
    layer: &Spheres,
    large: &Spheres,
    supersample: usize,
) -> (Radiance, Vec<Drawn>) {
    let ss = supersample.max(1);
    let (w, h) = (camera.width * ss, camera.height * ss);
    let m_per_s = camera.m_per_px / ss as f64;
    // Sample (i, j) of the fine grid sits at px ((i + ½)/ss − ½, (j + ½)/ss − ½).
    let to_fine = |x_m: f64, y_m: f64| {
        let (c, r) = camera.to_px(x_m, y_m);
        ((c + 0.5) * ss as f64 - 0.5, (r + 0.5) * ss as f64 - 0.5)
    };
    let mut height = vec![f32::NEG_INFINITY; w * h];
    let mut owner = vec![u32::MAX; w * h];
    for k in 0..layer.len() {
        let (cx, cy) = to_fine(layer.x[k], layer.y[k]);
        let rs = layer.radius[k] / m_per_s;
        let (c0, c1) = (
            (cx - rs).ceil().max(0.0) as usize,
            (cx + rs).floor().min(w as f64 - 1.0),
        );
        let (r0, r1) = (
            (cy - rs).ceil().max(0.0) as usize,
            (cy + rs).floor().min(h as f64 - 1.0),
        );
        if c1 < 0.0 || r1 < 0.0 {
            continue;
        }
        for r in r0..=r1 as usize {
            let dy = r as f64 - cy;
            for c in c0..=c1 as usize {
                let dx = c as f64 - cx;
                let d2 = dx * dx + dy * dy;
                if d2 > rs * rs {
                    continue;
                }
                let top = (layer.z[k] + ((rs * rs - d2).sqrt()) * m_per_s) as f32;
                let i = r * w + c;
                if top > height[i] || (top == height[i] && (k as u32) < owner[i]) {
                    height[i] = top;
                    owner[i] = k as u32;
                }
            }
        }
    }
    let z_ref = height
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f32::NEG_INFINITY, f32::max);
    let z_ref = if z_ref.is_finite() {
        f64::from(z_ref)
    } else {
        large.z.iter().copied().fold(0.0, f64::max)
    };
    let light = light_position(look, camera, z_ref);
    let sigma_s = layer.radius.iter().copied().fold(0.0, f64::max) * 2.0 / m_per_s;
    let local_top = local_top(
        &height,
        w,
        h,
        (sigma_s.round() as usize).max(1),
        sigma_s * m_per_s,
    );
    let lit = if look.cast_shadows {
        crate::render::shadow::lit_fraction(
            &height,
            (w, h),
            m_per_s,
            (look.light_azimuth_rad, look.light_elevation_rad),
            look.shadow_penumbra_m.max(1e-3 * m_per_s),
        )
    } else {
        vec![1.0; w * h]
    };
    let mut fine = vec![GAP_RADIANCE; w * h];
    for (i, v) in fine.iter_mut().enumerate() {
        let k = owner[i];
        if k == u32::MAX {
            continue;
        }
        let k = k as usize;
        let s = &look.species[layer.species[k].min(look.species.len() - 1)];
        let (c, r) = (i % w, i / w);
        let (px, py) = camera.to_m(
            (c as f64 + 0.5) / ss as f64 - 0.5,
            (r as f64 + 0.5) / ss as f64 - 0.5,
        );
        let pz = f64::from(height[i]);
        let rad = layer.radius[k];
        let n = [
            (px - layer.x[k]) / rad,
            (py - layer.y[k]) / rad,
            (pz - layer.z[k]) / rad,
        ];
        let occlusion = (-(f64::from(local_top[i]) - pz).max(0.0) / look.occlusion_depth_m).exp();
        let albedo = s.albedo * (1.0 + s.albedo_spread * id_jitter(layer.id[k]));
        *v = shade(
            look,
            light,
            [px, py, pz],
            n,
            s,
            albedo,
            (occlusion, f64::from(lit[i])),
        );
    }
    // Box-average to pixels; keep each pixel's top height for the large grains' visibility.
    let mut img = vec![0.0; camera.width * camera.height];
    let mut top_px = vec![f32::NEG_INFINITY; camera.width * camera.height];
    let norm = 1.0 / (ss * ss) as f64;
    for r in 0..camera.height {
        for c in 0..camera.width {
            let (mut sum, mut top) = (0.0, f32::NEG_INFINITY);
            for j in 0..ss {
                for i in 0..ss {
                    let q = (r * ss + j) * w + c * ss + i;
                    sum += fine[q];
                    top = top.max(height[q]);
                }
            }
            img[r * camera.width + c] = sum * norm;
            top_px[r * camera.width + c] = top;
        }
    }
    let drawn = composite_large(camera, look, light, large, &mut img, &top_px);
    (
        Radiance {
            width: camera.width,
            height: camera.height,
            data: img,
        },
        drawn,
    )
}

/// Composites the large grains, lowest first, with the radial anti-aliased edge; then measures
/// each one's visible fraction from the pixels it owns at the end.
fn composite_large(
    camera: &Camera,
    look: &Look,
    light: [f64; 3],
    large: &Spheres,
    img: &mut [f64],
    top_px: &[f32],
) -> Vec<Drawn> {
    let (w, h) = (camera.width, camera.height);
    let mut order: Vec<usize> = (0..large.len()).collect();
    order.sort_by(|&a, &b| large.z[a].total_cmp(&large.z[b]).then(a.cmp(&b)));
    let mut owner = vec![u32::MAX; w * h];
    let mut owner_cover = vec![0.0f64; w * h];
    let mut drawn = Vec::new();
    for &k in &order {
        let (cx, cy) = camera.to_px(large.x[k], large.y[k]);
        let rp = large.radius[k] / camera.m_per_px;
        if cx + rp < -0.5 || cy + rp < -0.5 || cx - rp > w as f64 - 0.5 || cy - rp > h as f64 - 0.5
        {
            continue;
        }
        let s = &look.species[large.species[k].min(look.species.len() - 1)];
        let albedo = s.albedo * (1.0 + s.albedo_spread * id_jitter(large.id[k]));
        let (c0, c1) = (
            (cx - rp - 1.0).floor().max(0.0) as usize,
            ((cx + rp + 1.0).ceil().max(0.0) as usize).min(w - 1),
        );
        let (r0, r1) = (
            (cy - rp - 1.0).floor().max(0.0) as usize,
            ((cy + rp + 1.0).ceil().max(0.0) as usize).min(h - 1),
        );
        for r in r0..=r1 {
            for c in c0..=c1 {
                let (dx, dy) = (c as f64 - cx, r as f64 - cy);
                let d = (dx * dx + dy * dy).sqrt();
                let cover = (rp - d + 0.5).clamp(0.0, 1.0);
                if cover == 0.0 {
                    continue;
                }
                // Shade at the nearest point of the disk (the rim for edge pixels).
                let dd = d.min(rp * 0.999);
                let scale = if d > 0.0 { dd / d } else { 0.0 };
                let (ex, ey) = (dx * scale * camera.m_per_px, dy * scale * camera.m_per_px);
                let rm = large.radius[k];
                let ez = (rm * rm - ex * ex - ey * ey).max(0.0).sqrt();
                let i = r * w + c;
                if large.z[k] + ez < f64::from(top_px[i]) {
                    continue; // buried under small grains here
                }
                let p = [large.x[k] + ex, large.y[k] + ey, large.z[k] + ez];
                let n = [ex / rm, ey / rm, ez / rm];
                let v = shade(look, light, p, n, s, albedo, (1.0, 1.0));
                img[i] = (1.0 - cover) * img[i] + cover * v;
                owner[i] = k as u32;
                owner_cover[i] = cover;
            }
        }
    }
    // Visible area = the coverage of the pixels where a grain ended on top (px²).
    let mut count = vec![0.0f64; large.len()];
    for (&o, &cv) in owner.iter().zip(&owner_cover) {
        if o != u32::MAX {
            count[o as usize] += cv;
        }
    }
    for k in 0..large.len() {
        let (cx, cy) = camera.to_px(large.x[k], large.y[k]);
        let rp = large.radius[k] / camera.m_per_px;
        if count[k] == 0.0
            && (cx + rp < -0.5
                || cy + rp < -0.5
                || cx - rp > w as f64 - 0.5
                || cy - rp > h as f64 - 0.5)
        {
            continue;
        }
        let area = std::f64::consts::PI * rp * rp;
        drawn.push(Drawn {
            index: k,
            x_px: cx,
            y_px: cy,
            r_px: rp,
            visible: (count[k] / area).min(1.0),
        });
    }
    merge_images(drawn, large, (w, h))
}

/// Spheres that share an id are periodic images of one grain (a frame one period of a periodic
/// box high, see `kinkseg render SIMDIR`): one entry each, its visible fractions summed, at the
/// image whose centre lies inside the frame (else the most visible one).
fn merge_images(drawn: Vec<Drawn>, large: &Spheres, (w, h): (usize, usize)) -> Vec<Drawn> {
    let inside = |d: &Drawn| {
        d.x_px >= -0.5 && d.y_px >= -0.5 && d.x_px < w as f64 - 0.5 && d.y_px < h as f64 - 0.5
    };
    let mut out: Vec<Drawn> = Vec::with_capacity(drawn.len());
    let mut seen: std::collections::BTreeMap<u64, usize> = std::collections::BTreeMap::new();
    for d in drawn {
        match seen.get(&large.id[d.index]) {
            None => {
                seen.insert(large.id[d.index], out.len());
                out.push(d);
            }
            Some(&slot) => {
                let e = &mut out[slot];
                let visible = (e.visible + d.visible).min(1.0);
                if (inside(&d) && !inside(e)) || (inside(&d) == inside(e) && d.visible > e.visible)
                {
                    *e = d;
                }
                e.visible = visible;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dark disk on a flat grey field, no noise or blur: its (inverted) intensity-weighted
    /// centre is the truth within 0.02 px, on a non-square image, at sub-pixel offsets.
    #[test]
    fn disk_centre_is_exact() {
        let cam = Camera::new(61, 43, 1e-5, [0.0, 0.0]).unwrap();
        let mut look = Look::lab(1.65e-4);
        look.ambient = 1.0; // flat lighting: the disk is uniformly dark
        look.species[1].specular = 0.0;
        for (fx, fy, r) in [
            (30.0, 21.0, 5.0),
            (30.37, 20.81, 5.0),
            (12.71, 30.13, 3.3),
            (45.5, 10.25, 8.0),
        ] {
            let mut large = Spheres::default();
            large.push(7, 1, [fx * 1e-5, fy * 1e-5, 0.0], r * 1e-5);
            let (img, drawn) = draw(&cam, &look, &Spheres::default(), &large, 1);
            assert_eq!(drawn.len(), 1);
            assert!(
                (drawn[0].visible - 1.0).abs() < 0.02,
                "visible {}",
                drawn[0].visible
            );
            let bg = GAP_RADIANCE;
            let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
            for row in 0..43 {
                for col in 0..61 {
                    let wgt = bg - img.data[row * 61 + col];
                    sx += wgt * col as f64;
                    sy += wgt * row as f64;
                    sw += wgt;
                }
            }
            let (ex, ey) = (sx / sw - fx, sy / sw - fy);
            assert!(
                ex.abs() < 0.02 && ey.abs() < 0.02,
                "centre off by ({ex}, {ey}) at ({fx}, {fy})"
            );
        }
    }

    #[test]
    fn half_out_of_frame_is_half_visible_and_buried_grains_are_hidden() {
        let cam = Camera::new(40, 30, 1e-5, [0.0, 0.0]).unwrap();
        let look = Look::lab(1.65e-4);
        let mut large = Spheres::default();
        large.push(1, 1, [-0.5e-5, 15e-5, 0.0], 6e-5); // centre on the left edge of the frame
        let (_, drawn) = draw(&cam, &look, &Spheres::default(), &large, 1);
        assert!(
            (drawn[0].visible - 0.5).abs() < 0.06,
            "{}",
            drawn[0].visible
        );
        // A small grain whose top is above the large grain's top hides part of it.
        let mut layer = Spheres::default();
        layer.push(2, 0, [20e-5, 15e-5, 10e-5], 8e-5);
        let mut large = Spheres::default();
        large.push(1, 1, [20e-5, 15e-5, 0.0], 6e-5);
        let (_, drawn) = draw(&cam, &look, &layer, &large, 2);
        assert!(drawn[0].visible < 0.01, "{}", drawn[0].visible);
    }

    /// A grain on the top edge and its periodic image one frame height below (same id): one
    /// entry, wholly visible, at the centre inside the frame.
    #[test]
    fn periodic_images_of_one_grain_merge() {
        let cam = Camera::new(40, 30, 1e-5, [0.0, 0.0]).unwrap();
        let look = Look::lab(1.65e-4);
        let mut large = Spheres::default();
        large.push(7, 1, [20e-5, 0.2e-5, 0.0], 6e-5);
        large.push(7, 1, [20e-5, 30.2e-5, 0.0], 6e-5);
        large.push(8, 1, [5e-5, 15e-5, 0.0], 3e-5);
        let (_, drawn) = draw(&cam, &look, &Spheres::default(), &large, 1);
        assert_eq!(drawn.len(), 2, "{drawn:?}");
        let d = drawn.iter().find(|d| large.id[d.index] == 7).unwrap();
        assert!((d.visible - 1.0).abs() < 0.03, "{}", d.visible);
        assert!(d.index == 0 && (d.y_px - 0.2).abs() < 1e-9, "{d:?}");
    }
}
