//! The static error `ep` of each feature, as trackpy 0.7 estimates it (`uncertainty.py`, after
//! Savin & Doyle, Biophys. J. 88, 623 (2005)), so that a tracks file carries trackpy's column
//! with trackpy's meaning:
//!
//! 1. background: the pixels farther than the mask radius r = ⌊d/2⌋ from every non-zero pixel
//!    of the bandpassed image (trackpy's `binary_dilation` of it by the disk mask);
//! 2. the frame's black level and noise: the mean and the standard deviation (ddof 0) of the raw
//!    (inverted) counts over the background; no background (or one pixel) leaves them unknown;
//! 3. per feature, the background-corrected mass m = raw_mass − N·black (N the mask's pixels),
//!    and `ep = noise / m · noise_size · √(Σ_mask x²)` px; a non-positive m gives NaN.
//!
//! It is a noise-only estimate: it knows nothing of texture, overlap or a fit's bias, and on a
//! granular layer, whose bandpassed image is non-zero almost everywhere, the background is often
//! empty and `ep` NaN (as it is in trackpy on the same frames).

use super::characterize::Mask;
use super::preprocess::Prepared;

/// The background's mean and standard deviation in raw (inverted) counts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Mean raw count over the background.
    pub black_level: f64,
    /// Standard deviation (ddof 0) of the raw counts over the background.
    pub std: f64,
}

/// trackpy's `measure_noise`: `None` when fewer than two background pixels exist.
///
/// The dilation by the disk is the union of its rows' segments of half-width ⌊√(r² − dy²)⌋, so
/// a pixel is signal when some row within r of it (dy) has a positive pixel within that
/// half-width: per row, the horizontal distance from each pixel to the row's nearest positive
/// pixel ([`row_distances`]), then per output row one pass over x for each dy, compared in
/// lanes (it was a third of a whole `kinkseg track` run as a scan per pixel). The background's
/// sums run over y, then x, as before: the same numbers.
pub fn measure_noise(prep: &Prepared, radius: i64) -> Option<Noise> {
    let (w, h) = (prep.width, prep.height);
    if w == 0 || h == 0 {
        return None;
    }
    let r = radius.max(0) as usize;
    // Distances past r never count: clamped to r + 1, they fit a byte (16 lanes a register)
    // for r < 255, and wider masks keep 32-bit distances.
    if r < 255 {
        let near = row_distances(prep, r as u32 + 1, |d| d as u8);
        background_moments(prep, &near, r, |dy| {
            (((r * r - dy * dy) as f64).sqrt()).floor() as u8
        })
    } else {
        let near = row_distances(prep, u32::MAX, |d| d);
        background_moments(prep, &near, r, |dy| {
            (((r * r - dy * dy) as f64).sqrt()).floor() as u32
        })
    }
}

/// The black level and noise over the pixels that no row within `r` reaches: a pixel of row y
/// is signal when `near` of row y ± dy is at most `half(dy)` (module docs).
fn background_moments<T: Copy + PartialOrd>(
    prep: &Prepared,
    near: &[T],
    r: usize,
    half: impl Fn(usize) -> T,
) -> Option<Noise> {
    let (w, h) = (prep.width, prep.height);
    let half: Vec<T> = (0..=r).map(half).collect();
    let (mut n, mut sum, mut sum2) = (0usize, 0.0f64, 0.0f64);
    let mut signal = vec![0u8; w];
    for y in 0..h {
        signal.fill(0);
        for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
            let lim = half[yy.abs_diff(y)];
            for (s, &d) in signal.iter_mut().zip(&near[yy * w..(yy + 1) * w]) {
                *s |= (d <= lim) as u8;
            }
        }
        for (&s, &v) in signal.iter().zip(&prep.raw[y * w..(y + 1) * w]) {
            if s == 0 {
                let v = v as f64;
                n += 1;
                sum += v;
                sum2 += v * v;
            }
        }
    }
    if n < 2 {
        return None;
    }
    let mean = sum / n as f64;
    Some(Noise {
        black_level: mean,
        std: (sum2 / n as f64 - mean * mean).max(0.0).sqrt(),
    })
}

