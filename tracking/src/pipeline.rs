//! The whole tracker on a stream of frames: the function the CLI calls.
//!
//! [`track`] is a list of stages, each timed ([`Timings`]):
//! 1. **read**: the next batch of frames (decoded in parallel where the input allows);
//! 2. on the first good frame only, **resolve** the automatic parameters (diameter, invert,
//!    minmass; [`crate::locate::estimate`]) so that every frame uses the same, reported ones
//!    (an ambiguous automatic minmass is passed to `warn`);
//! 3. **locate**, then the kink **profiles**, each in parallel over the batch's frames (rayon;
//!    results kept in frame order, so the output is identical for any thread count);
//! 4. **link** the batch's features in frame order (streaming [`Linker`]);
//! 5. **kinks**: detect (optionally on the difference with the frame `period_frames` earlier,
//!    or the f/2 demodulation over `periods` periods: the last ones for the crossing method,
//!    a window centred on the frame for the ramp method, whose frames wait for the profiles
//!    half a window later, and at the ends of the run use the periods there are)
//!    and give ids ([`KinkTracker`]);
//! 6. after the last batch, with `gap_close`, join trajectories across gaps
//!    ([`close_gaps`]); mark trajectories shorter than `min_length` ([`filter_stubs`]).
//!
//! Memory holds one batch of frames, the kink profiles of a demodulation window (`periods` ×
//! `period_frames` frames), and the feature table.

use std::collections::VecDeque;
use std::time::Instant;

use rayon::prelude::*;

use crate::error::{Result, TrackError};
use crate::frame::Frame;
use crate::frame_input::FrameReader;
use crate::kinks::{
    FoundBy, KinkMethod, KinkParams, KinkTracker, Profile, detect_found, masks_grains, profile,
};
use crate::link::gaps::{GapParams, close_gaps};
use crate::link::{LinkParams, LinkStats, Linker, filter_stubs};
use crate::locate::estimate::{
    MinmassEvidence, POOLED_FRAMES, choose_minmass_pooled, dark_features, estimate_diameter,
};
use crate::locate::periodic::{locate_tiled, pad_rows, tiles, wrapped};
use crate::locate::{Features, LocateParams, RefineMethod};

/// `--invert`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Invert {
    /// Decide from the first frame (skew of the background-subtracted frame).
    Auto,
    /// Dark grains on a bright layer.
    Yes,
    /// Bright grains.
    No,
}

/// Locate options as given: `None` means the default (or automatic choice) below.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LocateOptions {
    /// Grain diameter, px; `None`: estimated from the first frame.
    pub diameter: Option<f64>,
    /// Dark or bright grains.
    pub invert: Invert,
    /// Minimum separation, px; default d + 1 for `centroid` (trackpy), 0.35 d otherwise.
    pub separation: Option<f64>,
    /// Minimum mass; `None`: automatic (the valley of the first frame's log-mass histogram,
    /// see `locate::minmass`).
    pub minmass: Option<f64>,
    /// Sub-pixel method.
    pub refine: RefineMethod,
    /// Bandpass Gaussian σ, px; default 1 (centroid) or d/8.
    pub noise_size: Option<f64>,
    /// Bandpass boxcar side, px; default d (centroid) or 2d + 1.
    pub smoothing_size: Option<usize>,
    /// Keep grains at the edge; default false (centroid, as trackpy) or true.
    pub edges: Option<bool>,
    /// `fit`: hold the disk radius at diameter/2 (the grains' size is known, as in rendered
    /// frames or a lab's calibrated large grains).
    pub fixed_radius: bool,
}

impl Default for LocateOptions {
    fn default() -> Self {
        LocateOptions {
            diameter: None,
            invert: Invert::Auto,
            separation: None,
            minmass: None,
            refine: RefineMethod::Fit,
            noise_size: None,
            smoothing_size: None,
            edges: None,
            fixed_radius: false,
        }
    }
}

/// Everything a run needs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TrackConfig {
    /// Locate options.
    pub locate: LocateOptions,
    /// Linking.
    pub link: LinkParams,
    /// Shortest trajectory kept in `tracks`, points (trackpy `filter_stubs`).
    pub min_length: usize,
    /// Kink detection.
    pub kinks: KinkParams,
    /// Unreadable frames become gaps with a warning instead of ending the run.
    pub skip_bad: bool,
    /// Frames decoded and located per parallel batch.
    pub batch: usize,
    /// The frames tile in y (one period of a periodic box drawn with its periodic images, as
    /// a render's camera.toml says with `tiles_y = true`): with `link.period_y` equal to the
    /// height they are located wrapped ([`locate_tiled`]).
    pub tile_y: bool,
}

