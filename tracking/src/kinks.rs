//! Kinks: the boundaries between the two f/2 domains of the layer, as polylines x(y) in px.
//!
//! In an f/2 state the two sides of a kink land in alternate periods, so a strobed frame shows
//! them with different brightness (and a frame one period T later shows them swapped). Per
//! frame:
//! 1. [`profile`]: the frame is averaged in blocks of `block_x` × `block_y` px, and each row of
//!    blocks becomes a profile across x by the median of `window` block rows around it (robust
//!    to large grains that cover part of the window), smoothed along x by a Gaussian of
//!    `smooth_px`;
//! 2. with `period_frames` = N > 0 the profile used is this frame's minus the one N frames
//!    earlier (the sign of the change tells the domains apart, independent of illumination),
//!    or, with `periods` = M > 2, the f/2 demodulation over M periods (contrast against the
//!    grains' texture grows as √M);
//! 3. [`detect`]: the profile values split into two classes by Otsu's threshold; the split is
//!    accepted as two domains only when the class means differ by more than `min_contrast`
//!    within-class standard deviations. Each profile row is scanned for crossings of the
//!    threshold with hysteresis (a quarter of the class difference), located to sub-pixel by
//!    linear interpolation;
//! 4. crossings are chained from row to row (optimal assignment, steps < `max_step_px`, same
//!    direction of crossing); chains spanning at least `min_length_frac` of the frame height are
//!    kinks, smoothed by a running median of 5 along y;
//! 5. [`KinkTracker`] gives each kink an id that persists from frame to frame (optimal
//!    assignment on the mean |Δx| over common rows, up to `search_px`).
//!
//! Points are written every `block_y` px of y (4 by default), at row centres; where grains
//! hide the kink, the points are interpolated along y between the rows on either side.
//!
//! Steps 3–4 are [`KinkMethod::Crossing`]; [`KinkMethod::Ramp`] ([`ramp`]) fits a domain model
//! (two plateaus and a linear transition) to the demodulated profile instead, for wide
//! transitions such as a DEM layer's kink with a raft of large grains on it. The default,
//! [`KinkMethod::Auto`], chooses between them frame by frame by the transition's width.

use crate::frame::Frame;
use crate::link::assign::hungarian;

pub mod ramp;
pub mod shape;
mod step;

/// How a (demodulated) profile becomes kink lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum KinkMethod {
    /// Threshold crossings chained along y (curved kinks, sharp transitions); the profile of
    /// the last `periods` periods; located grains masked out.
    Crossing,
    /// Least-squares domain model across x (wide transitions; smooth x(y) lines); the profile of
    /// `periods` periods centred on the frame; grains not masked (a raft that does not
    /// alternate is part of the transition).
    Ramp,
    /// Single frames (`period_frames` = 0): the crossing method. With f/2 demodulation: the
    /// ramp's profile (centred window, grains not masked), and per frame the crossing method
    /// where the transition is sharp, the ramp method where it is wide: wider than
    /// [`AUTO_WIDE_SMOOTHINGS`] × `smooth_px`, measured by ramp fits on strips of the profile
    /// ([`ramp::transition_width`]). Sharp steps are located better by the crossings (on the
    /// second frame model's f/2 layer, 0.94 against 1.33 px); on a wide one the crossing wanders
    /// over the transition with the texture (the demo's DEM frames: 29.7 against 5.0 px).
    Auto,
}

/// [`KinkMethod::Auto`]: a transition wider than this many `smooth_px` goes to the ramp method.
/// Measured widths (`smooth_px` = 4): see docs/tracking.md.
pub const AUTO_WIDE_SMOOTHINGS: f64 = 6.0;

