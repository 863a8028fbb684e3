//! Locate: grains in one frame, in trackpy's stages ([`preprocess`] → [`find`] → [`refine`] →
//! [`characterize`]), with trackpy's parameter names and meanings.
//!
//! `locate` runs, per frame:
//! 1. invert (dark grains) and bandpass ([`preprocess::prepare`]);
//! 2. local maxima at least `separation` apart above the 64th percentile ([`find::local_maxima`]);
//! 3. trackpy's iterative centroid from each maximum ([`refine::centroid`]) and characterize;
//! 4. drop the dimmer of features closer than `separation` ([`find::where_close`]), then those
//!    with `mass ≤ minmass`;
//! 5. for `radial` and `fit`, refine again from the centroid on the raw (inverted) counts, drop
//!    duplicates that converged together and characterize at the new centres;
//! 6. the static error `ep` of every feature from the frame's background noise
//!    ([`uncertainty`], trackpy's estimate).
//!
//! Positions in px (x = column, y = row down, origin at the centre of pixel (0, 0)); masses in
//! input counts (trackpy's).

pub mod characterize;
pub mod disk_fit;
pub mod estimate;
pub mod find;
pub mod minmass;
pub mod periodic;
pub mod preprocess;
pub mod refine;
pub mod uncertainty;

use crate::error::{Result, TrackError};
use crate::frame::Frame;
use characterize::{Character, Mask, characterize};
use disk_fit::{FitScratch, FitSettings};
use preprocess::BandpassParams;

/// How the sub-pixel centre is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RefineMethod {
    /// trackpy's iterative centre of brightness on the bandpassed image.
    Centroid,
    /// Radial symmetry (Parthasarathy 2012) on the raw counts.
    Radial,
    /// Robust least-squares fit of a soft-edged disk on the raw counts (the default: see the
    /// crate docs for the measurements that chose it).
    Fit,
}

impl std::str::FromStr for RefineMethod {
    type Err = TrackError;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "centroid" => Ok(RefineMethod::Centroid),
            "radial" => Ok(RefineMethod::Radial),
            "fit" => Ok(RefineMethod::Fit),
            _ => Err(TrackError::InvalidParameter {
                name: "--refine",
                value: s.into(),
                reason: "one of centroid, radial, fit".into(),
            }),
        }
    }
}

/// Resolved locate parameters for every frame of a run (all px).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LocateParams {
    /// Feature diameter, px; the characterization mask has radius ⌊diameter/2⌋.
    pub diameter: f64,
    /// Features are dark on a bright background (the image is inverted first).
    pub invert: bool,
    /// Minimum centre separation, px (trackpy default diameter + 1).
    pub separation: f64,
    /// Features need `mass > minmass` (input counts).
    pub minmass: f64,
    /// Gaussian σ of the bandpass, px.
    pub noise_size: f64,
    /// Boxcar side of the bandpass background, px (odd).
    pub smoothing_size: usize,
    /// Bandpass clip threshold, input counts.
    pub threshold: f64,
    /// Maxima must exceed this percentile of the non-zero bandpassed pixels.
    pub percentile: f64,
    /// Centroid iterations (trackpy's `max_iterations`).
    pub max_iterations: usize,
    /// Sub-pixel method.
    pub refine: RefineMethod,
    /// Keep grains at and over the edge (partial masks); trackpy drops those within a margin.
    pub edges: bool,
    /// `fit` only: hold the disk's radius at diameter/2 (grains of known size).
    pub fixed_radius: bool,
}

impl LocateParams {
    /// trackpy's `locate(image, diameter, minmass, invert=...)` defaults: separation d + 1,
    /// noise_size 1, smoothing_size d, threshold 1, percentile 64, 10 iterations, centroid,
    /// edge margin.
    pub fn trackpy(diameter: f64, minmass: f64, invert: bool) -> LocateParams {
        LocateParams {
            diameter,
            invert,
            separation: diameter + 1.0,
            minmass,
            noise_size: 1.0,
            smoothing_size: (diameter.round() as usize) | 1,
            threshold: 1.0,
            percentile: 64.0,
            max_iterations: 10,
            refine: RefineMethod::Centroid,
            edges: false,
            fixed_radius: false,
        }
    }

