//! Link: features of successive frames joined into trajectories, as trackpy's `link` does,
//! streaming one frame at a time.
//!
//! Per frame ([`Linker::push`]):
//! 1. sources are the tracks seen within the last `memory + 1` frames, at their predicted
//!    positions (last position, plus with `predict` the track's own last velocity times the
//!    frames elapsed; a young track borrows the velocity of the nearest track that has one —
//!    grains ride the surface flow and follow a moving kink together);
//! 2. every source–feature pair closer than `search_range` is a candidate; candidates form
//!    connected subnetworks;
//! 3. each subnetwork is solved exactly: minimum Σ d² with an unlinked source costing
//!    `search_range²` (trackpy's cost), by the Hungarian method ([`assign::hungarian`]); never
//!    greedy. A subnetwork with more than `max_subnet` sources is split by shrinking the search
//!    range inside it by 10 % steps (as trackpy's adaptive search) and counted in
//!    [`LinkStats::oversize_subnets`], so the run says so instead of failing;
//! 4. unmatched features start new tracks (ids 0, 1, … in order of appearance).
//!
//! With `period_y` (frames of a box periodic in y, one period high: a simulation's render) every
//! distance, prediction and velocity takes the nearest image in y, so that a grain that leaves
//! through the top edge and comes back through the bottom keeps its id.
//!
//! With `gap_close` > 0, [`gaps::close_gaps`] then joins trajectories end to start across
//! longer gaps, in one optimal assignment over the run; [`filter_stubs`] keeps trajectories
//! with at least `min_length` points.

pub mod assign;
pub mod gaps;

use std::collections::BTreeMap;

use assign::Edge;

/// Linking parameters (px, frames).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LinkParams {
    /// Largest displacement between linked features, px (after prediction).
    pub search_range: f64,
    /// Frames a grain may vanish and keep its id.
    pub memory: usize,
    /// Velocity predictor on (off = trackpy's default, no prediction).
    pub predict: bool,
    /// Largest subnetwork solved at full search range (sources).
    pub max_subnet: usize,
    /// The period of y in px, when the field of view is one period of a periodic box.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub period_y: Option<f64>,
    /// After the last frame, join trajectories across gaps of up to this many frames
    /// ([`gaps::close_gaps`]); 0: off (trackpy's linking).
    pub gap_close: usize,
}

impl LinkParams {
    /// `dy` reduced to the nearest image when y is periodic.
    fn wrap_dy(&self, dy: f64) -> f64 {
        match self.period_y {
            Some(p) if p > 0.0 => dy - p * (dy / p).round(),
            _ => dy,
        }
    }

    /// The y shifts under which a feature can be the nearest image of a source.
    fn images(&self) -> &'static [f64] {
        if self.period_y.is_some_and(|p| p > 0.0) {
            &[0.0, -1.0, 1.0]
        } else {
            &[0.0]
        }
    }
}

/// What the linker did, for the log and `track.toml`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct LinkStats {
    /// Subnetworks with at least two sources or two features.
    pub subnets: usize,
    /// Sources in the largest subnetwork met.
    pub largest_subnet: usize,
    /// Subnetworks that had to be split with a shrunk search range.
    pub oversize_subnets: usize,
    /// Trajectories before gap closing, and the joins it made (0, 0 when off).
    pub trajectories_before_gap_closing: usize,
    /// See `trajectories_before_gap_closing`.
    pub gap_joins: usize,
}

#[derive(Debug, Clone)]
struct Track {
    id: usize,
    y: f64,
    x: f64,
    slot: usize,
    vel: Option<(f64, f64)>,
}

/// The streaming linker.
#[derive(Debug, Clone)]
pub struct Linker {
    /// Parameters.
    pub params: LinkParams,
    /// Counters.
    pub stats: LinkStats,
    tracks: Vec<Track>,
    next_id: usize,
}

impl Linker {
    /// A linker with no tracks.
    pub fn new(params: LinkParams) -> Linker {
        Linker {
            params,
            stats: LinkStats::default(),
            tracks: Vec::new(),
            next_id: 0,
        }
    }