/// Kink detection parameters (px, frames).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct KinkParams {
    /// Block width, px.
    pub block_x: usize,
    /// Block height = spacing of kink points along y, px.
    pub block_y: usize,
    /// Block rows in the median window.
    pub window: usize,
    /// Gaussian smoothing of the profile along x, px.
    pub smooth_px: f64,
    /// Least domain contrast, in within-domain standard deviations of the profile.
    pub min_contrast: f64,
    /// Least kink length, as a fraction of the frame height.
    pub min_length_frac: f64,
    /// Largest x step between successive kink points, px.
    pub max_step_px: f64,
    /// Largest mean |Δx| of one kink between frames, px.
    pub search_px: f64,
    /// Frames per drive period T for the difference method (0: brightness only).
    pub period_frames: usize,
    /// With `period_frames` = N > 0: the profile used is the f/2 demodulation over this many
    /// periods M ≥ 2, Σ_{j<M} (−1)^j P(k − jN) / M (M = 2: this frame minus the one a period
    /// earlier). The grains' texture changes from period to period while the domains swap, so
    /// the domain contrast grows as √M against the texture (a moving kink is blurred by its
    /// displacement over M periods).
    pub periods: usize,
    /// Detect kinks at all.
    pub enabled: bool,
    /// Crossing or ramp fit.
    pub method: KinkMethod,
    /// Ramp method: widest transition fitted, px.
    pub ramp_max_px: f64,
    /// Ramp method: height of the strips whose centres give the kink's tilt, px.
    pub strip_px: f64,
    /// Ramp method: narrowest domain either side of a kink, px.
    pub min_domain_px: f64,
}

impl KinkParams {
    /// Periods of profiles used before and after the frame's own: (back, ahead). The crossing
    /// method uses the last M − 1; the ramp method a window centred on the frame: M/2 periods
    /// either side (M + 1 profiles for an even M, the two ends at half weight, see
    /// [`KinkParams::end_weight`]), so that the window's centre is the frame's own time.
    pub fn window(&self) -> (usize, usize) {
        let m = self.periods.max(2);
        match self.method {
            KinkMethod::Crossing => (m - 1, 0),
            KinkMethod::Ramp | KinkMethod::Auto => (m / 2, m / 2),
        }
    }

    /// The weight of the profile `j` periods from the frame's own in the demodulation. The
    /// centred window of an even M holds M + 1 profiles whose two ends (j = ±M/2, the same
    /// parity) weigh ½ each, so the signs still cancel what the domains share and the weights
    /// sum to M. With the M profiles of before (j = −(M/2 − 1)…M/2) the window's centre sat
    /// half a period after the frame: on the demo's moving kink (16 periods, one frame a
    /// period) the lines led the truth by 0.52 frames × the kink's speed.
    pub fn end_weight(&self, j: i64) -> f32 {
        let m = self.periods.max(2) as i64;
        let centred = matches!(self.method, KinkMethod::Ramp | KinkMethod::Auto);
        if centred && m % 2 == 0 && j.abs() == m / 2 {
            0.5
        } else {
            1.0
        }
    }
}

impl Default for KinkParams {
    fn default() -> Self {
        KinkParams {
            block_x: 2,
            block_y: 4,
            window: 5,
            smooth_px: 4.0,
            min_contrast: 5.0,
            min_length_frac: 0.5,
            max_step_px: 8.0,
            search_px: 40.0,
            period_frames: 0,
            periods: 2,
            enabled: true,
            method: KinkMethod::Auto,
            ramp_max_px: 160.0,
            strip_px: 20.0,
            min_domain_px: 48.0,
        }
    }
}

/// A profile grid: one smoothed row across x per block row.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// Block rows.
    pub rows: usize,
    /// Block columns.
    pub cols: usize,
    /// Values, `rows × cols`.
    pub v: Vec<f32>,
    /// Block width, px.
    pub block_x: usize,
    /// Block height, px.
    pub block_y: usize,
}