impl Default for TrackConfig {
    fn default() -> Self {
        TrackConfig {
            locate: LocateOptions::default(),
            link: LinkParams {
                search_range: 0.0,
                memory: 3,
                predict: true,
                max_subnet: 300,
                period_y: None,
                gap_close: 0,
            },
            min_length: 1,
            kinks: KinkParams::default(),
            skip_bad: false,
            batch: 16,
            tile_y: false,
        }
    }
}

/// All located features of a run with their trajectories (`tracks.csv` = rows with `keep`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FeatureTable {
    /// Frame number.
    pub frame: Vec<usize>,
    /// Trajectory id.
    pub particle: Vec<usize>,
    /// In a trajectory of at least `min_length` points.
    pub keep: Vec<bool>,
    /// Features (x, y, mass, size, ecc, signal, raw_mass, ep).
    pub f: Features,
}

/// Kink points of a run (`kinks.csv`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KinkTable {
    /// Frame number.
    pub frame: Vec<usize>,
    /// Kink id, persistent across frames.
    pub kink: Vec<usize>,
    /// Row, px.
    pub y: Vec<f64>,
    /// Column, px.
    pub x: Vec<f64>,
    /// Frames whose lines the crossing method's one threshold found, and those its local-step
    /// fallback found (uneven lighting).
    pub found_by_level: usize,
    /// See `found_by_level`.
    pub found_by_local_step: usize,
    /// Frames whose lines the ramp method found (asked for, or chosen by the automatic
    /// method).
    pub found_by_ramp: usize,
}

/// Seconds spent per stage (wall clock).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    /// Reading and decoding frames.
    pub read_s: f64,
    /// Resolving automatic parameters.
    pub resolve_s: f64,
    /// Locate (parallel).
    pub locate_s: f64,
    /// Kink profiles (parallel).
    pub profiles_s: f64,
    /// Linking.
    pub link_s: f64,
    /// Kink detection and ids.
    pub kinks_s: f64,
}

/// Progress of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Frames done.
    pub done: usize,
    /// Frames selected, when known.
    pub total: Option<usize>,
}

/// What a run gives.
#[derive(Debug, Clone, Default)]
pub struct TrackOutput {
    /// The locate parameters used for every frame.
    pub params: Option<LocateParams>,
    /// Whether the diameter was estimated (else given).
    pub diameter_estimated: bool,
    /// Whether minmass was chosen automatically.
    pub minmass_auto: bool,
    /// Whether invert was decided automatically.
    pub invert_auto: bool,
    /// What the automatic minmass saw and chose (`None` with `--minmass`).
    pub minmass_evidence: Option<MinmassEvidence>,
    /// Features and trajectories.
    pub features: FeatureTable,
    /// Kink points.
    pub kinks: KinkTable,
    /// Frames tracked.
    pub frames: Vec<usize>,
    /// Frame time stamps, s, where the input has them (`.cine`), per tracked frame.
    pub times_s: Vec<Option<f64>>,
    /// Frames skipped with `--skip-bad`: number and reason.
    pub bad_frames: Vec<(usize, String)>,
    /// Linker counters.
    pub link_stats: LinkStats,
    /// Stage timings.
    pub timings: Timings,
    /// Width, height of the frames, px.
    pub size: (usize, usize),
    /// The first tracked frame (for overlays).
    pub first_frame: Option<Frame>,
}

/// The parameters [`resolve`] chose and how: (params, diameter estimated, minmass automatic,
/// invert automatic, the automatic minmass's evidence).
pub type Resolved = (LocateParams, bool, bool, bool, Option<MinmassEvidence>);

/// Resolves automatic locate options on `frame`.
pub fn resolve(frame: &Frame, o: &LocateOptions) -> Result<Resolved> {
    resolve_pooled(&[frame], o)
}

