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
    characterize_with(raw, (w, h), (cy, cx), mask, |k| image[k])
}

/// [`characterize`] on the nearest-neighbour upsampling of the binned image `det` (bw × bh),
/// read in place (the full-resolution image is never built).
pub fn characterize_binned(
    raw: &[f32],
    (det, bw, bh): (&[f32], usize, usize),
    (w, h): (usize, usize),
    (cy, cx): (i64, i64),
    mask: &Mask,
) -> Character {
    characterize_with(raw, (w, h), (cy, cx), mask, |k| {
        let (y, x) = (k / w, k % w);
        det[(y / 2).min(bh - 1) * bw + (x / 2).min(bw - 1)]
    })
}

/// The sums of [`characterize`], with the preprocessed value of full-resolution pixel index
/// `k` given by `at(k)`.
#[inline(always)]
fn characterize_with(
    raw: &[f32],
    (w, h): (usize, usize),
    (cy, cx): (i64, i64),
    mask: &Mask,
    at: impl Fn(usize) -> f32,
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
        let px = at(k) as f64;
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
/// [`characterize`]'s `mass` bit for bit, at a cost independent of the mask's area. With 2 × 2
/// binned detection the sums are taken on the binned image and doubled on the fly (the
/// full-resolution image is its nearest-neighbour upsampling): a quarter of the work.
#[derive(Debug, Clone)]
pub struct MassSums {
    /// Prefix sums per row of the source, `(sw + 1) × sh`.
    pre: Vec<f64>,
    /// The source (binned image, or empty at full resolution).
    src: Vec<f32>,
    /// Source width, height (the image itself, or the binned one).
    sw: usize,
    sh: usize,
    /// Full-resolution width, height.
    w: usize,
    h: usize,
    binned: bool,
    /// Half-width of the mask per row offset −r..=r.
    half: Vec<i64>,
    radius: i64,
}

impl MassSums {
    fn build(src: &[f32], sw: usize, sh: usize, mask: &Mask) -> (Vec<f64>, Vec<i64>) {
        let mut pre = vec![0.0f64; (sw + 1) * sh];
        for y in 0..sh {
            let (row, dst) = (
                &src[y * sw..(y + 1) * sw],
                &mut pre[y * (sw + 1)..][..sw + 1],
            );
            let mut acc = 0.0f64;
            for (d, &v) in dst[1..].iter_mut().zip(row) {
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
        (pre, half)
    }

    /// Prefix sums of `image` (w × h) for masks of `mask`'s radius.
    pub fn new(image: &[f32], w: usize, h: usize, mask: &Mask) -> MassSums {
        let (pre, half) = Self::build(image, w, h, mask);
        MassSums {
            pre,
            src: Vec::new(),
            sw: w,
            sh: h,
            w,
            h,
            binned: false,
            half,
            radius: mask.radius,
        }
    }

    /// The same sums for the w × h nearest-neighbour upsampling of the binned image `det`
    /// (bw × bh, bw = ⌊w/2⌋, bh = ⌊h/2⌋; an odd last row or column repeats its neighbour).
    pub fn new_binned(
        det: &[f32],
        (bw, bh): (usize, usize),
        (w, h): (usize, usize),
        mask: &Mask,
    ) -> MassSums {
        let (pre, half) = Self::build(det, bw, bh, mask);
        MassSums {
            pre,
            src: det.to_vec(),
            sw: bw,
            sh: bh,
            w,
            h,
            binned: true,
            half,
            radius: mask.radius,
        }
    }

    /// Σ of full-resolution row `y` over columns `0..x`.
    #[inline]
    fn prefix(&self, y: usize, x: usize) -> f64 {
        if !self.binned {
            return self.pre[y * (self.w + 1) + x];
        }
        let j = (y / 2).min(self.sh - 1);
        let (pre, row) = (
            &self.pre[j * (self.sw + 1)..][..self.sw + 1],
            &self.src[j * self.sw..][..self.sw],
        );
        let i = x / 2;
        if i >= self.sw {
            // Past the binned width (odd w): the last column repeats the last binned pixel.
            2.0 * pre[self.sw] + (x - 2 * self.sw) as f64 * row[self.sw - 1] as f64
        } else if x % 2 == 1 {
            2.0 * pre[i] + row[i] as f64
        } else {
            2.0 * pre[i]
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
                m += self.prefix(y as usize, b) - self.prefix(y as usize, a);
            }
        }
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binned_sums_equal_those_of_the_upsampled_image() {
        // Odd full-resolution sides: the last row and column repeat their neighbours.
        let (w, h) = (23usize, 17usize);
        let (bw, bh) = (w / 2, h / 2);
        let det: Vec<f32> = (0..bw * bh).map(|i| ((i * 37 + 11) % 251) as f32).collect();
        let mut image = vec![0.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                image[y * w + x] = det[(y / 2).min(bh - 1) * bw + (x / 2).min(bw - 1)];
            }
        }
        let mask = Mask::new(4);
        let full = MassSums::new(&image, w, h, &mask);
        let binned = MassSums::new_binned(&det, (bw, bh), (w, h), &mask);
        for cy in -2..h as i64 + 2 {
            for cx in -2..w as i64 + 2 {
                let direct = characterize(&image, &image, w, h, cy, cx, &mask).mass;
                assert_eq!(full.mass(cy, cx), direct, "({cy}, {cx})");
                assert_eq!(binned.mass(cy, cx), direct, "({cy}, {cx})");
                let raw = &image;
                if direct == 0.0 {
                    continue; // size and ecc are NaN: not comparable with ==
                }
                assert_eq!(
                    characterize_binned(raw, (&det, bw, bh), (w, h), (cy, cx), &mask),
                    characterize(raw, &image, w, h, cy, cx, &mask),
                );
            }
        }
    }
}