impl Profile {
    /// `self − earlier`, element-wise.
    pub fn minus(&self, earlier: &Profile) -> Profile {
        let mut p = self.clone();
        for (a, b) in p.v.iter_mut().zip(&earlier.v) {
            *a -= b;
        }
        p
    }
    /// The f/2 demodulation Σ_j (−1)^j P_j / M of profiles one period apart, newest first.
    pub fn demodulate(newest_first: &[&Profile]) -> Option<Profile> {
        let signed: Vec<(i64, &Profile)> = newest_first
            .iter()
            .enumerate()
            .map(|(j, p)| (j as i64, *p))
            .collect();
        Self::demodulate_at(&signed)
    }
    /// The f/2 demodulation Σ_j (−1)^j P_j / M of profiles j periods from the frame's own
    /// (j signed: earlier or later; only its parity matters), with the sign of the frame's own
    /// (j = 0), or of the first given when it is missing.
    pub fn demodulate_at(profiles: &[(i64, &Profile)]) -> Option<Profile> {
        let weighted: Vec<(i64, f32, &Profile)> =
            profiles.iter().map(|&(j, p)| (j, 1.0, p)).collect();
        Self::demodulate_weighted(&weighted)
    }
    /// [`Profile::demodulate_at`] with a weight per profile: Σ_j (−1)^j w_j P_j / Σ_j w_j.
    pub fn demodulate_weighted(profiles: &[(i64, f32, &Profile)]) -> Option<Profile> {
        let (j0, w0, first) = *profiles.iter().find(|q| q.0 == 0).or(profiles.first())?;
        let mut p = first.clone();
        if w0 != 1.0 {
            for a in &mut p.v {
                *a *= w0;
            }
        }
        let mut m = w0;
        for &(j, w, q) in profiles {
            if j == j0 {
                continue;
            }
            m += w;
            let sign = if (j - j0) % 2 == 0 { w } else { -w };
            for (a, b) in p.v.iter_mut().zip(&q.v) {
                *a += sign * b;
            }
        }
        for a in &mut p.v {
            *a /= m;
        }
        Some(p)
    }
    /// x (px) of the centre of block column `c` (fractional allowed).
    pub(crate) fn x_of(&self, c: f64) -> f64 {
        c * self.block_x as f64 + 0.5 * (self.block_x as f64 - 1.0)
    }
    /// y (px) of the centre of block row `r`.
    pub(crate) fn y_of(&self, r: usize) -> f64 {
        r as f64 * self.block_y as f64 + 0.5 * (self.block_y as f64 - 1.0)
    }
}

/// One kink line: points (y, x), px, ordered by y.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct KinkLine {
    /// Rows, px.
    pub y: Vec<f64>,
    /// Columns, px.
    pub x: Vec<f64>,
}

