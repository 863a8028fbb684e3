//! Gap closing: trajectories of the streaming linker joined end to start across gaps longer
//! than its `memory`, in one optimal assignment over the whole run (the second step of the
//! LAP tracker of Jaqaman et al. 2008, u-track; TrackMate's "gap closing").
//!
//! Why: a large grain on a shaken layer is partly buried for stretches of frames (the
//! fluidised surface covers it, the kink's rolls turn it under); the streaming linker forgets it
//! after `memory` frames and gives it a new id when it shows again. Raising `memory` does not
//! mend that: every forgotten source would stay a candidate for every feature in every frame.
//! Here, after the last frame, each trajectory's end may be joined to a later trajectory's start:
//! - candidates: end of A in slot a, start of B in slot b, 1 ≤ b − a ≤ `max_gap`, and the
//!   distance d (nearest image in y when the frames are periodic) within `search_range`·√(b − a)
//!   (a grain random-walks at the strobe: its spread grows as the square root of the gap);
//! - cost d²/(b − a), the squared displacement per frame, against `search_range`² for leaving
//!   an end or a start unjoined (trackpy's cost of an unlinked source), so a join is never worse
//!   than the one the streaming linker would have made in a single frame;
//! - each connected subnetwork of ends and starts solved exactly by the Hungarian method, as
//!   the frame-to-frame step ([`super::assign::hungarian`]).
//!
//! Joined chains take the id of their first trajectory, then ids are renumbered 0, 1, … in order
//! of first appearance, so the output reads as the streaming linker's.

use std::collections::BTreeMap;

use super::assign::{Edge, match_subnetwork, subnetworks};

/// Gap-closing parameters (px, slots).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapParams {
    /// The longest gap joined, slots (frames of the selection, skipped frames included).
    pub max_gap: usize,
    /// The frame-to-frame search range, px; a gap of g slots reaches √g times as far.
    pub search_range: f64,
    /// The period of y in px, when the frames are one period of a periodic box.
    pub period_y: Option<f64>,
}

/// What gap closing did.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct GapStats {
    /// Trajectories before.
    pub trajectories_before: usize,
    /// Joins made (trajectories after = before − joins).
    pub joins: usize,
    /// Candidate end–start pairs considered.
    pub candidates: usize,
}

#[derive(Debug, Clone, Copy)]
struct Span {
    first: (usize, f64, f64),
    last: (usize, f64, f64),
}

/// Joins trajectories across gaps; `slot`, `y`, `x`, `particle` are per feature. Returns the new
/// particle ids (per feature) and what was done.
pub fn close_gaps(
    slot: &[usize],
    y: &[f64],
    x: &[f64],
    particle: &[usize],
    p: &GapParams,
) -> (Vec<usize>, GapStats) {
    let mut spans: BTreeMap<usize, Span> = BTreeMap::new();
    for i in 0..particle.len() {
        let here = (slot[i], y[i], x[i]);
        spans
            .entry(particle[i])
            .and_modify(|s| {
                if here.0 < s.first.0 {
                    s.first = here;
                }
                if here.0 >= s.last.0 {
                    s.last = here;
                }
            })
            .or_insert(Span {
                first: here,
                last: here,
            });
    }
    let ids: Vec<usize> = spans.keys().copied().collect();
    let mut stats = GapStats {
        trajectories_before: ids.len(),
        ..GapStats::default()
    };
    let sr = p.search_range;
    let wrap = |dy: f64| match p.period_y {
        Some(per) if per > 0.0 => dy - per * (dy / per).round(),
        _ => dy,
    };
    // Candidate (end row, start column, cost), rows and columns indexing `ids`.
    let mut edges: Vec<Edge> = Vec::new();
    if p.max_gap > 0 && sr > 0.0 {
        // Starts by slot, so each end looks only at the next `max_gap` slots.
        let mut starts: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
        for (k, id) in ids.iter().enumerate() {
            starts.entry(spans[id].first.0).or_default().push(k);
        }
        for (a, id) in ids.iter().enumerate() {
            let (sa, ya, xa) = spans[id].last;
            for (&sb, list) in starts.range(sa + 1..=sa + p.max_gap) {
                let g = (sb - sa) as f64;
                for &b in list {
                    let (_, yb, xb) = spans[&ids[b]].first;
                    let d2 = wrap(yb - ya).powi(2) + (xb - xa).powi(2);
                    if d2 < sr * sr * g {
                        edges.push((a, b, d2 / g));
                    }
                }
            }
        }
    }
    stats.candidates = edges.len();
    let next = assign_components(&edges, ids.len(), sr * sr);
    stats.joins = next.iter().flatten().count();
    // Chains: the head is a trajectory no end was joined to.
    let mut has_prev = vec![false; ids.len()];
    for &n in next.iter().flatten() {
        has_prev[n] = true;
    }
    let mut head_of = vec![usize::MAX; ids.len()];
    for h in (0..ids.len()).filter(|&k| !has_prev[k]) {
        let mut k = h;
        loop {
            head_of[k] = h;
            match next[k] {
                Some(n) => k = n,
                None => break,
            }
        }
    }
    // Renumber heads in order of first appearance (the features' order).
    let index: BTreeMap<usize, usize> = ids.iter().enumerate().map(|(k, &id)| (id, k)).collect();
    let mut renumber: BTreeMap<usize, usize> = BTreeMap::new();
    let out = particle
        .iter()
        .map(|id| {
            let head = head_of[index[id]];
            let n = renumber.len();
            *renumber.entry(head).or_insert(n)
        })
        .collect();
    (out, stats)
}

