//! Find (stage 2 of locate): local maxima of the preprocessed image, as trackpy's
//! `find.grey_dilation` does: a pixel is a candidate when it equals the maximum over a box of
//! side ⌊2·separation/√2⌋ (the largest box inside the separation circle) and exceeds the
//! `percentile`-th percentile of the non-zero pixels; candidates within `margin` px of the edge
//! are dropped. [`where_close`] later removes the dimmer of any two features closer than
//! `separation` (trackpy's `where_close`).
//!
//! The box maximum is separable and uses the van Herk / Gil-Werman running maximum (three
//! comparisons per pixel whatever the box), so the stage costs the same for any diameter.

/// Value at `percentile` (0–100) of the non-zero pixels, numpy's linear interpolation; `None`
/// for an all-black image. Pixels hold integers in `0..=gamut`, so a histogram gives it exactly.
pub fn percentile_threshold(image: &[f32], gamut: f32, percentile: f64) -> Option<f64> {
    let mut hist = vec![0u64; gamut as usize + 1];
    for &v in image {
        if v > 0.0 {
            hist[(v as usize).min(gamut as usize)] += 1;
        }
    }
    let n: u64 = hist.iter().sum();
    if n == 0 {
        return None;
    }
    let k = (n - 1) as f64 * percentile / 100.0;
    let (lo, hi) = (k.floor() as u64, k.ceil() as u64);
    let value_at = |rank: u64| {
        let mut c = 0;
        for (v, &cnt) in hist.iter().enumerate() {
            c += cnt;
            if c > rank {
                return v as f64;
            }
        }
        gamut as f64
    };
    let (a, b) = (value_at(lo), value_at(hi));
    Some(a + (b - a) * (k - lo as f64))
}

/// Running maximum over offsets `lo..=hi` (lo ≤ 0 ≤ hi) along one line, zero outside.
fn running_max(
    line: &[f32],
    out: &mut [f32],
    lo: isize,
    hi: isize,
    g: &mut Vec<f32>,
    hbuf: &mut Vec<f32>,
) {
    let n = line.len();
    let size = (hi - lo + 1) as usize;
    // Pad with zeros so that every window lies inside the padded line.
    let pad_l = (-lo) as usize;
    let total = n + size;
    g.clear();
    g.resize(total, 0.0);
    hbuf.clear();
    hbuf.resize(total, 0.0);
    let mut padded = vec![0.0f32; total];
    padded[pad_l..pad_l + n].copy_from_slice(line);
    for start in (0..total).step_by(size) {
        let end = (start + size).min(total);
        let mut m = f32::MIN;
        for i in start..end {
            m = m.max(padded[i]);
            g[i] = m;
        }
        let mut m = f32::MIN;
        for i in (start..end).rev() {
            m = m.max(padded[i]);
            hbuf[i] = m;
        }
    }
    for (x, o) in out.iter_mut().enumerate() {
        // window in padded coordinates: [x, x + size − 1]
        let a = x;
        let b = x + size - 1;
        *o = if b < total {
            hbuf[a].max(g[b])
        } else {
            hbuf[a]
        };
    }
}

/// Grey dilation with a `size`-sided box (scipy's footprint placement: offsets
/// −⌊(size−1)/2⌋ ..= ⌊size/2⌋), zero outside the image.
pub fn box_max(image: &[f32], w: usize, h: usize, size: usize) -> Vec<f32> {
    let size = size.max(1);
    let (lo, hi) = (-(((size - 1) / 2) as isize), (size / 2) as isize);
    let mut tmp = vec![0.0f32; w * h];
    let (mut g, mut hb) = (Vec::new(), Vec::new());
    for y in 0..h {
        running_max(
            &image[y * w..(y + 1) * w],
            &mut tmp[y * w..(y + 1) * w],
            lo,
            hi,
            &mut g,
            &mut hb,
        );
    }
    let mut out = vec![0.0f32; w * h];
    let mut col = vec![0.0f32; h];
    let mut res = vec![0.0f32; h];
    for x in 0..w {
        for y in 0..h {
            col[y] = tmp[y * w + x];
        }
        running_max(&col, &mut res, lo, hi, &mut g, &mut hb);
        for y in 0..h {
            out[y * w + x] = res[y];
        }
    }
    out
}

/// Local maxima as (row, column), in row-major order, trackpy's `grey_dilation` with
/// `precise=False`. `margin` is in px from each edge.
pub fn local_maxima(
    image: &[f32],
    w: usize,
    h: usize,
    gamut: f32,
    separation: f64,
    percentile: f64,
    margin: usize,
) -> Vec<(usize, usize)> {
    let Some(threshold) = percentile_threshold(image, gamut, percentile) else {
        return Vec::new();
    };
    let size = (2.0 * separation / std::f64::consts::SQRT_2) as usize;
    let dil = box_max(image, w, h, size);
    let mut out = Vec::new();
    if w <= 2 * margin || h <= 2 * margin {
        return out;
    }
    for y in margin..h - margin {
        for x in margin..w - margin {
            let v = image[y * w + x];
            if v as f64 > threshold && v == dil[y * w + x] {
                out.push((y, x));
            }
        }
    }
    out
}

/// Indices of features to drop: of every pair closer than `separation` (px), the one with the
/// lower `intensity` (trackpy's `where_close`; ties drop the one nearer the top left). Sorted.
pub fn where_close(y: &[f64], x: &[f64], separation: f64, intensity: &[f64]) -> Vec<usize> {
    let n = x.len();
    if n == 0 || separation <= 0.0 {
        return Vec::new();
    }
    let cell = separation;
    let key = |i: usize| ((y[i] / cell).floor() as i64, (x[i] / cell).floor() as i64);
    let mut grid: std::collections::BTreeMap<(i64, i64), Vec<usize>> =
        std::collections::BTreeMap::new();
    for i in 0..n {
        grid.entry(key(i)).or_default().push(i);
    }
    let lim = 1.0 - 1e-7;
    let mut drop = vec![false; n];
    for i in 0..n {
        let (cy, cx) = key(i);
        for dy in -1..=1 {
            for dx in -1..=1 {
                if let Some(list) = grid.get(&(cy + dy, cx + dx)) {
                    for &j in list {
                        if j <= i {
                            continue;
                        }
                        let d = (((y[i] - y[j]) / separation).powi(2)
                            + ((x[i] - x[j]) / separation).powi(2))
                        .sqrt();
                        if d <= lim {
                            let victim = if intensity[i] > intensity[j] {
                                j
                            } else if intensity[i] < intensity[j] {
                                i
                            } else if (y[i] + x[i]) > (y[j] + x[j]) {
                                j
                            } else {
                                i
                            };
                            drop[victim] = true;
                        }
                    }
                }
            }
        }
    }
    (0..n).filter(|&i| drop[i]).collect()
}