/// Resolves automatic locate options: invert and the diameter on the first of `frames`, the
/// minmass on the candidates of all of them pooled (a run passes its first
/// [`POOLED_FRAMES`]; `frames` must not be empty).
pub fn resolve_pooled(frames: &[&Frame], o: &LocateOptions) -> Result<Resolved> {
    let frame = frames[0];
    let provisional = o.diameter.unwrap_or(11.0);
    let invert_auto = o.invert == Invert::Auto;
    let mut invert = match o.invert {
        Invert::Yes => true,
        Invert::No => false,
        Invert::Auto => dark_features(frame, provisional),
    };
    let diameter = match o.diameter {
        Some(d) => d,
        None => {
            let d = estimate_diameter(frame, invert)?;
            if invert_auto {
                invert = dark_features(frame, d);
            }
            d
        }
    };
    let mut p = match o.refine {
        RefineMethod::Centroid => LocateParams::trackpy(diameter, 0.0, invert),
        m => LocateParams::granular(diameter, 0.0, invert, m),
    };
    if let Some(s) = o.separation {
        p.separation = s;
    }
    if let Some(s) = o.noise_size {
        p.noise_size = s;
    }
    if let Some(s) = o.smoothing_size {
        p.smoothing_size = s;
    }
    if let Some(e) = o.edges {
        p.edges = e;
    }
    p.fixed_radius = o.fixed_radius;
    p.validate()?;
    let minmass_auto = o.minmass.is_none();
    let evidence = match o.minmass {
        Some(m) => {
            p.minmass = m;
            None
        }
        None => {
            let ev = choose_minmass_pooled(frames, &p);
            p.minmass = ev.cut;
            Some(ev)
        }
    };
    Ok((p, o.diameter.is_none(), minmass_auto, invert_auto, evidence))
}

/// Resolves a run's automatic options on its first frames `pool` (at most [`POOLED_FRAMES`],
/// not empty), as [`track`] and the preview do: [`resolve_pooled`], and on frames that tile in
/// y (`cfg.tile_y` with a period) the minmass again on the frames wrapped, so that the choice
/// sees the grains across the edges whole, as locate will.
pub fn resolve_run(pool: &[&Frame], cfg: &TrackConfig) -> Result<Resolved> {
    let tile_period = cfg.link.period_y.filter(|_| cfg.tile_y);
    if !tiles(pool[0].height, tile_period) {
        return resolve_pooled(pool, &cfg.locate);
    }
    // Invert and the diameter on the frame as given (the minmass held, not chosen twice), then
    // the minmass on the frames wrapped.
    let mut first = cfg.locate.clone();
    first.minmass.get_or_insert(0.0);
    let (p, de, _, ia, _) = resolve_pooled(&pool[..1], &first)?;
    let mut o = cfg.locate.clone();
    o.diameter = Some(p.diameter);
    o.invert = if p.invert { Invert::Yes } else { Invert::No };
    let pad = pad_rows(&p);
    let w: Vec<Frame> = pool.iter().map(|f| wrapped(f, pad)).collect();
    let (p, _, ma, _, ev) = resolve_pooled(&w.iter().collect::<Vec<_>>(), &o)?;
    Ok((p, de, ma, ia, ev))
}