/// The optimal joins of `edges` (end row, start column, cost), each connected subnetwork
/// solved by the Hungarian method with `unjoined` the cost of leaving a row unjoined; returns
/// the joined column of every row (`n` rows and columns).
fn assign_components(edges: &[Edge], n: usize, unjoined: f64) -> Vec<Option<usize>> {
    let mut next = vec![None; n];
    for comp in subnetworks(edges) {
        for (a, b) in match_subnetwork(&comp, unjoined) {
            next[a] = Some(b);
        }
    }
    next
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(rows: &[(usize, f64, f64, usize)], p: &GapParams) -> (Vec<usize>, GapStats) {
        let slot: Vec<usize> = rows.iter().map(|r| r.0).collect();
        let y: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let x: Vec<f64> = rows.iter().map(|r| r.2).collect();
        let id: Vec<usize> = rows.iter().map(|r| r.3).collect();
        close_gaps(&slot, &y, &x, &id, p)
    }

    const P: GapParams = GapParams {
        max_gap: 10,
        search_range: 5.0,
        period_y: None,
    };

    /// Two grains, each lost for six frames and found again 4 px from where it vanished:
    /// each is one trajectory again, and the two are not crossed.
    #[test]
    fn a_grain_lost_for_a_while_keeps_one_id() {
        let rows = [
            (0, 10.0, 10.0, 0),
            (0, 10.0, 50.0, 1),
            (1, 10.5, 10.0, 0),
            (1, 10.0, 50.5, 1),
            (8, 13.0, 12.0, 2), // grain 0 again (d = 3.9 px over 7 slots)
            (8, 10.0, 54.0, 3), // grain 1 again
            (9, 13.5, 12.0, 2),
        ];
        let (ids, st) = run(&rows, &P);
        assert_eq!(ids, vec![0, 1, 0, 1, 0, 1, 0]);
        assert_eq!((st.trajectories_before, st.joins), (4, 2));
    }

    /// Beyond the gap, beyond √g search ranges, or overlapping in time: not joined.
    #[test]
    fn far_late_or_overlapping_trajectories_stay_apart() {
        let rows = [
            (0, 0.0, 0.0, 0),
            (20, 0.0, 1.0, 1), // gap 20 > 10
            (21, 0.0, 40.0, 2),
            (23, 0.0, 50.0, 3), // 10 px over 2 slots > 5·√2
            (40, 0.0, 0.0, 4),
            (41, 0.0, 0.0, 4),
            (41, 0.0, 2.0, 5), // starts while 4 lives
        ];
        let (ids, st) = run(&rows, &P);
        assert_eq!(st.joins, 0, "{ids:?}");
        assert_eq!(ids, vec![0, 1, 2, 3, 4, 4, 5]);
    }

    /// The assignment is global: the end nearer to both starts goes to the one that leaves
    /// the other end a join too (greedy would take the nearest first and strand one).
    #[test]
    fn joins_are_optimal_not_greedy() {
        let rows = [
            (0, 0.0, 0.0, 0),
            (0, 0.0, 6.0, 1),
            (2, 0.0, 3.0, 2),  // 3 px from end 0, 3 from end 1
            (2, 0.0, -4.0, 3), // 4 px from end 0 only (10 from end 1)
        ];
        let (ids, st) = run(&rows, &P);
        assert_eq!(st.joins, 2);
        assert_eq!(ids, vec![0, 1, 1, 0]);
    }

    /// Across the periodic edge in y.
    #[test]
    fn joins_take_the_nearest_image_in_y() {
        let rows = [(0, 1.0, 5.0, 0), (3, 77.0, 5.0, 1)];
        let periodic = GapParams {
            period_y: Some(78.0),
            ..P
        };
        assert_eq!(run(&rows, &periodic).0, vec![0, 0]);
        assert_eq!(run(&rows, &P).0, vec![0, 1]);
    }
}
