//! Preprocess (stage 1 of locate): invert, bandpass, and rescale to an integer gamut, the way
//! trackpy 0.7 does it (`preprocessing.py`), with separable filters:
//!
//! 1. invert: `v → max − v` for dark features (`max` the container's full scale);
//! 2. lowpass: a Gaussian of σ = `noise_size` px, truncated at 4σ, zero outside the image
//!    (scipy `correlate1d`, mode `constant`), rows then columns;
//! 3. background: a boxcar of side `smoothing_size` px (odd), edge values repeated (mode
//!    `nearest`), computed with running sums; on integer input each pass truncates to an
//!    integer, as scipy does on trackpy's integer arrays;
//! 4. bandpass = lowpass − background, zeroed below `threshold` (1 count on integer input);
//! 5. rescale so the maximum is the integer full scale (255 for 8-bit input, 65535 otherwise)
//!    and truncate, remembering `scale` so masses can be given back in input counts.
//!
//! Everything is f32 on one frame; no allocation beyond two frame-sized buffers.

/// A preprocessed frame: the bandpassed image on the integer gamut.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// Raw counts after inversion (for `raw_mass` and model fits).
    pub raw: Vec<f32>,
    /// Bandpassed, rescaled, truncated to integers (stored as f32).
    pub image: Vec<f32>,
    /// `image = scale × bandpass`; masses divide by it.
    pub scale: f64,
    /// The integer full scale used (255 or 65535).
    pub gamut: f32,
    /// With 2 × 2 binned detection: the half-resolution bandpassed image (width, height) on
    /// which the maxima are found; `image` is then empty, and the full-resolution image is
    /// the nearest-neighbour upsampling of this one, read in place
    /// ([`super::characterize::characterize_binned`]).
    pub detect: Option<(Vec<f32>, usize, usize)>,
}

/// Parameters of the bandpass (trackpy's names).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandpassParams {
    /// Gaussian σ, px (trackpy `noise_size`).
    pub noise_size: f64,
    /// Boxcar side, px, odd (trackpy `smoothing_size`, default the diameter).
    pub smoothing_size: usize,
    /// Values below this (in input counts) become 0 (trackpy `threshold`; 1 for integer input).
    pub threshold: f64,
}