/// Step 1: the block-median profile of a frame. Pixels within `radius` + 2 px of a located
/// grain (`grains` as (y, x)) are left out, so that grains, and a raft sitting on the kink,
/// do not pass for a domain; profile values with no layer pixel behind them are NaN, and the
/// crossing search interpolates across them.
pub fn profile(frame: &Frame, p: &KinkParams, grains: &[(f64, f64)], radius: f64) -> Profile {
    let (w, h) = (frame.width, frame.height);
    let (bx, by) = (p.block_x.max(1), p.block_y.max(1));
    let (cols, rows) = (w / bx, h / by);
    // Block sums over all pixels, then blocks whose centre lies within `radius` + 2 px of a
    // grain are left out (about the blocks that are more than half covered).
    let mut blocks = vec![0.0f32; rows * cols];
    for r in 0..rows {
        for yy in r * by..(r + 1) * by {
            let line = &frame.pixels[yy * w..yy * w + cols * bx];
            let out = &mut blocks[r * cols..(r + 1) * cols];
            if bx == 2 {
                for (o, pair) in out.iter_mut().zip(line.chunks_exact(2)) {
                    *o += pair[0] + pair[1];
                }
            } else {
                for (o, chunk) in out.iter_mut().zip(line.chunks_exact(bx)) {
                    *o += chunk.iter().sum::<f32>();
                }
            }
        }
    }
    let inv = 1.0 / (bx * by) as f32;
    blocks.iter_mut().for_each(|v| *v *= inv);
    let reach = radius + 2.0;
    let centre = |i: usize, b: usize| i as f64 * b as f64 + 0.5 * (b as f64 - 1.0);
    for &(gy, gx) in grains {
        let (ra, rb) = (
            ((gy - reach) / by as f64).floor().max(0.0) as usize,
            (((gy + reach) / by as f64).ceil().max(0.0) as usize).min(rows),
        );
        let (ca, cb) = (
            ((gx - reach) / bx as f64).floor().max(0.0) as usize,
            (((gx + reach) / bx as f64).ceil().max(0.0) as usize).min(cols),
        );
        for r in ra..rb {
            for c in ca..cb {
                if (centre(r, by) - gy).powi(2) + (centre(c, bx) - gx).powi(2) <= reach * reach {
                    blocks[r * cols + c] = f32::NAN;
                }
            }
        }
    }
    let half = p.window / 2;
    let mut med = vec![f32::NAN; rows * cols];
    // Each window's values present, insertion-sorted as `total_cmp` keys (integers ordered as
    // `f32::total_cmp` orders the floats): a handful per window, cheaper than a selection.
    let key = |v: f32| {
        let b = v.to_bits() as i32;
        b ^ (((b >> 31) as u32) >> 1) as i32
    };
    let unkey = |k: i32| f32::from_bits((k ^ (((k >> 31) as u32) >> 1) as i32) as u32);
    let mut buf: Vec<i32> = vec![0; 2 * half + 1];
    for r in 0..rows {
        let (lo, hi) = (
            r.saturating_sub(half),
            (r + half).min(rows.saturating_sub(1)),
        );
        for c in 0..cols {
            let mut n = 0;
            for rr in lo..=hi {
                let v = blocks[rr * cols + c];
                if v.is_nan() {
                    continue;
                }
                let k = key(v);
                let mut i = n;
                while i > 0 && buf[i - 1] > k {
                    buf[i] = buf[i - 1];
                    i -= 1;
                }
                buf[i] = k;
                n += 1;
            }
            if n > 0 {
                med[r * cols + c] = unkey(buf[n / 2]);
            }
        }
    }
    // Smooth along x (normalised over the values present): the values (0 where absent) and
    // the presence (1 or 0) are correlated with the kernel one tap at a time over the row.
    let sigma = p.smooth_px / bx as f64;
    if sigma > 0.3 {
        let k = crate::locate::preprocess::gaussian_kernel(sigma);
        let kr = k.len() / 2;
        let mut out = vec![f32::NAN; rows * cols];
        let (mut val, mut has) = (vec![0.0f32; cols + 2 * kr], vec![0.0f32; cols + 2 * kr]);
        let (mut s, mut ws) = (vec![0.0f32; cols], vec![0.0f32; cols]);
        for r in 0..rows {
            let row = &med[r * cols..(r + 1) * cols];
            for (c, &v) in row.iter().enumerate() {
                let present = !v.is_nan();
                val[kr + c] = if present { v } else { 0.0 };
                has[kr + c] = if present { 1.0 } else { 0.0 };
            }
            s.iter_mut().for_each(|x| *x = 0.0);
            ws.iter_mut().for_each(|x| *x = 0.0);
            for (i, &kv) in k.iter().enumerate() {
                for ((a, b), (&v, &hv)) in s
                    .iter_mut()
                    .zip(ws.iter_mut())
                    .zip(val[i..i + cols].iter().zip(&has[i..i + cols]))
                {
                    *a += kv * v;
                    *b += kv * hv;
                }
            }
            let o = &mut out[r * cols..(r + 1) * cols];
            for c in 0..cols {
                if !row[c].is_nan() {
                    o[c] = s[c] / ws[c];
                }
            }
        }
        med = out;
    }
    Profile {
        rows,
        cols,
        v: med,
        block_x: bx,
        block_y: by,
    }
}

/// Otsu's two-class split of `v`: (threshold, low mean, high mean, within-class σ).
fn otsu(v: &[f32]) -> Option<(f64, f64, f64, f64)> {
    let v: Vec<f32> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    let v = &v[..];
    if v.len() < 4 {
        return None;
    }
    let (mn, mx) = v
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    if mx <= mn {
        return None;
    }
    const BINS: usize = 256;
    let mut hist = vec![0f64; BINS];
    let scale = (BINS - 1) as f64 / (mx - mn) as f64;
    for &x in v {
        hist[((x - mn) as f64 * scale) as usize] += 1.0;
    }
    let centre = |i: usize| mn as f64 + i as f64 / scale;
    let n: f64 = hist.iter().sum();
    let total: f64 = hist.iter().enumerate().map(|(i, c)| c * centre(i)).sum();
    let (mut best, mut split, mut n0, mut s0) = (-1.0, 0, 0.0, 0.0);
    for i in 0..BINS - 1 {
        n0 += hist[i];
        s0 += hist[i] * centre(i);
        if n0 == 0.0 || n0 == n {
            continue;
        }
        let (m0, m1) = (s0 / n0, (total - s0) / (n - n0));
        let between = n0 * (n - n0) * (m0 - m1).powi(2);
        if between > best {
            best = between;
            split = i;
        }
    }
    let t = centre(split) + 0.5 / scale;
    let (mut a, mut na, mut b, mut nb) = (0.0, 0.0, 0.0, 0.0);
    for &x in v {
        if (x as f64) < t {
            a += x as f64;
            na += 1.0;
        } else {
            b += x as f64;
            nb += 1.0;
        }
    }
    if na == 0.0 || nb == 0.0 {
        return None;
    }
    let (ma, mb) = (a / na, b / nb);
    let mut var = 0.0;
    for &x in v {
        let m = if (x as f64) < t { ma } else { mb };
        var += (x as f64 - m).powi(2);
    }
    Some((t, ma, mb, (var / n).sqrt()))
}

