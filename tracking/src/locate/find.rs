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

/// Running maximum over offsets `lo..=hi` (lo ≤ 0 ≤ hi) along one line, zero outside
/// (van Herk / Gil-Werman on a zero-padded copy; `buf` are reused scratch buffers).
fn running_max(line: &[f32], out: &mut [f32], lo: isize, hi: isize, buf: &mut [Vec<f32>; 3]) {
    let n = line.len();
    let size = (hi - lo + 1) as usize;
    let pad_l = (-lo) as usize;
    let total = n + size;
    let [padded, g, hb] = buf;
    padded.clear();
    padded.resize(total, 0.0);
    padded[pad_l..pad_l + n].copy_from_slice(line);
    g.resize(total, 0.0);
    hb.resize(total, 0.0);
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
            hb[i] = m;
        }
    }
    for (x, o) in out.iter_mut().enumerate() {
        // Window in padded coordinates: [x, x + size − 1].
        let b = x + size - 1;
        *o = if b < total { hb[x].max(g[b]) } else { hb[x] };
    }
}

/// Grey dilation with a `size`-sided box (scipy's footprint placement: offsets
/// −⌊(size−1)/2⌋ ..= ⌊size/2⌋), zero outside the image; the image must be ≥ 0. Rows by van
/// Herk / Gil-Werman; columns by the same on whole rows at once (cache-friendly).
pub fn box_max(image: &[f32], w: usize, h: usize, size: usize) -> Vec<f32> {
    let size = size.max(1);
    let (lo, hi) = (-(((size - 1) / 2) as isize), (size / 2) as isize);
    let mut tmp = vec![0.0f32; w * h];
    let mut buf = [Vec::new(), Vec::new(), Vec::new()];
    for y in 0..h {
        running_max(
            &image[y * w..(y + 1) * w],
            &mut tmp[y * w..(y + 1) * w],
            lo,
            hi,
            &mut buf,
        );
    }
    // Columns: padded rows −pad_l .. h + (size − pad_l) are zero.
    let pad_l = (-lo) as usize;
    let total = h + size;
    let row = |i: usize| -> Option<&[f32]> {
        (i >= pad_l && i - pad_l < h).then(|| &tmp[(i - pad_l) * w..][..w])
    };
    let mut g = vec![0.0f32; total * w];
    let mut hb = vec![0.0f32; total * w];
    for start in (0..total).step_by(size) {
        let end = (start + size).min(total);
        for i in start..end {
            let (prev, cur) = g.split_at_mut(i * w);
            let cur = &mut cur[..w];
            match row(i) {
                Some(r) => cur.copy_from_slice(r),
                None => cur.iter_mut().for_each(|v| *v = 0.0),
            }
            if i > start {
                for (c, &p) in cur.iter_mut().zip(&prev[(i - 1) * w..]) {
                    *c = c.max(p);
                }
            }
        }
        for i in (start..end).rev() {
            let (cur, next) = hb.split_at_mut((i + 1) * w);
            let cur = &mut cur[i * w..];
            match row(i) {
                Some(r) => cur.copy_from_slice(r),
                None => cur.iter_mut().for_each(|v| *v = 0.0),
            }
            if i + 1 < end {
                for (c, &p) in cur.iter_mut().zip(&next[..w]) {
                    *c = c.max(p);
                }
            }
        }
    }
    let mut out = vec![0.0f32; w * h];
    for y in 0..h {
        let b = y + size - 1;
        let o = &mut out[y * w..(y + 1) * w];
        let hrow = &hb[y * w..(y + 1) * w];
        if b < total {
            for ((o, &a), &c) in o.iter_mut().zip(hrow).zip(&g[b * w..(b + 1) * w]) {
                *o = a.max(c);
            }
        } else {
            o.copy_from_slice(hrow);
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
    let mut out = Vec::new();
    if w <= 2 * margin || h <= 2 * margin {
        return out;
    }
    // A pixel that equals the maximum of its box is at least as bright as its 3×3
    // neighbours: test that cheap condition first, then the box (the same set as comparing
    // with the full grey dilation, at a fraction of the cost).
    let (lo, hi) = (-(((size.max(1) - 1) / 2) as i64), (size.max(1) / 2) as i64);
    for y in margin..h - margin {
        let row = &image[y * w..(y + 1) * w];
        for x in margin..w - margin {
            let v = row[x];
            if (v as f64) <= threshold {
                continue;
            }
            let mut local = true;
            'n: for yy in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                for xx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                    if image[yy * w + xx] > v {
                        local = false;
                        break 'n;
                    }
                }
            }
            if !local {
                continue;
            }
            let (ya, yb) = (
                (y as i64 + lo).max(0) as usize,
                ((y as i64 + hi).min(h as i64 - 1)) as usize,
            );
            let (xa, xb) = (
                (x as i64 + lo).max(0) as usize,
                ((x as i64 + hi).min(w as i64 - 1)) as usize,
            );
            let is_max =
                (ya..=yb).all(|yy| image[yy * w + xa..=yy * w + xb].iter().all(|&u| u <= v));
            if is_max {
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
