//! Trapping of large grains by a kink, from trajectories and kink lines in SI (m, s): the
//! computation behind `kinkseg analyze TRACKDIR`, also run on a simulation's own large grains so
//! that `kinkseg compare` holds the two side by side with one rule. [`analyse`] returns the
//! full [`Trapping`]; [`TrappingSummary`] is its `analysis.json`, typed.
//!
//! The rules, in order:
//! 1. **Distance to the kink**: for a grain at (x, y), each kink line x_k(y) of its frame is
//!    interpolated linearly in y (periodic in y when the box is, `period_y_m`); the signed
//!    distance is x − x_k of the nearest kink.
//! 2. **Radial speed** v_r = d|d|/dt by a least-squares slope over ±`half_window` frames of the
//!    grain's own track (negative: towards the kink).
//! 3. **Trapped**: |d| ≤ `trap_distance_m` (default [`DEFAULT_TRAP_DIAMETERS`] large diameters:
//!    in the raft's first two rows either side of the kink line; the demo's DEM rafts, 2–3 rows
//!    deep, rattle up to 2.4 diameters from the line). **Leaked**: once trapped, |d| > 2 × trap distance
//!    (hysteresis, so that a grain rattling in the raft does not count as leaking).
//! 4. **Trapping zone** (where grains start moving towards the kink): |d| binned in bins of one
//!    trap distance, over each grain's points *before* it first comes within the trap distance
//!    (after that it rattles in the raft or is carried off: grains leaking out of a moving
//!    kink's zone are not approaching it); a bin counts as *approaching* when its mean v_r is below zero by more than
//!    two standard errors; the zone half-width is the outer edge of the contiguous run of such
//!    bins starting at the trap distance; its uncertainty half a bin (uniform: bin/√12, ×2 for the
//!    full width). Grains inside the zone and not trapped are **approaching**; beyond it,
//!    **diffusing** (far away).
//! 5. **Diffusion**: the 2-D mean-squared displacement of the diffusing stretches of tracks
//!    against lag, fitted by MSD = 4 D t + c (c absorbs the localisation noise).
//! 6. **Trapped per unit kink length**: the mean count over the last fifth of the frames over
//!    the kink length; its uncertainty adds the count's √N (another realisation of the layer)
//!    to the standard error over those frames, in quadrature.
//! 7. **Kink speed**: the mean x of each kink line per frame, slope over ±`half_window` frames;
//!    the leak-out speed is the mean ± standard error of |kink speed| over the leak events
//!    ([`Trapping::leak_kink_speed`]: the one value both `analyze` and `compare` report).

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::stats::{Estimate, fit_line, mean_se};

pub mod kinetics;
mod summary;
pub use summary::{FinalStates, RULES, TrappingSummary};

/// Why a trapping analysis cannot run.
#[derive(Debug, Error, PartialEq)]
pub enum TrappingError {
    /// No kink line in any frame.
    #[error("no kink line in any frame: the distance to the kink is undefined")]
    NoKinks,
    /// No trajectory.
    #[error("no trajectories")]
    NoTracks,
    /// A grain implausibly far from the kink (a unit error in the input).
    #[error(
        "grain {id}: {value:e} m from the kink, more than {MAX_DISTANCE_BINS} trap distances: are the positions in the stated unit?"
    )]
    TooFar {
        /// The grain.
        id: u64,
        /// Its distance (m).
        value: f64,
    },
    /// A parameter out of range.
    #[error("{name} = {value}: {allowed}")]
    Parameter {
        /// The parameter.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
}

/// Most bins of one trap distance in the approach profile: a grain farther than this from the
/// kink is refused as a unit error (it would ask for that many bins).
pub const MAX_DISTANCE_BINS: usize = 100_000;

/// Default trap distance, in large-grain diameters.
pub const DEFAULT_TRAP_DIAMETERS: f64 = 2.0;

/// One grain's trajectory (m, s), in time order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Track {
    /// Grain id.
    pub id: u64,
    /// Frame index of each point.
    pub frame: Vec<u64>,
    /// x (m).
    pub x: Vec<f64>,
    /// y (m).
    pub y: Vec<f64>,
}