/// A threshold crossing in one profile row.
#[derive(Debug, Clone, Copy)]
struct Crossing {
    x: f64,
    rising: bool,
}

fn row_crossings(row: &[f32], prof: &Profile, t: f64, hyst: f64) -> Vec<Crossing> {
    let mut out = Vec::new();
    let mut state: Option<bool> = None; // Some(true) = high
    let mut last_cross: Option<f64> = None;
    let mut prev: Option<(usize, f64)> = None; // last value present
    for c in 0..row.len() {
        let v = row[c] as f64;
        if v.is_nan() {
            continue;
        }
        if let Some((pc, u)) = prev
            && (u - t) * (v - t) <= 0.0
            && u != v
        {
            // A crossing hidden under grains (a gap of more than 2 blocks) is not placed: the
            // chain bridges it and the line is interpolated along y there.
            last_cross = if c - pc <= 2 {
                Some(prof.x_of(pc as f64 + (c - pc) as f64 * (t - u) / (v - u)))
            } else {
                None
            };
        }
        prev = Some((c, v));
        let now = if v > t + hyst {
            Some(true)
        } else if v < t - hyst {
            Some(false)
        } else {
            None
        };
        if let Some(s) = now {
            if let (Some(prev), Some(x)) = (state, last_cross)
                && prev != s
            {
                out.push(Crossing { x, rising: s });
            }
            state = Some(s);
            last_cross = None;
        }
    }
    out
}

/// Steps 3–4: the kinks of one profile (a frame's, or a difference of two), by `p.method`.
pub fn detect(prof: &Profile, p: &KinkParams) -> Vec<KinkLine> {
    detect_found(prof, p).0
}

/// Which rule found a frame's kink lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FoundBy {
    /// The crossing method's one threshold (Otsu's split of the profile).
    Level,
    /// The crossing method's fallback: local steps ([`step`]).
    LocalStep,
    /// The ramp method (asked for, or chosen by [`KinkMethod::Auto`]).
    Ramp,
    /// No line.
    NoLine,
}

/// [`detect`], and which rule found the lines.
pub fn detect_found(prof: &Profile, p: &KinkParams) -> (Vec<KinkLine>, FoundBy) {
    let lines = match p.method {
        KinkMethod::Crossing => return detect_crossings(prof, p),
        KinkMethod::Ramp => ramp::detect_ramp(prof, p),
        KinkMethod::Auto => {
            if !auto_is_wide(prof, p) {
                return detect_crossings(prof, p);
            }
            ramp::detect_ramp(prof, p)
        }
    };
    let by = if lines.is_empty() {
        FoundBy::NoLine
    } else {
        FoundBy::Ramp
    };
    (lines, by)
}

/// [`KinkMethod::Auto`]'s choice: a demodulated profile whose transition is wide.
fn auto_is_wide(prof: &Profile, p: &KinkParams) -> bool {
    p.period_frames > 0
        && ramp::transition_width(prof, p).is_some_and(|w| w > AUTO_WIDE_SMOOTHINGS * p.smooth_px)
}

/// Whether grains are masked out of a frame's profile: by the crossing method, and by the
/// automatic choice on single frames (where it is the crossing method).
pub fn masks_grains(p: &KinkParams) -> bool {
    match p.method {
        KinkMethod::Crossing => true,
        KinkMethod::Ramp => false,
        KinkMethod::Auto => p.period_frames == 0,
    }
}

fn detect_crossings(prof: &Profile, p: &KinkParams) -> (Vec<KinkLine>, FoundBy) {
    if let Some(rows) = level_crossings(prof, p) {
        let lines = chain(rows, prof, p);
        if !lines.is_empty() {
            return (lines, FoundBy::Level);
        }
    }
    // One threshold cannot split the frame (uneven lighting larger than the domain contrast):
    // local steps instead.
    let lines = match step::step_crossings(prof, p.min_contrast, p.smooth_px) {
        Some(rows) => chain(rows, prof, p),
        None => Vec::new(),
    };
    let by = if lines.is_empty() {
        FoundBy::NoLine
    } else {
        FoundBy::LocalStep
    };
    (lines, by)
}

