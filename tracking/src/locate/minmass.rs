//! The automatic `minmass`: where the grains' masses part from the layer's texture peaks.
//!
//! The candidates of a frame (every local maximum after the bandpass, before the mass cut) are
//! of two kinds: grains, alike, whose masses crowd into one narrow mode, and peaks of the
//! layer's texture, noise and kink band, spread over decades of mass. So [`minmass_evidence`]:
//!
//! 1. smooths the histogram of ln(mass) with a Gaussian kernel of σ = [`BANDWIDTH_LN`] on a
//!    grid of [`GRID`] points;
//! 2. finds its modes and, for every minimum between two modes, the valley's depth: the lower
//!    of the highest density on either side, less the density at the minimum;
//! 3. keeps the valleys whose class above is grain-like (its interquartile range of ln mass
//!    under [`NARROW_LN`], a factor 2) and whose upper mode is at least 3 × the lower one, and
//!    cuts at the deepest of them;
//! 4. with no such valley, the candidates are one class: grains (cut at the foot of the mode,
//!    where the density below it falls under [`CLEAR_VALLEY`] of the mode's: a faint tail is
//!    dropped, clean frames keep all) when their median mass is at least [`GRAIN_OVER_REFERENCE`] × the mass of a disk
//!    of the mask's size filled at the RMS of the bandpassed frame ([`reference_mass`]), else
//!    texture only, and the cut goes above every candidate (no features: a frame with no grains
//!    finds none);
//! 5. calls the choice **ambiguous** (a warning in stderr and `track.toml`) when the chosen
//!    valley is higher than [`CLEAR_VALLEY`] of the smaller peak, or when no grain-like class was found
//!    among several candidates.
//!
//! A run pools the candidates of its first [`POOLED_FRAMES`] frames
//! ([`choose_minmass_pooled`]): a small frame holds too few grains for a histogram (the demo's
//! 384 × 60 px frames, about 8 large grains and 35 candidates a frame, had no grain class on
//! one frame and a valley at the grains' foot on eight). The reference of step 4 is then the
//! median of the frames' references.
//!
//! Masses in input counts; the evidence reports them so, with the histogram.

use super::characterize::Mask;
use super::preprocess::Prepared;
use super::{LocateParams, candidates};
use crate::frame::Frame;

/// Kernel σ of the smoothed log-mass histogram (ln units: a factor 1.16).
pub const BANDWIDTH_LN: f64 = 0.15;
/// Grid points of the smoothed histogram.
pub const GRID: usize = 160;
/// Largest interquartile range of ln mass of a grain class (a factor 2).
pub const NARROW_LN: f64 = std::f64::consts::LN_2;
/// Step 4's threshold. Measured (`tracking/tests/auto_params.rs`, `diagnose_reference`): 0.75
/// and 0.79 on frames of texture only; 1.75 on trackpy's dense colloid frames (one mode with a
/// long faint tail), 3.9 on clean grains half out of the frame (masses over a factor 6).
pub const GRAIN_OVER_REFERENCE: f64 = 1.25;
/// A valley higher than this fraction of the smaller peak is not a clear one. Measured
/// (`tracking/tests/auto_params.rs`): between grains and texture the valley is under 0.002 of
/// the smaller peak in all five cases of the second frame model; the peaks along a kink's
/// brightness step on a frame with no grains make a false class with a valley of 0.41–0.82.
pub const CLEAR_VALLEY: f64 = 0.25;

/// Frames whose candidates a run pools for its automatic `minmass` (the first ones read).
pub const POOLED_FRAMES: usize = 8;