impl Track {
    /// Groups (grain id, frame, x m, y m) rows into one track per id, ids ascending, each in
    /// frame order (rows of one id and frame keep their order).
    pub fn group(rows: impl IntoIterator<Item = (u64, u64, f64, f64)>) -> Vec<Track> {
        let mut rows: Vec<(u64, u64, f64, f64)> = rows.into_iter().collect();
        rows.sort_by_key(|r| (r.0, r.1));
        let mut tracks: Vec<Track> = Vec::new();
        for (id, frame, x, y) in rows {
            if tracks.last().is_none_or(|t| t.id != id) {
                tracks.push(Track {
                    id,
                    ..Track::default()
                });
            }
            let t = tracks.last_mut().expect("pushed above");
            t.frame.push(frame);
            t.x.push(x);
            t.y.push(y);
        }
        tracks
    }
}

/// One kink line: its id and points (y m, x m) sorted by y.
pub type KinkPoints = (u32, Vec<(f64, f64)>);

/// The kink lines of every frame: `lines[frame]` = list of (kink id, points (y, x) m sorted by y).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KinkLines {
    /// Per frame, each kink's id and points (y m, x m) sorted by y.
    pub lines: Vec<Vec<KinkPoints>>,
}

impl KinkLines {
    /// Builds from (frame, kink, y, x) rows.
    pub fn from_rows(rows: &[(u64, u32, f64, f64)], frames: usize) -> Self {
        let mut lines: Vec<Vec<KinkPoints>> = vec![Vec::new(); frames];
        for &(f, k, y, x) in rows {
            let Some(slot) = lines.get_mut(f as usize) else {
                continue;
            };
            match slot.iter_mut().find(|(id, _)| *id == k) {
                Some((_, pts)) => pts.push((y, x)),
                None => slot.push((k, vec![(y, x)])),
            }
        }
        for frame in &mut lines {
            frame.sort_by_key(|(id, _)| *id);
            for (_, pts) in frame.iter_mut() {
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
        }
        Self { lines }
    }
}

/// Parameters of the analysis (m, s, frames).
#[derive(Debug, Clone, PartialEq)]
pub struct TrappingParams {
    /// Time between frames (s).
    pub frame_interval_s: f64,
    /// Drive period T (s).
    pub period_s: f64,
    /// Layer depth (m), for kink speeds in layer depths per 2T.
    pub layer_depth_m: f64,
    /// Large-grain diameter (m).
    pub large_diameter_m: f64,
    /// Trapped within this distance of the kink (m).
    pub trap_distance_m: f64,
    /// Half window of the slope fits (frames).
    pub half_window: usize,
    /// Periodic y length (m), if the field of view is periodic (a simulation box).
    pub period_y_m: Option<f64>,
    /// Length of the kink line (m): the field of view's height.
    pub kink_length_m: f64,
    /// The x range (m) the segregation index is taken over: the box of a simulation, the field
    /// of view of frames; None: the grains' own extent ([`kinetics`]).
    pub field_x_m: Option<(f64, f64)>,
}

impl TrappingParams {
    fn check(&self) -> Result<(), TrappingError> {
        for (name, value) in [
            ("frame_interval_s", self.frame_interval_s),
            ("period_s", self.period_s),
            ("layer_depth_m", self.layer_depth_m),
            ("large_diameter_m", self.large_diameter_m),
            ("trap_distance_m", self.trap_distance_m),
            ("kink_length_m", self.kink_length_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(TrappingError::Parameter {
                    name,
                    value,
                    allowed: "must be a positive number",
                });
            }
        }
        if self.half_window == 0 {
            return Err(TrappingError::Parameter {
                name: "half_window",
                value: 0.0,
                allowed: "at least 1 frame",
            });
        }
        Ok(())
    }
}

/// A grain's state in one frame (rule 3–4 of the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum State {
    /// Inside the zone, moving in.
    Approaching,
    /// At the kink.
    Trapped,
    /// Beyond the zone.
    Diffusing,
    /// Was trapped, now away from the kink.
    Leaked,
}

impl State {
    /// As written in grains.csv.
    pub fn as_str(self) -> &'static str {
        match self {
            State::Approaching => "approaching",
            State::Trapped => "trapped",
            State::Diffusing => "diffusing",
            State::Leaked => "leaked",
        }
    }
}