    /// kinkseg's defaults for granular frames: separation 0.35 d (touching grains in a raft are
    /// one diameter apart, and a glass grain's highlight can push the maximum of the smoothed
    /// grain a quarter diameter off its centre; duplicates on one grain merge after the fit), a
    /// lowpass of σ = d/4 (it calms the small grains' texture and keeps
    /// a maximum near the centre of every grain of a raft, whose gaps it darkens), a background
    /// box of 8d + 1 (wide enough that a raft's inner grains are not subtracted away), no
    /// percentile cut (`minmass` does that job: a raft's inner grains are fainter than its
    /// rim in the bandpassed image), edge grains kept, and `refine`.
    pub fn granular(
        diameter: f64,
        minmass: f64,
        invert: bool,
        refine: RefineMethod,
    ) -> LocateParams {
        LocateParams {
            separation: 0.35 * diameter,
            noise_size: (diameter / 4.0).max(1.0),
            smoothing_size: ((8.0 * diameter).round() as usize) | 1,
            percentile: 0.0,
            edges: true,
            fixed_radius: false,
            refine,
            ..LocateParams::trackpy(diameter, minmass, invert)
        }
    }

    /// Checks ranges; the error names the parameter.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, value: String, reason: &str| {
            Err(TrackError::InvalidParameter {
                name,
                value,
                reason: reason.into(),
            })
        };
        if !(self.diameter >= 3.0 && self.diameter.is_finite()) {
            return bad("--diameter", self.diameter.to_string(), "at least 3 px");
        }
        if self.separation.is_nan() || self.separation < 0.0 {
            return bad("--separation", self.separation.to_string(), "non-negative");
        }
        if self.smoothing_size % 2 == 0 || (self.smoothing_size as f64) <= self.noise_size {
            return bad(
                "smoothing_size",
                self.smoothing_size.to_string(),
                "odd and larger than noise_size",
            );
        }
        if !(0.0..100.0).contains(&self.percentile) {
            return bad("percentile", self.percentile.to_string(), "0 ≤ p < 100");
        }
        if self.fixed_radius && self.refine != RefineMethod::Fit {
            return bad(
                "--fixed-radius",
                format!("with --refine {:?}", self.refine).to_lowercase(),
                "only with --refine fit (the radius is the disk fit's)",
            );
        }
        Ok(())
    }
}

/// Features of one frame, one entry per grain, columns as trackpy's (and `features.csv`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Features {
    /// Column, px.
    pub x: Vec<f64>,
    /// Row, px.
    pub y: Vec<f64>,
    /// Integrated bandpassed brightness, input counts.
    pub mass: Vec<f64>,
    /// Radius of gyration, px.
    pub size: Vec<f64>,
    /// Eccentricity (0 round).
    pub ecc: Vec<f64>,
    /// Peak bandpassed brightness, input counts.
    pub signal: Vec<f64>,
    /// Integrated raw (inverted) counts.
    pub raw_mass: Vec<f64>,
    /// trackpy's static error, px ([`uncertainty`]; NaN where the frame has no background or
    /// before [`locate`] has finished).
    pub ep: Vec<f64>,
}

impl Features {
    /// Number of features.
    pub fn len(&self) -> usize {
        self.x.len()
    }
    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// The rows `i` for which `keep(i)` holds, in order.
    pub fn select(&self, keep: impl Fn(usize) -> bool) -> Features {
        let mut f = Features::default();
        for i in (0..self.len()).filter(|&i| keep(i)) {
            f.y.push(self.y[i]);
            f.x.push(self.x[i]);
            f.mass.push(self.mass[i]);
            f.size.push(self.size[i]);
            f.ecc.push(self.ecc[i]);
            f.signal.push(self.signal[i]);
            f.raw_mass.push(self.raw_mass[i]);
            f.ep.push(self.ep[i]);
        }
        f
    }
    fn push(&mut self, y: f64, x: f64, c: &Character, scale: f64) {
        self.y.push(y);
        self.x.push(x);
        self.mass.push(c.mass / scale);
        self.size.push(c.size);
        self.ecc.push(c.ecc);
        self.signal.push(c.signal / scale);
        self.raw_mass.push(c.raw_mass);
        self.ep.push(f64::NAN);
    }
}