/// What the automatic `minmass` saw and chose (written to `track.toml` as `[minmass_evidence]`).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct MinmassEvidence {
    /// Frames whose candidates were pooled.
    pub frames_pooled: usize,
    /// Candidates with positive mass.
    pub candidates: usize,
    /// The chosen cut, input counts (features need `mass > cut`).
    pub cut: f64,
    /// `bimodal`, `grains_only`, `texture_only` or `too_few`.
    pub verdict: &'static str,
    /// The lower (texture) mode, input counts, where found.
    pub lower_mode: Option<f64>,
    /// The upper (grain) mode, input counts, where found.
    pub upper_mode: Option<f64>,
    /// Smoothed density at the valley over the smaller of the two peaks (0: empty valley).
    pub valley_ratio: Option<f64>,
    /// Step 4's reference mass, input counts.
    pub reference_mass: Option<f64>,
    /// Candidates above the cut.
    pub above_cut: usize,
    /// The choice is not clear-cut (see `warning`).
    pub ambiguous: bool,
    /// Why it is ambiguous, for the user.
    pub warning: Option<String>,
    /// Histogram: bin edges (input counts, log-spaced, one more than `counts`)…
    pub histogram_edges: Vec<f64>,
    /// …and candidates per bin.
    pub histogram_counts: Vec<usize>,
    /// The pooled candidates' masses, input counts (what the preview's histogram draws; not
    /// written to `track.toml`).
    #[serde(skip)]
    pub masses: Vec<f64>,
}

fn quartile_range(sorted: &[f64]) -> f64 {
    let q = |f: f64| sorted[((sorted.len() - 1) as f64 * f).round() as usize];
    q(0.75) - q(0.25)
}

/// The reference mass of step 4: a disk of the characterization mask filled at the RMS of the
/// frame's bandpassed image, input counts.
pub fn reference_mass(prep: &Prepared, diameter: f64) -> f64 {
    let img = match &prep.detect {
        Some((det, _, _)) => det,
        None => &prep.image,
    };
    if img.is_empty() {
        return 0.0;
    }
    let ms = img.iter().map(|&v| (v as f64).powi(2)).sum::<f64>() / img.len() as f64;
    ms.sqrt() / prep.scale * Mask::new((diameter / 2.0).floor() as i64).len() as f64
}

/// The automatic `minmass` chosen on one `frame` with the locate parameters `p` (its
/// `minmass` unused), with the evidence.
pub fn choose_minmass(frame: &Frame, p: &LocateParams) -> MinmassEvidence {
    choose_minmass_pooled(&[frame], p)
}

/// The automatic `minmass` chosen on the candidates of `frames` pooled (a run passes its first
/// [`POOLED_FRAMES`]), with the evidence, which keeps the pooled masses (in the frames' order).
/// The frames are prepared in parallel.
pub fn choose_minmass_pooled(frames: &[&Frame], p: &LocateParams) -> MinmassEvidence {
    use rayon::prelude::*;
    let per: Vec<(Vec<f64>, f64)> = frames
        .par_iter()
        .map(|f| {
            let (c, prep) = candidates(f, p);
            (c.mass, reference_mass(&prep, p.diameter))
        })
        .collect();
    let masses: Vec<f64> = per.iter().flat_map(|(m, _)| m.iter().copied()).collect();
    let mut refs: Vec<f64> = per.iter().map(|&(_, r)| r).collect();
    refs.sort_by(f64::total_cmp);
    let reference = (!refs.is_empty()).then(|| refs[refs.len() / 2]);
    let mut ev = minmass_evidence(&masses, reference);
    ev.frames_pooled = frames.len();
    ev.masses = masses;
    ev
}