/// Per grain, per point: distance, radial speed, state.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainHistory {
    /// Grain id.
    pub id: u64,
    /// Time of each point (s).
    pub t_s: Vec<f64>,
    /// Position of each point (m).
    pub x_m: Vec<f64>,
    /// Position of each point (m).
    pub y_m: Vec<f64>,
    /// Signed distance to the nearest kink (m); NaN where the frame has no kink.
    pub distance_m: Vec<f64>,
    /// d|d|/dt (m/s); NaN where undefined.
    pub radial_speed_m_s: Vec<f64>,
    /// State per point.
    pub state: Vec<State>,
    /// Time from its first point to its first trapped point (s), if it started untrapped and
    /// was trapped.
    pub time_to_trap_s: Option<f64>,
}

/// One bin of |d| in the approach profile (rule 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ApproachBin {
    /// Bin centre (m).
    pub distance_m: f64,
    /// Standard error of the mean radial speed (m/s).
    #[serde(deserialize_with = "crate::nan::de")]
    pub err_m_s: f64,
    /// Points in the bin.
    pub points: usize,
    /// Mean radial speed d|d|/dt (m/s; negative: towards the kink).
    #[serde(deserialize_with = "crate::nan::de")]
    pub radial_speed_m_s: f64,
}

/// One frame of the analysis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameRow {
    /// Time (s).
    pub t_s: f64,
    /// Trapped grains.
    pub trapped: usize,
    /// Mean x of the kink points (m; NaN without a kink).
    pub kink_x_m: f64,
    /// Kink speed dx/dt (m/s; NaN where the slope is undefined).
    pub kink_speed_m_s: f64,
}

/// One lag of the mean-squared displacement (rule 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MsdPoint {
    /// Lag (s).
    pub lag_s: f64,
    /// MSD (m²).
    pub msd_m2: f64,
    /// Displacement pairs averaged.
    pub pairs: usize,
}

/// Everything the analysis measures (SI; see the module docs for each rule).
#[derive(Debug, Clone, PartialEq)]
pub struct Trapping {
    /// Per grain.
    pub grains: Vec<GrainHistory>,
    /// Zone width 2 × half-width (m) and its uncertainty, if any bin shows approach.
    pub zone_width_m: Option<Estimate>,
    /// Bins of |d|.
    pub approach_profile: Vec<ApproachBin>,
    /// Mean radial speed of the approaching points (m/s) and its standard error.
    pub approach_speed_m_s: Option<Estimate>,
    /// Per frame: time, trapped count, kink position and speed.
    pub per_frame: Vec<FrameRow>,
    /// Trapped grains per unit kink length over the last fifth of the frames (1/m) and its
    /// uncertainty: the standard error over those frames and the count's √N, in quadrature.
    pub trapped_per_length_per_m: Estimate,
    /// Monolayer bound over the zone per unit kink length (1/m), if the zone is known.
    pub monolayer_bound_per_m: Option<f64>,
    /// Diffusion coefficient of far grains (m²/s) and its standard error.
    pub diffusion_m2_s: Option<Estimate>,
    /// MSD points.
    pub msd: Vec<MsdPoint>,
    /// |kink speed| at each leak event (m/s).
    pub leak_kink_speeds_m_s: Vec<f64>,
    /// Largest |kink speed| while at least one grain stayed trapped (m/s).
    pub max_held_kink_speed_m_s: f64,
}

impl Trapping {
    /// The kink speed at leak-out (m/s): the mean ± standard error of |kink speed| over the
    /// leak events (rule 7). The one value `analyze` writes and `compare` compares.
    pub fn leak_kink_speed(&self) -> Estimate {
        mean_se(&self.leak_kink_speeds_m_s)
    }
}

/// Signed distance from (x, y) to the nearest kink of a frame (m); NaN without a kink.
pub fn kink_distance(lines: &[KinkPoints], x: f64, y: f64, period_y: Option<f64>) -> f64 {
    let mut best = f64::NAN;
    for (_, pts) in lines {
        if pts.is_empty() {
            continue;
        }
        let xk = kink_x_at(pts, y, period_y);
        let d = x - xk;
        if best.is_nan() || d.abs() < best.abs() {
            best = d;
        }
    }
    best
}