/// The features of one frame, before the `minmass` cut (used by the automatic choice). With
/// `radial` and `fit` only x, y (the detection maxima) and `mass` are filled: [`locate`]
/// characterizes after refinement.
pub fn candidates(frame: &Frame, p: &LocateParams) -> (Features, preprocess::Prepared) {
    let (w, h) = (frame.width, frame.height);
    let bp = BandpassParams {
        noise_size: p.noise_size,
        smoothing_size: p.smoothing_size,
        threshold: p.threshold,
    };
    // Grains of 10 px and more are detected on 2 × 2 binned pixels (`prepare_binned`: four
    // times less filtering; the fit still uses the full-resolution raw counts).
    let binned = p.refine != RefineMethod::Centroid && p.diameter >= 10.0 && w >= 16 && h >= 16;
    let prep = if binned {
        preprocess::prepare_binned(&frame.pixels, w, h, frame.max_value, p.invert, &bp)
    } else {
        preprocess::prepare(&frame.pixels, w, h, frame.max_value, p.invert, &bp)
    };
    let radius = (p.diameter / 2.0).floor() as i64;
    let mask = Mask::new(radius);
    let margin = if p.edges {
        0
    } else {
        let sep = p.separation.floor() as i64;
        radius
            .max(sep / 2 - 1)
            .max(p.smoothing_size as i64 / 2)
            .max(0) as usize
    };
    let maxima: Vec<(usize, usize, f64, f64)> = match &prep.detect {
        None => find::local_maxima(
            &prep.image,
            w,
            h,
            prep.gamut,
            p.separation,
            p.percentile,
            margin,
        )
        .into_iter()
        .map(|(y, x)| (y, x, y as f64, x as f64))
        .collect(),
        Some((det, bw, bh)) => find::local_maxima(
            det,
            *bw,
            *bh,
            prep.gamut,
            0.5 * p.separation,
            p.percentile,
            margin / 2,
        )
        .into_iter()
        .map(|(y, x)| {
            // Sub-pixel top on the binned image, back to full-resolution pixels.
            let r = refine::peak_parabola(det, *bw, *bh, y, x);
            let (fy, fx) = (2.0 * r.y + 0.5, 2.0 * r.x + 0.5);
            (
                (fy.round() as usize).min(h - 1),
                (fx.round() as usize).min(w - 1),
                fy,
                fx,
            )
        })
        .collect(),
    };
    // The fit and radial methods characterize after refinement; here they need only the
    // mass (for `minmass` and the separation rule), from row prefix sums.
    let sums = (p.refine != RefineMethod::Centroid).then(|| match &prep.detect {
        Some((det, bw, bh)) => characterize::MassSums::new_binned(det, (*bw, *bh), (w, h), &mask),
        None => characterize::MassSums::new(&prep.image, w, h, &mask),
    });
    let mut refined = Vec::with_capacity(maxima.len());
    for &(y, x, fy, fx) in &maxima {
        let r = if p.refine == RefineMethod::Centroid {
            refine::centroid(
                &prep.image,
                w,
                h,
                (y as i64, x as i64),
                &mask,
                p.max_iterations,
                !p.edges,
            )
        } else if prep.detect.is_some() {
            Some(refine::Refined {
                y: fy,
                x: fx,
                iy: y as i64,
                ix: x as i64,
            })
        } else {
            // The fit and radial methods start from the maximum itself (a centroid walks
            // towards the neighbours inside a raft), placed to sub-pixel by a parabola.
            Some(refine::peak_parabola(&prep.image, w, h, y, x))
        };
        if let Some(r) = r {
            let c = match &sums {
                Some(s) => Character {
                    mass: s.mass(r.iy, r.ix),
                    ..Character::default()
                },
                None => characterize(&prep.raw, &prep.image, w, h, r.iy, r.ix, &mask),
            };
            refined.push((r, c));
        }
    }
    let ys: Vec<f64> = refined.iter().map(|(r, _)| r.y).collect();
    let xs: Vec<f64> = refined.iter().map(|(r, _)| r.x).collect();
    let ms: Vec<f64> = refined.iter().map(|(_, c)| c.mass).collect();
    let drop = find::where_close(&ys, &xs, p.separation, &ms);
    let mut f = Features::default();
    let mut di = drop.iter().peekable();
    for (i, (r, c)) in refined.iter().enumerate() {
        if di.peek() == Some(&&i) {
            di.next();
            continue;
        }
        f.push(r.y, r.x, c, prep.scale);
    }
    (f, prep)
}