/// Runs the tracker over every selected frame of `reader`, calling `progress` after each
/// batch and `warn` for every skipped frame and an ambiguous automatic minmass.
pub fn track(
    reader: &mut FrameReader,
    cfg: &TrackConfig,
    progress: &mut dyn FnMut(Progress),
    warn: &mut dyn FnMut(&str),
) -> Result<TrackOutput> {
    let mut out = TrackOutput::default();
    let mut link: Option<Linker> = None;
    let mut ktrack = KinkTracker::default();
    let mut window = KinkWindow::default();
    let mut slot = 0usize;
    // The slot of every feature, for gap closing.
    let mut slots: Vec<usize> = Vec::new();
    // The period the frames tile with, if they do.
    let tile_period = cfg.link.period_y.filter(|_| cfg.tile_y);
    let total = reader.total();
    loop {
        let t0 = Instant::now();
        let batch = reader.next_batch(cfg.batch);
        out.timings.read_s += t0.elapsed().as_secs_f64();
        if batch.is_empty() {
            break;
        }
        let mut frames: Vec<Option<Frame>> = Vec::with_capacity(batch.len());
        let mut numbers = Vec::with_capacity(batch.len());
        for fr in batch {
            numbers.push(fr.number);
            match fr.result {
                Ok(f) => frames.push(Some(f)),
                Err(e) if cfg.skip_bad => {
                    warn(&format!("skipping {e}"));
                    out.bad_frames.push((fr.number, e.to_string()));
                    frames.push(None);
                }
                Err(e) => return Err(e),
            }
        }
        if out.params.is_none()
            && let Some(first) = frames.iter().flatten().next()
        {
            let t = Instant::now();
            let pool: Vec<&Frame> = frames.iter().flatten().take(POOLED_FRAMES).collect();
            let (p, de, ma, ia, ev) = resolve_run(&pool, cfg)?;
            if let Some(w) = ev.as_ref().and_then(|e| e.warning.as_deref()) {
                warn(w);
            }
            out.minmass_evidence = ev;
            out.params = Some(p);
            out.diameter_estimated = de;
            out.minmass_auto = ma;
            out.invert_auto = ia;
            out.size = (first.width, first.height);
            out.first_frame = Some(first.clone());
            let mut lp = cfg.link.clone();
            if lp.search_range <= 0.0 {
                lp.search_range = 0.5 * p_diameter(&out);
            }
            link = Some(Linker::new(lp));
            out.timings.resolve_s += t.elapsed().as_secs_f64();
        }
        let Some(params) = out.params.clone() else {
            // Only bad frames so far: they are gaps too.
            for &number in &numbers {
                if cfg.kinks.enabled {
                    window.push(slot, number, None);
                }
                slot += 1;
            }
            continue;
        };
        let t = Instant::now();
        let kp = &cfg.kinks;
        // Locate, then the kink profiles (which mask the located grains), each parallel over
        // the batch and timed apart (trackpy's locate has no kink profiles to compare with).
        let feats: Vec<Option<Features>> = frames
            .par_iter()
            .map(|f| f.as_ref().map(|f| locate_tiled(f, &params, tile_period)))
            .collect();
        out.timings.locate_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let located: Vec<Option<(Features, Option<Profile>)>> = frames
            .par_iter()
            .zip(feats)
            .map(|(f, feat)| {
                let (f, feat) = (f.as_ref()?, feat?);
                let grains: Vec<(f64, f64)> =
                    feat.y.iter().copied().zip(feat.x.iter().copied()).collect();
                // The ramp method keeps the grains: a raft on the kink, which does not
                // alternate, is part of the transition it fits.
                let masked: &[(f64, f64)] = if masks_grains(kp) { &grains } else { &[] };
                let prof = kp
                    .enabled
                    .then(|| profile(f, kp, masked, 0.5 * params.diameter));
                Some((feat, prof))
            })
            .collect();
        out.timings.profiles_s += t.elapsed().as_secs_f64();
        for ((number, frame), loc) in numbers.iter().zip(&frames).zip(located) {
            let this_slot = slot;
            slot += 1;
            let Some((feat, prof)) = loc else {
                if kp.enabled {
                    window.push(this_slot, *number, None);
                }
                continue;
            };
            let t = Instant::now();
            let ids = link
                .as_mut()
                .expect("linker set with params")
                .push(this_slot, &feat.y, &feat.x);
            out.timings.link_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            if kp.enabled {
                window.push(this_slot, *number, prof);
                window.detect_ready(kp, &mut ktrack, &mut out.kinks, false);
            }
            out.timings.kinks_s += t.elapsed().as_secs_f64();
            let ft = &mut out.features;
            ft.frame.extend(std::iter::repeat_n(*number, feat.len()));
            slots.extend(std::iter::repeat_n(this_slot, feat.len()));
            ft.particle.extend(ids);
            append(&mut ft.f, feat);
            out.frames.push(*number);
            out.times_s.push(frame.as_ref().and_then(|f| f.time_s));
        }
        progress(Progress { done: slot, total });
    }
    if cfg.kinks.enabled {
        let t = Instant::now();
        window.detect_ready(&cfg.kinks, &mut ktrack, &mut out.kinks, true);
        out.timings.kinks_s += t.elapsed().as_secs_f64();
    }
    if out.params.is_none() {
        return Err(TrackError::NoFrames {
            input: format!("{reader:?}: no readable frame"),
        });
    }
    out.link_stats = link.as_ref().map(|l| l.stats.clone()).unwrap_or_default();
    if let Some(l) = link.as_ref().filter(|l| l.params.gap_close > 0) {
        let t = Instant::now();
        let ft = &mut out.features;
        let gp = GapParams {
            max_gap: l.params.gap_close,
            search_range: l.params.search_range,
            period_y: l.params.period_y,
        };
        let (ids, st) = close_gaps(&slots, &ft.f.y, &ft.f.x, &ft.particle, &gp);
        ft.particle = ids;
        out.link_stats.trajectories_before_gap_closing = st.trajectories_before;
        out.link_stats.gap_joins = st.joins;
        out.timings.link_s += t.elapsed().as_secs_f64();
    }
    out.features.keep = filter_stubs(&out.features.particle, cfg.min_length);
    Ok(out)
}