/// Step 3: the crossings of Otsu's threshold in every row, or `None` when its two classes are
/// not distinct domains.
fn level_crossings(prof: &Profile, p: &KinkParams) -> Option<Vec<Vec<Crossing>>> {
    let (t, lo, hi, sw) = otsu(&prof.v)?;
    if hi - lo < p.min_contrast * sw.max(1e-12) {
        return None;
    }
    // A demodulated profile is +δ on one domain and −δ on the other (the domains swap every
    // period), so the kink is its zero crossing: the centre of a wide transition, where Otsu's
    // threshold, pulled by unequal domain areas, would sit to one side of it.
    let t = if p.period_frames > 0 { 0.0 } else { t };
    let hyst = 0.25 * (hi - lo);
    Some(
        (0..prof.rows)
            .map(|r| row_crossings(&prof.v[r * prof.cols..(r + 1) * prof.cols], prof, t, hyst))
            .collect(),
    )
}

/// Step 4: crossings chained row by row into lines.
fn chain(rows: Vec<Vec<Crossing>>, prof: &Profile, p: &KinkParams) -> Vec<KinkLine> {
    // Chain crossings row by row.
    struct Chain {
        pts: Vec<(usize, f64)>,
        rising: bool,
    }
    let mut chains: Vec<Chain> = Vec::new();
    let mut open: Vec<usize> = Vec::new(); // indices of chains still growing
    let max_gap = 16usize;
    for (r, cs) in rows.iter().enumerate() {
        open.retain(|&k| r - chains[k].pts.last().unwrap().0 <= max_gap);
        let (no, nc) = (open.len(), cs.len());
        let mut taken = vec![false; nc];
        if no > 0 && nc > 0 {
            let cols = nc + no;
            let miss = p.max_step_px.powi(2);
            let mut cost = vec![1e12; no * cols];
            for (i, &k) in open.iter().enumerate() {
                let (lr, lx) = *chains[k].pts.last().unwrap();
                let allowed = p.max_step_px * (r - lr) as f64;
                for (j, c) in cs.iter().enumerate() {
                    let d = (c.x - lx).abs();
                    if c.rising == chains[k].rising && d <= allowed {
                        cost[i * cols + j] = (d / (r - lr) as f64).powi(2);
                    }
                }
                for j in nc..cols {
                    cost[i * cols + j] = miss;
                }
            }
            let (rr, cc) = if no <= cols {
                (no, cols)
            } else {
                unreachable!()
            };
            let col = hungarian(&cost, rr, cc);
            for (i, &j) in col.iter().enumerate() {
                if j < nc && cost[i * cols + j] < 1e11 {
                    chains[open[i]].pts.push((r, cs[j].x));
                    taken[j] = true;
                }
            }
        }
        for (j, c) in cs.iter().enumerate() {
            if !taken[j] {
                chains.push(Chain {
                    pts: vec![(r, c.x)],
                    rising: c.rising,
                });
                open.push(chains.len() - 1);
            }
        }
    }
    // Long enough: spanning `min_length_frac` of the height with points in most of its rows.
    let min_rows = (p.min_length_frac * prof.rows as f64).ceil() as usize;
    let mut lines: Vec<KinkLine> = chains
        .into_iter()
        .filter(|c| {
            let span = c.pts.last().unwrap().0 - c.pts[0].0 + 1;
            span >= min_rows.max(2) && 2 * c.pts.len() >= span
        })
        .map(|c| {
            // Rows the chain bridged (grains over the kink) are filled by linear interpolation
            // along y (measured: cubic Hermite with end slopes from the noisy rows beside a raft
            // did worse).
            let mut pts: Vec<(usize, f64)> = Vec::with_capacity(c.pts.len());
            for win in c.pts.windows(2) {
                let ((r0, x0), (r1, x1)) = (win[0], win[1]);
                for r in r0..r1 {
                    pts.push((r, x0 + (x1 - x0) * (r - r0) as f64 / (r1 - r0) as f64));
                }
            }
            pts.push(*c.pts.last().unwrap());
            let c = Chain {
                pts,
                rising: c.rising,
            };
            let xs: Vec<f64> = c.pts.iter().map(|q| q.1).collect();
            let sm: Vec<f64> = (0..xs.len())
                .map(|i| {
                    let (a, b) = (i.saturating_sub(2), (i + 2).min(xs.len() - 1));
                    let mut v: Vec<f64> = xs[a..=b].to_vec();
                    v.sort_by(|p, q| p.total_cmp(q));
                    v[v.len() / 2]
                })
                .collect();
            KinkLine {
                y: c.pts.iter().map(|q| prof.y_of(q.0)).collect(),
                x: sm,
            }
        })
        .collect();
    lines = without_duplicates(lines, prof.block_y as f64, p.max_step_px);
    lines.sort_by(|a, b| mean(&a.x).total_cmp(&mean(&b.x)));
    lines
}