/// x of a kink line at y: linear between the points (sorted by y), constant beyond the ends, or
/// periodic in y when `period_y` is given.
fn kink_x_at(pts: &[(f64, f64)], y: f64, period_y: Option<f64>) -> f64 {
    let y = match period_y {
        Some(p) => y.rem_euclid(p),
        None => y,
    };
    let i = pts.partition_point(|p| p.0 < y);
    if i == 0 || i == pts.len() {
        let (a, b) = (pts[pts.len() - 1], pts[0]);
        return match period_y {
            Some(p) if pts.len() > 1 => {
                // Wrap between the last point and the first one of the next period.
                let (ya, yb) = (a.0, b.0 + p);
                let yy = if i == 0 { y + p } else { y };
                a.1 + (b.1 - a.1) * (yy - ya) / (yb - ya).max(f64::MIN_POSITIVE)
            }
            _ => {
                if i == 0 {
                    b.1
                } else {
                    a.1
                }
            }
        };
    }
    let (a, b) = (pts[i - 1], pts[i]);
    if b.0 == a.0 {
        return 0.5 * (a.1 + b.1);
    }
    a.1 + (b.1 - a.1) * (y - a.0) / (b.0 - a.0)
}

/// Least-squares slope of `v` against `t` over the finite points of [i − h, i + h].
fn local_slope(t: &[f64], v: &[f64], i: usize, h: usize) -> f64 {
    let (a, b) = (i.saturating_sub(h), (i + h + 1).min(t.len()));
    let pts: Vec<(f64, f64)> = (a..b)
        .filter(|&k| v[k].is_finite())
        .map(|k| (t[k], v[k]))
        .collect();
    let (x, y): (Vec<f64>, Vec<f64>) = pts.into_iter().unzip();
    fit_line(&x, &y, None).map_or(f64::NAN, |l| l.slope)
}

