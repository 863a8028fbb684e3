//! Characterize (stage 4 of locate): trackpy's per-feature numbers, over the circular mask of
//! integer radius r = ⌊diameter/2⌋ (pixels with dx² + dy² ≤ r²) centred on an integer pixel:
//!
//! - `mass`: sum of the preprocessed image (in input counts: divided by the rescale factor);
//! - `size`: radius of gyration √(Σ r²·I / mass), px;
//! - `ecc`: |Σ I·(cos 2θ, sin 2θ)| / (mass − I(centre) + 10⁻⁶), 0 for a circular blob;
//! - `signal`: the largest preprocessed value in the mask (input counts);
//! - `raw_mass`: sum of the raw (inverted) counts in the mask.
//!
//! Mask pixels outside the image are skipped, so features at the edge get partial sums.

/// The mask of radius `r`: offsets (dy, dx) in trackpy's row-major order, with r², cos 2θ and
/// sin 2θ per pixel (θ = atan2(dy, dx), so the centre pixel has cos 2θ = 1 as in trackpy).
#[derive(Debug, Clone)]
pub struct Mask {
    /// Integer radius, px.
    pub radius: i64,
    /// Row offsets.
    pub dy: Vec<i64>,
    /// Column offsets.
    pub dx: Vec<i64>,
    /// dx² + dy².
    pub r2: Vec<f64>,
    /// cos 2θ.
    pub cos2: Vec<f64>,
    /// sin 2θ.
    pub sin2: Vec<f64>,
}

impl Mask {
    /// trackpy's `binary_mask(radius, 2)` with its r², cos and sin masks.
    pub fn new(radius: i64) -> Mask {
        let mut m = Mask {
            radius,
            dy: vec![],
            dx: vec![],
            r2: vec![],
            cos2: vec![],
            sin2: vec![],
        };
        let rr = (radius.max(1) as f64).powi(2);
        for dy in -radius..=radius {
            for dx in -radius..=radius {
                if ((dy * dy + dx * dx) as f64) / rr <= 1.0 {
                    let th = (dy as f64).atan2(dx as f64);
                    m.dy.push(dy);
                    m.dx.push(dx);
                    m.r2.push((dy * dy + dx * dx) as f64);
                    m.cos2.push((2.0 * th).cos());
                    m.sin2.push((2.0 * th).sin());
                }
            }
        }
        m
    }

    /// Number of mask pixels.
    pub fn len(&self) -> usize {
        self.dy.len()
    }

    /// Whether the mask is empty.
    pub fn is_empty(&self) -> bool {
        self.dy.is_empty()
    }
}

/// trackpy's characterization of one feature.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Character {
    /// Integrated preprocessed brightness, in rescaled units (divide by the scale).
    pub mass: f64,
    /// Radius of gyration, px.
    pub size: f64,
    /// Eccentricity, 0 = round.
    pub ecc: f64,
    /// Peak preprocessed value, rescaled units.
    pub signal: f64,
    /// Integrated raw counts.
    pub raw_mass: f64,
}

/// Characterizes the feature whose mask is centred on pixel (`cy`, `cx`).
pub fn characterize(
    raw: &[f32],
    image: &[f32],
    w: usize,
    h: usize,
    cy: i64,
    cx: i64,
    mask: &Mask,
) -> Character {
    let (mut mass, mut rg, mut e1, mut e2, mut signal, mut raw_mass) =
        (0.0, 0.0, 0.0, 0.0, 0.0f64, 0.0);
    let mut centre = 0.0;
    for i in 0..mask.len() {
        let (y, x) = (cy + mask.dy[i], cx + mask.dx[i]);
        if y < 0 || x < 0 || y >= h as i64 || x >= w as i64 {
            continue;
        }
        let k = y as usize * w + x as usize;
        let px = image[k] as f64;
        mass += px;
        rg += mask.r2[i] * px;
        e1 += mask.cos2[i] * px;
        e2 += mask.sin2[i] * px;
        signal = signal.max(px);
        raw_mass += raw[k] as f64;
        if mask.dy[i] == 0 && mask.dx[i] == 0 {
            centre = px;
        }
    }
    Character {
        mass,
        size: (rg / mass).sqrt(),
        ecc: (e1 * e1 + e2 * e2).sqrt() / (mass - centre + 1e-6),
        signal,
        raw_mass,
    }
}

/// Masses of many features at once: row prefix sums of `image` (whose values must be integers,
/// as the preprocessed image's are), then one difference per mask row. Exact, so equal to
/// [`characterize`]'s `mass` bit for bit, at a cost independent of the mask's area.
#[derive(Debug, Clone)]
pub struct MassSums {
    /// Prefix sums per row, `(w + 1) × h`.
    pre: Vec<f64>,
    w: usize,
    h: usize,
    /// Half-width of the mask per row offset −r..=r.
    half: Vec<i64>,
    radius: i64,
}

impl MassSums {
    /// Prefix sums of `image` (w × h) for masks of `mask`'s radius.
    pub fn new(image: &[f32], w: usize, h: usize, mask: &Mask) -> MassSums {
        let mut pre = vec![0.0f64; (w + 1) * h];
        for y in 0..h {
            let (src, dst) = (&image[y * w..(y + 1) * w], &mut pre[y * (w + 1)..][..w + 1]);
            let mut acc = 0.0f64;
            for (d, &v) in dst[1..].iter_mut().zip(src) {
                acc += v as f64;
                *d = acc;
            }
        }
        let r = mask.radius;
        let mut half = vec![-1i64; (2 * r + 1) as usize];
        for (&dy, &dx) in mask.dy.iter().zip(&mask.dx) {
            let k = (dy + r) as usize;
            half[k] = half[k].max(dx);
        }
        MassSums {
            pre,
            w,
            h,
            half,
            radius: r,
        }
    }

    /// The mask's sum centred on pixel (`cy`, `cx`), out-of-frame pixels skipped.
    pub fn mass(&self, cy: i64, cx: i64) -> f64 {
        let mut m = 0.0;
        for dy in -self.radius..=self.radius {
            let (y, hw) = (cy + dy, self.half[(dy + self.radius) as usize]);
            if y < 0 || y >= self.h as i64 || hw < 0 {
                continue;
            }
            let a = (cx - hw).clamp(0, self.w as i64) as usize;
            let b = (cx + hw + 1).clamp(0, self.w as i64) as usize;
            if b > a {
                let row = &self.pre[y as usize * (self.w + 1)..];
                m += row[b] - row[a];
            }
        }
        m
    }
}