/// Per row, the horizontal distance (px) from each pixel to the nearest pixel of that row where
/// the bandpassed image is positive, capped at `cap` (which also stands for a row with none);
/// with 2 × 2 binned detection the full-resolution image is the binned one's nearest-neighbour
/// upsampling (so its odd rows copy the even ones). Two running counts a row, forward and back,
/// without branches; `lane` stores a count (at most `cap`) in the caller's lane type, keeping
/// its order.
fn row_distances<T: Copy + Ord>(prep: &Prepared, cap: u32, lane: impl Fn(u32) -> T) -> Vec<T> {
    let (w, h) = (prep.width, prep.height);
    let mut near = vec![lane(cap); w * h];
    let mut positive = vec![false; w];
    for y in 0..h {
        // Binned detection: rows 2k and 2k + 1 upsample the same binned row.
        if y % 2 == 1 && prep.detect.as_ref().is_some_and(|(_, _, bh)| y / 2 < *bh) {
            near.copy_within((y - 1) * w..y * w, y * w);
            continue;
        }
        match &prep.detect {
            Some((det, bw, bh)) => {
                let src = &det[(y / 2).min(bh - 1) * bw..][..*bw];
                for (x, p) in positive.iter_mut().enumerate() {
                    *p = src[(x / 2).min(bw - 1)] > 0.0;
                }
            }
            None => {
                for (p, &v) in positive.iter_mut().zip(&prep.image[y * w..(y + 1) * w]) {
                    *p = v > 0.0;
                }
            }
        }
        let row = &mut near[y * w..(y + 1) * w];
        let mut cur = cap;
        for (d, &p) in row.iter_mut().zip(&positive) {
            cur = if p { 0 } else { cur.saturating_add(1).min(cap) };
            *d = lane(cur);
        }
        cur = cap;
        for (d, &p) in row.iter_mut().zip(&positive).rev() {
            cur = if p { 0 } else { cur.saturating_add(1).min(cap) };
            *d = (*d).min(lane(cur));
        }
    }
    near
}