/// Locates the grains of one frame.
pub fn locate(frame: &Frame, p: &LocateParams) -> Features {
    let (all, prep) = candidates(frame, p);
    // Candidates carry no static error yet (NaN): step 6 fills it.
    let f = all.select(|i| all.mass[i] > p.minmass);
    if f.is_empty() {
        return f;
    }
    let mut f = if p.refine == RefineMethod::Centroid {
        f
    } else {
        refine_again(frame, &prep, &f, p)
    };
    let mask = Mask::new((p.diameter / 2.0).floor() as i64);
    let noise = uncertainty::measure_noise(&prep, mask.radius);
    f.ep = f
        .raw_mass
        .iter()
        .map(|&m| uncertainty::static_error(m, noise, &mask, p.noise_size))
        .collect();
    f
}

/// Whether each position has another within `reach` px (only those need a second fit pass:
/// their Voronoi cells depend on the neighbours' fitted centres).
fn crowded(pos: &[(f64, f64)], reach: f64) -> Vec<bool> {
    let key = |y: f64, x: f64| ((y / reach).floor() as i64, (x / reach).floor() as i64);
    let mut grid: std::collections::BTreeMap<(i64, i64), Vec<usize>> =
        std::collections::BTreeMap::new();
    for (i, &(y, x)) in pos.iter().enumerate() {
        grid.entry(key(y, x)).or_default().push(i);
    }
    let near = |i: usize, j: usize| {
        j != i && (pos[j].0 - pos[i].0).powi(2) + (pos[j].1 - pos[i].1).powi(2) < reach * reach
    };
    (0..pos.len())
        .map(|i| {
            let (ky, kx) = key(pos[i].0, pos[i].1);
            (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    grid.get(&(ky + dy, kx + dx))
                        .is_some_and(|l| l.iter().any(|&j| near(i, j)))
                })
            })
        })
        .collect()
}

/// Fits every grain from `start`, leaving out the Voronoi cells of `others` (same indexing;
/// an index's own entry is skipped); with `only`, grains marked false keep their start. A
/// failed fit keeps its start.
#[allow(clippy::too_many_arguments)]
fn fit_all(
    prep: &preprocess::Prepared,
    w: usize,
    h: usize,
    start: &[(f64, f64)],
    others: &[(f64, f64)],
    diameter: f64,
    s: &FitSettings,
    only: Option<&[bool]>,
) -> Vec<(f64, f64)> {
    let cell = 2.0 * diameter;
    let key = |y: f64, x: f64| ((y / cell).floor() as i64, (x / cell).floor() as i64);
    let mut grid: std::collections::BTreeMap<(i64, i64), Vec<usize>> =
        std::collections::BTreeMap::new();
    for (i, &(y, x)) in others.iter().enumerate() {
        grid.entry(key(y, x)).or_default().push(i);
    }
    let mut nb = Vec::new();
    let mut scratch = FitScratch::default();
    start
        .iter()
        .enumerate()
        .map(|(i, &(y0, x0))| {
            if only.is_some_and(|o| !o[i]) {
                return (y0, x0);
            }
            nb.clear();
            let (ky, kx) = key(y0, x0);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    if let Some(list) = grid.get(&(ky + dy, kx + dx)) {
                        for &j in list {
                            let (yj, xj) = others[j];
                            if j != i && (yj - y0).powi(2) + (xj - x0).powi(2) < cell * cell {
                                nb.push((yj, xj));
                            }
                        }
                    }
                }
            }
            disk_fit::fit(&prep.raw, (w, h), (y0, x0), &nb, s, &mut scratch)
                .map_or((y0, x0), |d| (d.y, d.x))
        })
        .collect()
}