/// Kink profiles of consecutive slots (frames in reading order, gaps included) for the
/// demodulation windows; a frame's kinks are detected once the profiles its window needs
/// after it are in (or at the end of the run), in slot order.
#[derive(Debug, Default)]
struct KinkWindow {
    /// Slot of `entries[0]`.
    base: usize,
    /// Frame number and profile (`None`: a gap or a frame without one) per slot.
    entries: VecDeque<(usize, Option<Profile>)>,
    /// Next slot whose kinks are to be detected.
    next: usize,
}

impl KinkWindow {
    fn push(&mut self, slot: usize, number: usize, prof: Option<Profile>) {
        if self.entries.is_empty() {
            self.base = slot;
            self.next = self.next.max(slot);
        }
        debug_assert_eq!(
            slot,
            self.base + self.entries.len(),
            "slots are consecutive"
        );
        self.entries.push_back((number, prof));
    }

    fn get(&self, slot: usize) -> Option<&Profile> {
        self.entries.get(slot.checked_sub(self.base)?)?.1.as_ref()
    }

    /// Detects every frame whose window is complete (all remaining ones when `flush`).
    fn detect_ready(
        &mut self,
        kp: &KinkParams,
        ktrack: &mut KinkTracker,
        kinks: &mut KinkTable,
        flush: bool,
    ) {
        let n = kp.period_frames;
        let (back, ahead) = if n > 0 { kp.window() } else { (0, 0) };
        let end = self.base + self.entries.len(); // one past the last slot
        while self.next < end && (flush || self.next + ahead * n < end) {
            let k = self.next;
            self.next += 1;
            let (number, Some(own)) = (self.entries[k - self.base].0, self.get(k)) else {
                continue;
            };
            let used = if n == 0 {
                Some(own.clone())
            } else {
                let set: Vec<(i64, f32, &Profile)> = (-(back as i64)..=ahead as i64)
                    .filter_map(|j| {
                        let s = k as i64 + j * n as i64;
                        (s >= 0)
                            .then_some(s as usize)
                            .and_then(|s| self.get(s))
                            .map(|p| (j, kp.end_weight(j), p))
                    })
                    .collect();
                // The crossing method wants its M periods; the ramp method takes what the
                // ends of the run give (at least two periods).
                let full = kp.method == KinkMethod::Crossing;
                if (full && set.len() < back + 1) || set.len() < 2 {
                    None
                } else {
                    Profile::demodulate_weighted(&set)
                }
            };
            if let Some(used) = used {
                let (lines, by) = detect_found(&used, kp);
                match by {
                    FoundBy::Level => kinks.found_by_level += 1,
                    FoundBy::LocalStep => kinks.found_by_local_step += 1,
                    FoundBy::Ramp => kinks.found_by_ramp += 1,
                    FoundBy::NoLine => {}
                }
                let ids = ktrack.push(&lines, kp.search_px);
                for (l, id) in lines.iter().zip(ids) {
                    for (y, x) in l.y.iter().zip(&l.x) {
                        kinks.frame.push(number);
                        kinks.kink.push(id);
                        kinks.y.push(*y);
                        kinks.x.push(*x);
                    }
                }
            }
        }
        // Keep what the next frame's window reaches back to.
        let keep_from = self.next.saturating_sub(back * n);
        while self.base < keep_from && !self.entries.is_empty() {
            self.entries.pop_front();
            self.base += 1;
        }
    }
}

fn p_diameter(out: &TrackOutput) -> f64 {
    out.params.as_ref().map_or(10.0, |p| p.diameter)
}

fn append(dst: &mut Features, src: Features) {
    dst.x.extend(src.x);
    dst.y.extend(src.y);
    dst.mass.extend(src.mass);
    dst.size.extend(src.size);
    dst.ecc.extend(src.ecc);
    dst.signal.extend(src.signal);
    dst.raw_mass.extend(src.raw_mass);
    dst.ep.extend(src.ep);
}