/// Lines that retrace a longer one (over at least half of their rows, at a mean distance under
/// `max_px`) are dropped: a chain broken by a jump and restarted beside itself.
fn without_duplicates(mut lines: Vec<KinkLine>, dy: f64, max_px: f64) -> Vec<KinkLine> {
    lines.sort_by_key(|l| std::cmp::Reverse(l.y.len()));
    let mut kept: Vec<KinkLine> = Vec::new();
    for l in lines {
        let retraces = kept.iter().any(|k| {
            let d: Vec<f64> =
                l.y.iter()
                    .zip(&l.x)
                    .filter_map(|(y, x)| {
                        let i = ((y - k.y[0]) / dy).round();
                        (i >= 0.0 && (i as usize) < k.y.len()).then(|| (x - k.x[i as usize]).abs())
                    })
                    .collect();
            2 * d.len() >= l.y.len() && mean(&d) < max_px
        });
        if !retraces {
            kept.push(l);
        }
    }
    kept
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Gives kinks ids that persist between frames; a kink missed in up to [`KINK_MEMORY`]
/// frames keeps its id.
#[derive(Debug, Clone, Default)]
pub struct KinkTracker {
    /// (id, line, frames since seen)
    prev: Vec<(usize, KinkLine, usize)>,
    next_id: usize,
}

/// Frames a kink may go unseen and keep its id.
pub const KINK_MEMORY: usize = 3;

impl KinkTracker {
    /// Ids for this frame's `lines`; a line within `search_px` (mean |Δx| over the rows both
    /// have) of one in the previous frame keeps its id.
    pub fn push(&mut self, lines: &[KinkLine], search_px: f64) -> Vec<usize> {
        let (np, nl) = (self.prev.len(), lines.len());
        let mut ids = vec![usize::MAX; nl];
        if np > 0 && nl > 0 {
            let cols = np + nl;
            let mut cost = vec![1e12; nl * cols];
            for (i, l) in lines.iter().enumerate() {
                for (j, (_, q, _)) in self.prev.iter().enumerate() {
                    if let Some(d) = mean_dx(l, q)
                        && d < search_px
                    {
                        cost[i * cols + j] = d * d;
                    }
                }
                for j in np..cols {
                    cost[i * cols + j] = search_px * search_px;
                }
            }
            let col = hungarian(&cost, nl, cols);
            for (i, &j) in col.iter().enumerate() {
                if j < np && cost[i * cols + j] < 1e11 {
                    ids[i] = self.prev[j].0;
                }
            }
        }
        for id in ids.iter_mut() {
            if *id == usize::MAX {
                *id = self.next_id;
                self.next_id += 1;
            }
        }
        let mut next: Vec<(usize, KinkLine, usize)> = ids
            .iter()
            .copied()
            .zip(lines.iter().cloned())
            .map(|(i, l)| (i, l, 0))
            .collect();
        for (id, l, age) in self.prev.drain(..) {
            if !ids.contains(&id) && age < KINK_MEMORY {
                next.push((id, l, age + 1));
            }
        }
        self.prev = next;
        ids
    }
}

fn mean_dx(a: &KinkLine, b: &KinkLine) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0);
    let mut j = 0;
    for i in 0..a.y.len() {
        while j < b.y.len() && b.y[j] < a.y[i] - 1e-9 {
            j += 1;
        }
        if j < b.y.len() && (b.y[j] - a.y[i]).abs() < 1e-9 {
            s += (a.x[i] - b.x[j]).abs();
            n += 1;
        }
    }
    if n == 0 { None } else { Some(s / n as f64) }
}