/// Stage 5: radial or fit refinement from the centroids, duplicates merged, recharacterized.
fn refine_again(
    frame: &Frame,
    prep: &preprocess::Prepared,
    f: &Features,
    p: &LocateParams,
) -> Features {
    let (w, h) = (frame.width, frame.height);
    let radius = p.diameter / 2.0;
    let mask = Mask::new(radius.floor() as i64);
    let settings = FitSettings {
        radius,
        iterations: 8,
        fixed_radius: p.fixed_radius,
    };
    let start: Vec<(f64, f64)> = (0..f.len()).map(|i| (f.y[i], f.x[i])).collect();
    let pos: Vec<(f64, f64)> = match p.refine {
        RefineMethod::Radial => start
            .iter()
            .map(|&(y0, x0)| {
                refine::radial(&prep.raw, w, h, (y0, x0), (radius.ceil() as i64) + 2)
                    .filter(|&(y, x)| (y - y0).powi(2) + (x - x0).powi(2) <= radius * radius)
                    .unwrap_or((y0, x0))
            })
            .collect(),
        _ => {
            // 1. Grains with no neighbour within d + 6 px are fitted alone.
            // 2. Their mean offset from the detection maxima measures the detection bias of
            //    this frame (a glass highlight lit from one side pushes every maximum the same
            //    way), measured on a sample of them; every other start is corrected by it
            //    (median, when at least 5 isolated grains are there).
            // 3. Crowded grains are fitted twice, leaving out the Voronoi cells of the current
            //    estimates of their neighbours, then of the neighbours' first fits.
            let crowded = crowded(&start, p.diameter + 6.0);
            let alone_idx: Vec<usize> = (0..start.len()).filter(|&i| !crowded[i]).collect();
            // A sample of up to 24 isolated grains spread over the frame measures the bias.
            let step = (alone_idx.len() / 24).max(1);
            let mut sample = vec![false; start.len()];
            alone_idx
                .iter()
                .step_by(step)
                .for_each(|&i| sample[i] = true);
            let probe = fit_all(
                prep,
                w,
                h,
                &start,
                &start,
                p.diameter,
                &settings,
                Some(&sample),
            );
            let (mut oy, mut ox): (Vec<f64>, Vec<f64>) = (0..start.len())
                .filter(|&i| sample[i] && probe[i] != start[i])
                .map(|i| (probe[i].0 - start[i].0, probe[i].1 - start[i].1))
                .unzip();
            let median = |v: &mut Vec<f64>| {
                v.sort_by(|a, b| a.total_cmp(b));
                v[v.len() / 2]
            };
            let bias = if oy.len() >= 5 {
                (median(&mut oy), median(&mut ox))
            } else {
                (0.0, 0.0)
            };
            // Every other grain starts from its corrected maximum (so that the fit rarely has
            // to lay its window again); the remaining isolated ones are fitted now, alone.
            let corrected: Vec<(f64, f64)> = (0..start.len())
                .map(|i| {
                    if sample[i] {
                        probe[i]
                    } else {
                        (start[i].0 + bias.0, start[i].1 + bias.1)
                    }
                })
                .collect();
            let rest: Vec<bool> = (0..start.len())
                .map(|i| !crowded[i] && !sample[i])
                .collect();
            let first = fit_all(
                prep,
                w,
                h,
                &corrected,
                &corrected,
                p.diameter,
                &settings,
                Some(&rest),
            );
            let first = fit_all(
                prep,
                w,
                h,
                &first,
                &first,
                p.diameter,
                &settings,
                Some(&crowded),
            );
            fit_all(
                prep,
                w,
                h,
                &first,
                &first,
                p.diameter,
                &settings,
                Some(&crowded),
            )
            .into_iter()
            .zip(&start)
            .map(|(q, &s0)| {
                if (q.0 - s0.0).powi(2) + (q.1 - s0.1).powi(2) <= radius * radius {
                    q
                } else {
                    s0
                }
            })
            .collect()
        }
    };
    let mut chars: Vec<Character> = pos
        .iter()
        .map(|&(y, x)| {
            let (cy, cx) = (y.round() as i64, x.round() as i64);
            match &prep.detect {
                Some((det, bw, bh)) => characterize::characterize_binned(
                    &prep.raw,
                    (det, *bw, *bh),
                    (w, h),
                    (cy, cx),
                    &mask,
                ),
                None => characterize(&prep.raw, &prep.image, w, h, cy, cx, &mask),
            }
        })
        .collect();
    // Duplicates: two maxima on one grain that converged together.
    let ys: Vec<f64> = pos.iter().map(|q| q.0).collect();
    let xs: Vec<f64> = pos.iter().map(|q| q.1).collect();
    let ms: Vec<f64> = chars.iter().map(|c| c.mass).collect();
    let drop = find::where_close(&ys, &xs, 0.5 * p.diameter, &ms);
    let mut out = Features::default();
    let mut di = drop.iter().peekable();
    for (i, &(y, x)) in pos.iter().enumerate() {
        if di.peek() == Some(&&i) {
            di.next();
            continue;
        }
        // A centre outside the frame is not a grain "at least half visible".
        if y < -0.5 || x < -0.5 || y > h as f64 - 0.5 || x > w as f64 - 0.5 {
            continue;
        }
        let c = &mut chars[i];
        if !c.size.is_finite() {
            c.size = 0.0;
        }
        out.push(y, x, c, prep.scale);
    }
    out
}