    /// Links the features (`y`, `x`, px) of slot `slot` (the frame's position in the selected
    /// sequence, so a skipped bad frame counts against `memory`); returns a particle id for
    /// each feature.
    pub fn push(&mut self, slot: usize, y: &[f64], x: &[f64]) -> Vec<usize> {
        let n = y.len();
        let sr = self.params.search_range;
        let memory = self.params.memory;
        self.tracks
            .retain(|t| slot > t.slot && slot - t.slot <= memory + 1);
        // 1. Predicted source positions.
        let preds: Vec<(f64, f64)> = (0..self.tracks.len())
            .map(|i| {
                let t = &self.tracks[i];
                let dt = (slot - t.slot) as f64;
                match (
                    self.params.predict,
                    t.vel.or_else(|| self.borrowed_velocity(i)),
                ) {
                    (true, Some((vy, vx))) => (t.y + vy * dt, t.x + vx * dt),
                    _ => (t.y, t.x),
                }
            })
            .collect();
        // 2. Candidate pairs via a cell grid on the features.
        let cell = sr.max(1e-9);
        let key = |y: f64, x: f64| ((y / cell).floor() as i64, (x / cell).floor() as i64);
        let mut grid: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
        for j in 0..n {
            grid.entry(key(y[j], x[j])).or_default().push(j);
        }
        let ns = self.tracks.len();
        let period = self.params.period_y.unwrap_or(0.0);
        let mut edges: Vec<Edge> = Vec::new();
        for (s, &(py, px)) in preds.iter().enumerate() {
            for &image in self.params.images() {
                let py = py + image * period;
                let (ky, kx) = key(py, px);
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        if let Some(list) = grid.get(&(ky + dy, kx + dx)) {
                            for &j in list {
                                let d2 = (y[j] - py).powi(2) + (x[j] - px).powi(2);
                                if d2 < sr * sr {
                                    edges.push((s, j, d2));
                                }
                            }
                        }
                    }
                }
            }
        }
        // A pair met through two images (a period under two search ranges) keeps the nearer.
        edges.sort_by(|a, b| (a.0, a.1).cmp(&(b.0, b.1)).then(a.2.total_cmp(&b.2)));
        edges.dedup_by_key(|e| (e.0, e.1));
        let mut dest_of: Vec<Option<usize>> = vec![None; ns];
        self.solve(&edges, sr, &mut dest_of);
        // 4. Update tracks and ids.
        let mut ids = vec![usize::MAX; n];
        for (s, d) in dest_of.iter().enumerate() {
            if let Some(j) = *d {
                let t = &mut self.tracks[s];
                let dt = (slot - t.slot) as f64;
                let dy = self.params.wrap_dy(y[j] - t.y);
                t.vel = Some((dy / dt, (x[j] - t.x) / dt));
                t.y = y[j];
                t.x = x[j];
                t.slot = slot;
                ids[j] = t.id;
            }
        }
        for j in 0..n {
            if ids[j] == usize::MAX {
                ids[j] = self.next_id;
                self.tracks.push(Track {
                    id: self.next_id,
                    y: y[j],
                    x: x[j],
                    slot,
                    vel: None,
                });
                self.next_id += 1;
            }
        }
        ids
    }

    /// Velocity of the nearest other track that has one and was seen in the latest slot.
    fn borrowed_velocity(&self, i: usize) -> Option<(f64, f64)> {
        let t = &self.tracks[i];
        let reach = (3.0 * self.params.search_range).powi(2);
        self.tracks
            .iter()
            .filter(|o| o.id != t.id && o.vel.is_some())
            .map(|o| {
                let dy = self.params.wrap_dy(o.y - t.y);
                (dy * dy + (o.x - t.x).powi(2), o)
            })
            .filter(|(d2, _)| *d2 < reach)
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.id.cmp(&b.1.id)))
            .and_then(|(_, o)| o.vel)
    }

    /// Step 3: split `edges` into subnetworks and assign each optimally.
    fn solve(&mut self, edges: &[Edge], sr: f64, dest_of: &mut [Option<usize>]) {
        for comp in assign::subnetworks(edges) {
            self.solve_component(&comp, sr, sr, dest_of);
        }
    }

    fn solve_component(
        &mut self,
        comp: &[Edge],
        sr: f64,
        range: f64,
        dest_of: &mut [Option<usize>],
    ) {
        let count = |k: fn(&Edge) -> usize| {
            let mut v: Vec<usize> = comp.iter().map(k).collect();
            v.sort_unstable();
            v.dedup();
            v.len()
        };
        let (srcs, dsts) = (count(|e| e.0), count(|e| e.1));
        if srcs > 1 || dsts > 1 {
            self.stats.subnets += 1;
        }
        self.stats.largest_subnet = self.stats.largest_subnet.max(srcs);
        if srcs > self.params.max_subnet && range > 0.05 * sr {
            // Degrade gracefully: shrink the range inside this subnetwork and split it again.
            self.stats.oversize_subnets += 1;
            let shrunk = 0.9 * range;
            let kept: Vec<Edge> = comp
                .iter()
                .copied()
                .filter(|e| e.2 < shrunk * shrunk)
                .collect();
            for c in assign::subnetworks(&kept) {
                self.solve_component(&c, sr, shrunk, dest_of);
            }
            return;
        }
        for (s, d) in assign::match_subnetwork(comp, sr * sr) {
            dest_of[s] = Some(d);
        }
    }
}

/// Keeps trajectories with at least `min_length` points (trackpy's `filter_stubs`): a mask
/// over `particle`.
pub fn filter_stubs(particle: &[usize], min_length: usize) -> Vec<bool> {
    let mut count: BTreeMap<usize, usize> = BTreeMap::new();
    for &p in particle {
        *count.entry(p).or_default() += 1;
    }
    particle.iter().map(|p| count[p] >= min_length).collect()
}