/// trackpy's `_static_error` for one feature of `raw_mass` (raw counts in the mask), px; NaN
/// without a noise estimate or where the corrected mass is not positive.
pub fn static_error(raw_mass: f64, noise: Option<Noise>, mask: &Mask, noise_size: f64) -> f64 {
    let Some(nz) = noise else {
        return f64::NAN;
    };
    let mass = raw_mass - mask.dx.len() as f64 * nz.black_level;
    let moment = mask
        .dx
        .iter()
        .map(|&dx| (dx * dx) as f64)
        .sum::<f64>()
        .sqrt();
    let ep = nz.std / mass * noise_size * moment;
    if ep.is_finite() && ep >= 0.0 {
        ep
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prepared(w: usize, h: usize, raw: Vec<f32>, image: Vec<f32>) -> Prepared {
        Prepared {
            width: w,
            height: h,
            raw,
            image,
            scale: 1.0,
            gamut: 255.0,
            detect: None,
        }
    }

    #[test]
    fn background_is_what_the_disk_around_signal_does_not_reach() {
        // One positive pixel at the centre of 21 × 21; with r = 3 the disk of radius 3 around it
        // (29 pixels) is signal, the other 412 background, raw 10 and 20 alternating there.
        let (w, h) = (21, 21);
        let mut image = vec![0.0; w * h];
        image[10 * w + 10] = 5.0;
        let raw: Vec<f32> = (0..w * h)
            .map(|i| if (i / w + i % w) % 2 == 0 { 10.0 } else { 20.0 })
            .collect();
        let nz = measure_noise(&prepared(w, h, raw.clone(), image), 3).unwrap();
        // Direct count over the complement of the disk.
        let bg: Vec<f64> = (0..w * h)
            .filter(|&i| {
                let (y, x) = ((i / w) as i64 - 10, (i % w) as i64 - 10);
                y * y + x * x > 9
            })
            .map(|i| raw[i] as f64)
            .collect();
        assert_eq!(bg.len(), 21 * 21 - 29);
        let mean = bg.iter().sum::<f64>() / bg.len() as f64;
        let var = bg.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / bg.len() as f64;
        assert!((nz.black_level - mean).abs() < 1e-12);
        assert!((nz.std - var.sqrt()).abs() < 1e-12);
    }

    /// The scan per pixel that `measure_noise` replaced, kept as the reference.
    fn measure_noise_per_pixel(prep: &Prepared, radius: i64) -> Option<Noise> {
        let (w, h) = (prep.width, prep.height);
        let positive: Vec<bool> = match &prep.detect {
            Some((det, bw, bh)) => (0..w * h)
                .map(|i| det[(i / w / 2).min(bh - 1) * bw + (i % w / 2).min(bw - 1)] > 0.0)
                .collect(),
            None => prep.image.iter().map(|&v| v > 0.0).collect(),
        };
        let r = radius.max(0) as usize;
        let mut near = vec![usize::MAX; w * h];
        for y in 0..h {
            for x in 0..w {
                near[y * w + x] = (0..w)
                    .filter(|&xx| positive[y * w + xx])
                    .map(|xx| xx.abs_diff(x))
                    .min()
                    .unwrap_or(usize::MAX);
            }
        }
        let half: Vec<usize> = (0..=r)
            .map(|dy| (((r * r - dy * dy) as f64).sqrt()).floor() as usize)
            .collect();
        let (mut n, mut sum, mut sum2) = (0usize, 0.0f64, 0.0f64);
        for y in 0..h {
            for x in 0..w {
                let dilated = (y.saturating_sub(r)..=(y + r).min(h - 1))
                    .any(|yy| near[yy * w + x] <= half[yy.abs_diff(y)]);
                if !dilated {
                    let v = prep.raw[y * w + x] as f64;
                    n += 1;
                    sum += v;
                    sum2 += v * v;
                }
            }
        }
        if n < 2 {
            return None;
        }
        let mean = sum / n as f64;
        Some(Noise {
            black_level: mean,
            std: (sum2 / n as f64 - mean * mean).max(0.0).sqrt(),
        })
    }

    #[test]
    fn the_row_passes_give_the_per_pixel_scans_numbers() {
        // Sparse positive pixels on odd sizes, full and 2 × 2 binned detection, several radii:
        // bit-identical black level and noise.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        for &(w, h) in &[(37usize, 23usize), (64, 41), (5, 90)] {
            let raw: Vec<f32> = (0..w * h).map(|_| (next() % 200) as f32).collect();
            let image: Vec<f32> = (0..w * h)
                .map(|_| if next() % 23 == 0 { 3.0 } else { 0.0 })
                .collect();
            let (bw, bh) = (w.div_ceil(2), h.div_ceil(2));
            let det: Vec<f32> = (0..bw * bh)
                .map(|_| if next() % 31 == 0 { 1.0 } else { -1.0 })
                .collect();
            for r in [0, 1, 3, 6, 254, 255] {
                let full = prepared(w, h, raw.clone(), image.clone());
                assert_eq!(measure_noise(&full, r), measure_noise_per_pixel(&full, r));
                let mut binned = prepared(w, h, raw.clone(), Vec::new());
                binned.detect = Some((det.clone(), bw, bh));
                assert_eq!(
                    measure_noise(&binned, r),
                    measure_noise_per_pixel(&binned, r)
                );
                assert!(measure_noise(&full, r).is_some() || r > 0);
            }
        }
    }

    #[test]
    fn no_background_no_estimate() {
        let (w, h) = (8, 8);
        let nz = measure_noise(&prepared(w, h, vec![1.0; 64], vec![1.0; 64]), 2);
        assert_eq!(nz, None);
        assert!(static_error(100.0, nz, &Mask::new(2), 1.0).is_nan());
    }

    #[test]
    fn static_error_is_trackpys_formula() {
        // r = 1: the mask is the 5-pixel cross, Σx² = 2; ep = σ/(raw − 5 b) · noise_size · √2.
        let mask = Mask::new(1);
        let nz = Some(Noise {
            black_level: 2.0,
            std: 3.0,
        });
        let ep = static_error(110.0, nz, &mask, 1.5);
        assert!((ep - 3.0 / 100.0 * 1.5 * 2f64.sqrt()).abs() < 1e-15);
        assert!(static_error(10.0, nz, &mask, 1.0).is_nan());
    }
}