/// The 1-D Gaussian kernel trackpy uses (`masks.gaussian_kernel`): half-width ⌊4σ + ½⌋.
pub fn gaussian_kernel(sigma: f64) -> Vec<f32> {
    let lw = (4.0 * sigma + 0.5) as i64;
    let k: Vec<f64> = (-lw..=lw)
        .map(|x| (-(x * x) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let s: f64 = k.iter().sum();
    k.iter().map(|v| (v / s) as f32).collect()
}

/// Raw counts, inverted when the features are dark.
pub fn invert(pixels: &[f32], max_value: f32, invert: bool) -> Vec<f32> {
    if invert {
        pixels.iter().map(|&v| max_value - v).collect()
    } else {
        pixels.to_vec()
    }
}

/// Correlates rows (`along_x`) or columns with `k`, zero outside the image. Both directions
/// add one tap at a time over a whole row (a vectorized multiply-add; for every output pixel
/// the taps are summed in the same order as a direct dot product).
fn correlate(src: &[f32], dst: &mut [f32], w: usize, h: usize, k: &[f32], along_x: bool) {
    let r = k.len() / 2;
    if along_x {
        // Each row is copied into a zero-padded buffer, then out[x] += k[j] · pad[x + j].
        let mut pad = vec![0.0f32; w + 2 * r];
        for y in 0..h {
            pad[r..r + w].copy_from_slice(&src[y * w..(y + 1) * w]);
            let out = &mut dst[y * w..(y + 1) * w];
            out.iter_mut().for_each(|v| *v = 0.0);
            for (j, &kv) in k.iter().enumerate() {
                for (o, &s) in out.iter_mut().zip(&pad[j..j + w]) {
                    *o += kv * s;
                }
            }
        }
    } else {
        dst.iter_mut().for_each(|v| *v = 0.0);
        let r = r as isize;
        for y in 0..h {
            let out = &mut dst[y * w..(y + 1) * w];
            let lo = (y as isize - r).max(0) as usize;
            let hi = (y as isize + r).min(h as isize - 1) as usize;
            for yy in lo..=hi {
                let kv = k[(yy as isize - y as isize + r) as usize];
                let row = &src[yy * w..(yy + 1) * w];
                for (o, &s) in out.iter_mut().zip(row) {
                    *o += kv * s;
                }
            }
        }
    }
}

/// Running mean of side `size` (odd) along rows or columns, edges repeated; `trunc` truncates
/// each output to an integer (scipy on an integer array). Column passes run row by row over
/// all columns at once (cache-friendly), with exact running sums on integer counts.
fn boxcar_pass(
    src: &[f32],
    dst: &mut [f32],
    w: usize,
    h: usize,
    size: usize,
    along_x: bool,
    trunc: bool,
) {
    let r = (size / 2) as isize;
    let size_f = size as f64;
    if along_x {
        // Rows become columns and back, so that the running sums run over whole rows at once
        // (the column pass below, vectorized) instead of along each row.
        let mut t = vec![0.0f32; w * h];
        let mut u = vec![0.0f32; w * h];
        transpose(src, &mut t, w, h);
        boxcar_pass(&t, &mut u, h, w, size, false, trunc);
        transpose(&u, dst, h, w);
    } else {
        let row = |i: isize| &src[i.clamp(0, h as isize - 1) as usize * w..][..w];
        let mut acc = vec![0.0f64; w];
        for i in -r..=r {
            for (a, &v) in acc.iter_mut().zip(row(i)) {
                *a += v as f64;
            }
        }
        for y in 0..h {
            let out = &mut dst[y * w..(y + 1) * w];
            for (o, &a) in out.iter_mut().zip(&acc) {
                let mean = a / size_f;
                *o = if trunc { mean.trunc() } else { mean } as f32;
            }
            let (add, sub) = (row(y as isize + r + 1), row(y as isize - r));
            for ((a, &p), &m) in acc.iter_mut().zip(add).zip(sub) {
                *a += p as f64 - m as f64;
            }
        }
    }
}

/// `dst` (h × w) = `src` (w × h) transposed, in 16 × 16 tiles.
fn transpose(src: &[f32], dst: &mut [f32], w: usize, h: usize) {
    const T: usize = 16;
    for y0 in (0..h).step_by(T) {
        for x0 in (0..w).step_by(T) {
            for y in y0..(y0 + T).min(h) {
                for x in x0..(x0 + T).min(w) {
                    dst[x * h + y] = src[y * w + x];
                }
            }
        }
    }
}

/// Three passes of a running box along each axis approximating a Gaussian of σ px (box sides
/// chosen so the variances add up to σ²; zero outside the image, as the exact kernel).
fn box_blur3(src: &[f32], dst: &mut [f32], tmp: &mut [f32], w: usize, h: usize, sigma: f64) {
    // Side n (odd) of one box has variance (n² − 1)/12; three of them: (n² − 1)/4 = σ².
    let n = ((((4.0 * sigma * sigma) + 1.0).sqrt()).round() as usize) | 1;
    // Ping-pong between the two buffers: x, x, x, then y, y, y; the result ends in `dst`.
    box_zero(src, dst, w, h, n, true);
    box_zero(dst, tmp, w, h, n, true);
    box_zero(tmp, dst, w, h, n, true);
    box_zero(dst, tmp, w, h, n, false);
    box_zero(tmp, dst, w, h, n, false);
    box_zero(dst, tmp, w, h, n, false);
    dst.copy_from_slice(tmp);
}

/// Running mean of side `size` (odd) with zeros outside the image; column passes run row by
/// row over all columns at once.
fn box_zero(src: &[f32], dst: &mut [f32], w: usize, h: usize, size: usize, along_x: bool) {
    let r = (size / 2) as isize;
    let inv = 1.0 / size as f32;
    if along_x {
        let mut pre = vec![0.0f64; w + 1];
        for y in 0..h {
            let row = &src[y * w..(y + 1) * w];
            let out = &mut dst[y * w..(y + 1) * w];
            for (i, &v) in row.iter().enumerate() {
                pre[i + 1] = pre[i] + v as f64;
            }
            for (i, o) in out.iter_mut().enumerate() {
                let i = i as isize;
                let (a, b) = (
                    (i - r).max(0) as usize,
                    ((i + r + 1).min(w as isize)) as usize,
                );
                *o = (pre[b] - pre[a]) as f32 * inv;
            }
        }
    } else {
        let mut acc = vec![0.0f32; w];
        for i in 0..=r.min(h as isize - 1) {
            for (a, &v) in acc.iter_mut().zip(&src[i as usize * w..][..w]) {
                *a += v;
            }
        }
        for y in 0..h as isize {
            let out = &mut dst[y as usize * w..][..w];
            for (o, &a) in out.iter_mut().zip(&acc) {
                *o = a * inv;
            }
            let add = y + r + 1;
            if add < h as isize {
                for (a, &v) in acc.iter_mut().zip(&src[add as usize * w..][..w]) {
                    *a += v;
                }
            }
            let sub = y - r;
            if sub >= 0 {
                for (a, &v) in acc.iter_mut().zip(&src[sub as usize * w..][..w]) {
                    *a -= v;
                }
            }
        }
    }
}

/// The bandpassed image in input counts (float), trackpy's `bandpass`.
pub fn bandpass(
    raw: &[f32],
    w: usize,
    h: usize,
    p: &BandpassParams,
    integer_input: bool,
) -> Vec<f32> {
    let mut tmp = vec![0.0f32; w * h];
    let mut low = vec![0.0f32; w * h];
    if p.noise_size > 2.5 {
        // Wide lowpass: three running boxes whose variances add up to σ² (a Gaussian to a few
        // per cent, at a cost independent of σ). Below σ = 2.5 px the odd box sides round too
        // coarsely (σ = 1.75 came out 2.45, merging the grains of a raft): exact kernel there.
        box_blur3(raw, &mut low, &mut tmp, w, h, p.noise_size);
    } else if p.noise_size > 0.0 {
        let k = gaussian_kernel(p.noise_size);
        // scipy filters axis 0 (columns, along y) first, then axis 1.
        correlate(raw, &mut tmp, w, h, &k, false);
        correlate(&tmp, &mut low, w, h, &k, true);
    } else {
        low.copy_from_slice(raw);
    }
    let mut bg = vec![0.0f32; w * h];
    if p.smoothing_size > 1 {
        boxcar_pass(raw, &mut tmp, w, h, p.smoothing_size, false, integer_input);
        boxcar_pass(&tmp, &mut bg, w, h, p.smoothing_size, true, integer_input);
    } else {
        bg.copy_from_slice(raw);
    }
    let t = p.threshold as f32;
    for (l, b) in low.iter_mut().zip(&bg) {
        let v = *l - *b;
        *l = if v >= t { v } else { 0.0 };
    }
    low
}

/// Rescales so the maximum maps to `gamut` and truncates (trackpy's `convert_to_int`).
pub fn to_gamut(image: &mut [f32], gamut: f32) -> f64 {
    let max = image.iter().cloned().fold(0.0f32, f32::max) as f64;
    let scale = if max == 0.0 { 1.0 } else { gamut as f64 / max };
    for v in image.iter_mut() {
        // Through i32 (values ≤ 65535): the same truncation as i64, but vectorized.
        *v = ((*v as f64).max(0.0) * scale) as i32 as f32;
    }
    scale
}

/// Runs the whole stage on one frame.
pub fn prepare(
    pixels: &[f32],
    w: usize,
    h: usize,
    max_value: f32,
    inverted: bool,
    p: &BandpassParams,
) -> Prepared {
    let raw = invert(pixels, max_value, inverted);
    let integer_input = raw.iter().all(|v| v.fract() == 0.0);
    let mut image = bandpass(&raw, w, h, p, integer_input);
    let gamut = if max_value <= 255.0 { 255.0 } else { 65535.0 };
    let scale = to_gamut(&mut image, gamut);
    Prepared {
        width: w,
        height: h,
        raw,
        image,
        scale,
        gamut,
        detect: None,
    }
}

/// [`prepare`] on 2 × 2 binned pixels (σ and box halved): four times less work for grains of
/// 10 px and more, whose detection and characterization do not need full resolution (the
/// sub-pixel fit uses the full-resolution raw counts). `image` is left empty (see `detect`).
pub fn prepare_binned(
    pixels: &[f32],
    w: usize,
    h: usize,
    max_value: f32,
    inverted: bool,
    p: &BandpassParams,
) -> Prepared {
    let raw = invert(pixels, max_value, inverted);
    let (bw, bh) = (w / 2, h / 2);
    let mut small = vec![0.0f32; bw * bh];
    for y in 0..bh {
        let (r0, r1) = (
            &raw[2 * y * w..][..2 * bw],
            &raw[(2 * y + 1) * w..][..2 * bw],
        );
        for (x, o) in small[y * bw..(y + 1) * bw].iter_mut().enumerate() {
            *o = 0.25 * (r0[2 * x] + r0[2 * x + 1] + r1[2 * x] + r1[2 * x + 1]);
        }
    }
    let half = BandpassParams {
        noise_size: p.noise_size / 2.0,
        smoothing_size: (p.smoothing_size / 2) | 1,
        threshold: p.threshold,
    };
    let mut det = bandpass(&small, bw, bh, &half, false);
    let gamut = if max_value <= 255.0 { 255.0 } else { 65535.0 };
    let scale = to_gamut(&mut det, gamut);
    Prepared {
        width: w,
        height: h,
        raw,
        image: Vec::new(),
        scale,
        gamut,
        detect: Some((det, bw, bh)),
    }
}

/// Skewness of the frame after removing a boxcar background: dark features give a negative
/// tail, bright ones a positive tail. Used by `--invert auto`.
pub fn feature_skew(pixels: &[f32], w: usize, h: usize, diameter: f64) -> f64 {
    let size = (2.0 * diameter).round() as usize | 1;
    let mut tmp = vec![0.0f32; w * h];
    let mut bg = vec![0.0f32; w * h];
    boxcar_pass(pixels, &mut tmp, w, h, size, false, false);
    boxcar_pass(&tmp, &mut bg, w, h, size, true, false);
    // Smooth at a quarter diameter so the texture of small grains averages out.
    let k = gaussian_kernel((diameter / 4.0).max(1.0));
    let mut d: Vec<f32> = pixels.iter().zip(&bg).map(|(p, b)| p - b).collect();
    correlate(&d, &mut tmp, w, h, &k, false);
    correlate(&tmp, &mut d, w, h, &k, true);
    let n = d.len() as f64;
    let mean = d.iter().map(|&v| v as f64).sum::<f64>() / n;
    let (mut m2, mut m3) = (0.0, 0.0);
    for &v in &d {
        let e = v as f64 - mean;
        m2 += e * e;
        m3 += e * e * e;
    }
    m2 /= n;
    m3 /= n;
    if m2 <= 0.0 { 0.0 } else { m3 / m2.powf(1.5) }
}

/// Gaussian smoothing of a frame (used by diameter estimation and kinks).
pub fn gaussian_blur(pixels: &[f32], w: usize, h: usize, sigma: f64) -> Vec<f32> {
    let k = gaussian_kernel(sigma);
    let mut tmp = vec![0.0f32; w * h];
    let mut out = vec![0.0f32; w * h];
    correlate(pixels, &mut tmp, w, h, &k, false);
    correlate(&tmp, &mut out, w, h, &k, true);
    out
}