/// The automatic `minmass` from candidate masses and the [`reference_mass`] (`None`: a
/// distribution with no valley is taken as grains), with its evidence (module docs).
pub fn minmass_evidence(masses: &[f64], reference: Option<f64>) -> MinmassEvidence {
    let mut l: Vec<f64> = masses
        .iter()
        .filter(|&&m| m > 0.0 && m.is_finite())
        .map(|m| m.ln())
        .collect();
    l.sort_by(|a, b| a.total_cmp(b));
    let mut ev = MinmassEvidence {
        candidates: l.len(),
        reference_mass: reference,
        ..MinmassEvidence::default()
    };
    if l.len() < 4 {
        ev.verdict = "too_few";
        ev.above_cut = l.len();
        return ev;
    }
    let (lo, hi) = (
        l[0] - 3.0 * BANDWIDTH_LN,
        l[l.len() - 1] + 3.0 * BANDWIDTH_LN,
    );
    // The reported histogram: bins of 2 kernel σ.
    let nb = (((hi - lo) / (2.0 * BANDWIDTH_LN)).ceil() as usize).max(1);
    let bw = (hi - lo) / nb as f64;
    ev.histogram_edges = (0..=nb).map(|i| (lo + i as f64 * bw).exp()).collect();
    ev.histogram_counts = vec![0; nb];
    for &v in &l {
        ev.histogram_counts[(((v - lo) / bw) as usize).min(nb - 1)] += 1;
    }
    let step = (hi - lo) / (GRID - 1) as f64;
    let grid: Vec<f64> = (0..GRID).map(|i| lo + i as f64 * step).collect();
    let dens: Vec<f64> = grid
        .iter()
        .map(|&g| {
            l.iter()
                .map(|&v| (-0.5 * ((g - v) / BANDWIDTH_LN).powi(2)).exp())
                .sum()
        })
        .collect();
    let is_max =
        |i: usize| (i == 0 || dens[i] > dens[i - 1]) && (i + 1 == GRID || dens[i] >= dens[i + 1]);
    let modes: Vec<usize> = (0..GRID).filter(|&i| is_max(i)).collect();
    let argmax = |r: std::ops::Range<usize>| {
        r.fold(None, |b: Option<usize>, i| match b {
            Some(j) if dens[j] >= dens[i] => Some(j),
            _ => Some(i),
        })
        .expect("non-empty range")
    };
    // Valleys: the lowest grid point between consecutive modes.
    let mut best: Option<(f64, usize, usize, usize)> = None; // (depth, valley, lower, upper)
    for win in modes.windows(2) {
        let v = argmax_min(&dens, win[0], win[1]);
        let (a, b) = (argmax(0..v), argmax(v..GRID));
        let depth = dens[a].min(dens[b]) - dens[v];
        let cut = grid[v];
        let above: Vec<f64> = l.iter().copied().filter(|&x| x > cut).collect();
        let grainlike =
            above.len() >= 2 && quartile_range(&above) < NARROW_LN && grid[b] - grid[a] > 3f64.ln();
        if grainlike && best.is_none_or(|(d, ..)| depth > d) {
            best = Some((depth, v, a, b));
        }
    }
    match best {
        Some((_, v, a, b)) => {
            ev.verdict = "bimodal";
            ev.cut = grid[v].exp();
            ev.lower_mode = Some(grid[a].exp());
            ev.upper_mode = Some(grid[b].exp());
            let ratio = dens[v] / dens[a].min(dens[b]);
            ev.valley_ratio = Some(ratio);
            if ratio > CLEAR_VALLEY {
                ev.ambiguous = true;
                ev.warning = Some(format!(
                    "automatic minmass {:.1}: no clear valley between the texture's masses (mode {:.1}) and the grains' (mode {:.1}): the valley is {:.0} % of the smaller peak; check the preview (--preview) or give --minmass",
                    ev.cut,
                    grid[a].exp(),
                    grid[b].exp(),
                    100.0 * ratio
                ));
            }
        }
        None if reference.is_none_or(|r| l[l.len() / 2].exp() >= GRAIN_OVER_REFERENCE * r) => {
            ev.verdict = "grains_only";
            let m = argmax(0..GRID);
            ev.upper_mode = Some(grid[m].exp());
            // The foot of the mode: a faint tail (noise, out-of-focus grains) below it is cut
            // where the density falls under CLEAR_VALLEY of the mode's.
            if let Some(foot) = (0..m).rev().find(|&i| dens[i] < CLEAR_VALLEY * dens[m]) {
                ev.cut = grid[foot].exp();
            }
        }
        None => {
            ev.verdict = "texture_only";
            ev.lower_mode = Some(grid[argmax(0..GRID)].exp());
            ev.cut = l[l.len() - 1].exp();
            ev.ambiguous = true;
            ev.warning = Some(format!(
                "automatic minmass: the {} candidates' masses form no grain-like class (alike masses apart from the rest) and are faint (median {:.1}, under {GRAIN_OVER_REFERENCE} x the reference {:.1}), so the cut {:.1} is above all of them and no grain is kept; if the frames have grains, check --diameter and --invert, look at the preview (--preview), or give --minmass",
                l.len(),
                l[l.len() / 2].exp(),
                reference.unwrap_or(0.0),
                ev.cut
            ));
        }
    }
    ev.above_cut = l.iter().filter(|&&x| x.exp() > ev.cut).count();
    ev
}

/// The lowest point of `dens` in `a..=b`.
fn argmax_min(dens: &[f64], a: usize, b: usize) -> usize {
    (a..=b).fold(a, |best, i| if dens[i] < dens[best] { i } else { best })
}