/// Runs the analysis (module docs) on `tracks` and `kinks` over `frames` frames.
pub fn analyse(
    tracks: &[Track],
    kinks: &KinkLines,
    frames: usize,
    p: &TrappingParams,
) -> Result<Trapping, TrappingError> {
    p.check()?;
    if tracks.is_empty() {
        return Err(TrappingError::NoTracks);
    }
    if kinks.lines.iter().all(|l| l.is_empty()) {
        return Err(TrappingError::NoKinks);
    }
    let dt = p.frame_interval_s;
    let empty = Vec::new();
    let lines_of = |f: u64| kinks.lines.get(f as usize).unwrap_or(&empty);
    // 1–2: distance and radial speed.
    let mut hist: Vec<GrainHistory> = tracks
        .iter()
        .map(|tr| {
            let t_s: Vec<f64> = tr.frame.iter().map(|&f| f as f64 * dt).collect();
            let distance_m: Vec<f64> = (0..tr.frame.len())
                .map(|i| kink_distance(lines_of(tr.frame[i]), tr.x[i], tr.y[i], p.period_y_m))
                .collect();
            // Points before the grain's first frame with a kink line say nothing about its
            // state (a simulation's detector needs 2T to see the kink): they are dropped.
            let first = distance_m.iter().position(|d| d.is_finite()).unwrap_or(0);
            let (t_s, distance_m) = (t_s[first..].to_vec(), distance_m[first..].to_vec());
            let abs: Vec<f64> = distance_m.iter().map(|d| d.abs()).collect();
            let radial_speed_m_s = (0..abs.len())
                .map(|i| local_slope(&t_s, &abs, i, p.half_window))
                .collect();
            GrainHistory {
                id: tr.id,
                state: vec![State::Diffusing; t_s.len()],
                t_s,
                x_m: tr.x[first..].to_vec(),
                y_m: tr.y[first..].to_vec(),
                distance_m,
                radial_speed_m_s,
                time_to_trap_s: None,
            }
        })
        .collect();
    // 4: the approach profile in bins of one trap distance.
    let bin = p.trap_distance_m;
    let mut binned: Vec<Vec<f64>> = Vec::new();
    for g in &hist {
        if let Some(d) = g
            .distance_m
            .iter()
            .find(|d| d.abs() / bin > MAX_DISTANCE_BINS as f64)
        {
            return Err(TrappingError::TooFar {
                id: g.id,
                value: d.abs(),
            });
        }
        // Only a grain's points before it first reaches the trap distance: after that it
        // rattles in the raft or leaks out (moving away), which is not an approach, and bins
        // that mix grains coming in with grains carried off would hide the zone.
        let first_trap = g
            .distance_m
            .iter()
            .position(|d| d.abs() <= p.trap_distance_m)
            .unwrap_or(g.distance_m.len());
        for (d, v) in g.distance_m[..first_trap]
            .iter()
            .zip(&g.radial_speed_m_s[..first_trap])
        {
            if d.is_finite() && v.is_finite() {
                let b = (d.abs() / bin) as usize;
                if b >= binned.len() {
                    binned.resize(b + 1, Vec::new());
                }
                binned[b].push(*v);
            }
        }
    }
    let approach_profile: Vec<ApproachBin> = binned
        .iter()
        .enumerate()
        .map(|(b, v)| {
            let e = mean_se(v);
            ApproachBin {
                distance_m: (b as f64 + 0.5) * bin,
                radial_speed_m_s: e.value,
                err_m_s: e.err,
                points: v.len(),
            }
        })
        .collect();
    let approaching_bin = |b: usize| {
        approach_profile.get(b).is_some_and(|a| {
            a.points >= 3 && a.err_m_s.is_finite() && a.radial_speed_m_s < -2.0 * a.err_m_s
        })
    };
    // The run starts at the first bin outside the trap distance (bin 1).
    let mut edge = None;
    let mut b = 1;
    while approaching_bin(b) {
        edge = Some((b + 1) as f64 * bin);
        b += 1;
    }
    let zone_width_m = edge.map(|e| Estimate {
        value: 2.0 * e,
        err: 2.0 * bin / 12f64.sqrt(),
    });
    let half = edge.unwrap_or(p.trap_distance_m);
    // 3–4: states with hysteresis.
    let mut approach_v = Vec::new();
    let mut leak_frames = Vec::new();
    for g in &mut hist {
        let (mut held, mut leaked) = (false, false);
        for i in 0..g.t_s.len() {
            let d = g.distance_m[i].abs();
            let s = if !d.is_finite() {
                // No kink in this frame: the grain keeps its state.
                if held {
                    State::Trapped
                } else if leaked {
                    State::Leaked
                } else {
                    State::Diffusing
                }
            } else if d <= p.trap_distance_m || (held && d <= 2.0 * p.trap_distance_m) {
                State::Trapped
            } else if held || leaked {
                State::Leaked
            } else if d <= half && edge.is_some() {
                State::Approaching
            } else {
                State::Diffusing
            };
            if s == State::Trapped
                && !held
                && i > 0
                && g.time_to_trap_s.is_none()
                && g.state[0] != State::Trapped
            {
                g.time_to_trap_s = Some(g.t_s[i] - g.t_s[0]);
            }
            if s == State::Leaked && held {
                leak_frames.push((g.t_s[i] / dt).round() as usize);
            }
            if s == State::Approaching && g.radial_speed_m_s[i].is_finite() {
                approach_v.push(g.radial_speed_m_s[i]);
            }
            held = s == State::Trapped;
            leaked = s == State::Leaked;
            g.state[i] = s;
        }
    }
    // 6: kink position and speed per frame.
    let kink_mean: Vec<f64> = (0..frames)
        .map(|f| {
            let pts: Vec<f64> = lines_of(f as u64)
                .iter()
                .flat_map(|(_, p)| p.iter().map(|q| q.1))
                .collect();
            if pts.is_empty() {
                f64::NAN
            } else {
                pts.iter().sum::<f64>() / pts.len() as f64
            }
        })
        .collect();
    let times: Vec<f64> = (0..frames).map(|f| f as f64 * dt).collect();
    let mut trapped = vec![0usize; frames];
    for g in &hist {
        for (i, s) in g.state.iter().enumerate() {
            if *s == State::Trapped {
                let f = (g.t_s[i] / dt).round() as usize;
                if f < frames {
                    trapped[f] += 1;
                }
            }
        }
    }
    let per_frame: Vec<FrameRow> = (0..frames)
        .map(|f| FrameRow {
            t_s: times[f],
            trapped: trapped[f],
            kink_x_m: kink_mean[f],
            kink_speed_m_s: local_slope(&times, &kink_mean, f, p.half_window),
        })
        .collect();
    let tail: Vec<f64> = per_frame[frames - frames.div_ceil(5).max(1)..]
        .iter()
        .map(|r| r.trapped as f64 / p.kink_length_m)
        .collect();
    let Estimate {
        value: tm,
        err: tse,
    } = mean_se(&tail);
    // Counting noise: the trapped count is a small integer, so another realisation of the same
    // layer differs by about √N grains even where this one's count never changes in time (its
    // standard error over frames is then 0); added in quadrature.
    let tse = if tse.is_finite() { tse } else { 0.0 };
    let tse = (tse.powi(2) + tm.max(0.0) / p.kink_length_m).sqrt();
    let area = std::f64::consts::PI * p.large_diameter_m.powi(2) / 4.0;
    let monolayer_bound_per_m =
        zone_width_m.map(|w| w.value * std::f64::consts::PI / (2.0 * 3f64.sqrt()) / area);
    let leak_kink_speeds_m_s: Vec<f64> = leak_frames
        .iter()
        .filter_map(|&f| per_frame.get(f).map(|r| r.kink_speed_m_s.abs()))
        .filter(|v| v.is_finite())
        .collect();
    let max_held_kink_speed_m_s = per_frame
        .iter()
        .filter(|r| r.trapped > 0 && r.kink_speed_m_s.is_finite())
        .map(|r| r.kink_speed_m_s.abs())
        .fold(0.0, f64::max);
    let (msd, diffusion_m2_s) = diffusion(&hist, dt);
    Ok(Trapping {
        grains: hist,
        zone_width_m,
        approach_profile,
        approach_speed_m_s: (approach_v.len() >= 2).then(|| mean_se(&approach_v)),
        per_frame,
        trapped_per_length_per_m: Estimate {
            value: tm,
            err: tse,
        },
        monolayer_bound_per_m,
        diffusion_m2_s,
        msd,
        leak_kink_speeds_m_s,
        max_held_kink_speed_m_s,
    })
}

/// MSD of the diffusing stretches (rule 5) and the fit MSD = 4 D t + c over the lags.
fn diffusion(hist: &[GrainHistory], dt: f64) -> (Vec<MsdPoint>, Option<Estimate>) {
    // Diffusing stretches of consecutive frames (no gap).
    let mut sum: Vec<(f64, usize)> = Vec::new();
    for g in hist {
        let mut start = 0;
        while start < g.t_s.len() {
            if g.state[start] != State::Diffusing || !g.distance_m[start].is_finite() {
                start += 1;
                continue;
            }
            let mut end = start;
            while end + 1 < g.t_s.len()
                && g.state[end + 1] == State::Diffusing
                && g.distance_m[end + 1].is_finite()
                && ((g.t_s[end + 1] - g.t_s[end]) / dt).round() as i64 == 1
            {
                end += 1;
            }
            let n = end - start + 1;
            for lag in 1..n.min(40) {
                if lag >= sum.len() {
                    sum.resize(lag + 1, (0.0, 0));
                }
                for i in start..=end - lag {
                    let (dx, dy) = (g.x_m[i + lag] - g.x_m[i], g.y_m[i + lag] - g.y_m[i]);
                    sum[lag].0 += dx * dx + dy * dy;
                    sum[lag].1 += 1;
                }
            }
            start = end + 1;
        }
    }
    let msd: Vec<MsdPoint> = sum
        .iter()
        .enumerate()
        .skip(1)
        .filter(|(_, s)| s.1 >= 5)
        .map(|(lag, s)| MsdPoint {
            lag_s: lag as f64 * dt,
            msd_m2: s.0 / s.1 as f64,
            pairs: s.1,
        })
        .collect();
    // Fit over the first half of the lags (the longest lags have few pairs): MSD = 4 D t + c.
    let fit = &msd[..msd.len().min(msd.len().div_ceil(2).max(3))];
    let lag: Vec<f64> = fit.iter().map(|m| m.lag_s).collect();
    let m2: Vec<f64> = fit.iter().map(|m| m.msd_m2).collect();
    let d = fit_line(&lag, &m2, None).map(|l| Estimate {
        value: l.slope / 4.0,
        err: l.slope_err / 4.0,
    });
    (msd, d)
}

#[cfg(test)]
mod tests;
