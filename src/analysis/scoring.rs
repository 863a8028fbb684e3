//! The tracker held against the truth of rendered frames: grains (recall, precision, RMS
//! position error) and kink lines (frames found, RMS error of the mean line), in pixels.

use std::collections::BTreeMap;

/// A grain of the truth: frame, centre (px), radius (px).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthGrain {
    /// Frame.
    pub frame: u64,
    /// x (px).
    pub x: f64,
    /// y (px).
    pub y: f64,
    /// Radius (px).
    pub radius: f64,
}

/// The tracker's grains against the truth.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct GrainScore {
    /// Truth grains found / truth grains.
    pub recall: f64,
    /// Matched features / features (at most 1).
    pub precision: f64,
    /// RMS distance of the matched features (px).
    pub rms_px: f64,
    /// Truth grains.
    pub truth: usize,
}

/// Matches each truth grain to the nearest feature (frame, x, y px) of its frame within half
/// its radius. `period_y` (px): the frames tile in y (a periodic box's, camera.toml
/// `tiles_y`), so y distances are taken the short way round: a grain at y = 0.5 px located at
/// y = 59.8 px of a 60 px frame is 0.7 px off, not 59.3.
pub fn score_grains(
    truth: &[TruthGrain],
    features: &[(u64, f64, f64)],
    period_y: Option<f64>,
) -> GrainScore {
    let dy = |a: f64, b: f64| {
        let d = (a - b).abs();
        match period_y {
            Some(p) if p > 0.0 => {
                let d = d.rem_euclid(p);
                d.min(p - d)
            }
            _ => d,
        }
    };
    let mut by_frame: BTreeMap<u64, Vec<(f64, f64)>> = BTreeMap::new();
    for &(frame, x, y) in features {
        by_frame.entry(frame).or_default().push((x, y));
    }
    let (mut hit, mut se) = (0usize, 0.0);
    for g in truth {
        let best = by_frame
            .get(&g.frame)
            .into_iter()
            .flatten()
            .map(|&(x, y)| (x - g.x).powi(2) + dy(y, g.y).powi(2))
            .fold(f64::INFINITY, f64::min);
        if best.sqrt() < 0.5 * g.radius {
            hit += 1;
            se += best;
        }
    }
    let n = truth.len();
    GrainScore {
        recall: hit as f64 / n.max(1) as f64,
        precision: (hit as f64 / features.len().max(1) as f64).min(1.0),
        rms_px: (se / hit.max(1) as f64).sqrt(),
        truth: n,
    }
}

/// The tracker's kink lines against the truth.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct KinkScore {
    /// Frames with a truth kink.
    pub truth_frames: usize,
    /// Of those, frames where the tracker found a kink.
    pub found_frames: usize,
    /// RMS of the mean-line x error over those frames (px).
    pub rms_px: f64,
}

impl KinkScore {
    /// Whether the tracker's lines can stand in for the truth: found in at least half the
    /// frames, mean line within `tolerance_px` RMS.
    pub fn usable(&self, tolerance_px: f64) -> bool {
        2 * self.found_frames >= self.truth_frames && self.rms_px <= tolerance_px
    }
}

/// The mean x of every kink point per frame, from (frame, x) rows; frames without a kink absent.
pub fn mean_kink_x(rows: impl IntoIterator<Item = (u64, f64)>) -> BTreeMap<u64, f64> {
    let mut m: BTreeMap<u64, (f64, usize)> = BTreeMap::new();
    for (frame, x) in rows {
        let e = m.entry(frame).or_insert((0.0, 0));
        e.0 += x;
        e.1 += 1;
    }
    m.into_iter().map(|(f, (s, n))| (f, s / n as f64)).collect()
}

/// Mean kink lines per frame (as [`mean_kink_x`]) of the tracker against the truth.
pub fn score_kinks(truth: &BTreeMap<u64, f64>, found: &BTreeMap<u64, f64>) -> KinkScore {
    let (mut n, mut se) = (0usize, 0.0);
    for (frame, tx) in truth {
        if let Some(fx) = found.get(frame) {
            n += 1;
            se += (fx - tx).powi(2);
        }
    }
    KinkScore {
        truth_frames: truth.len(),
        found_frames: n,
        rms_px: (se / n.max(1) as f64).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grains_are_scored_against_constructed_truth() {
        let g = |frame, x, y| TruthGrain {
            frame,
            x,
            y,
            radius: 4.0,
        };
        let truth = [g(0, 10.0, 10.0), g(0, 30.0, 10.0), g(1, 10.0, 10.0)];
        // One exact, one 1 px off, one beyond half a radius, one spurious.
        let features = [
            (0, 10.0, 10.0),
            (0, 31.0, 10.0),
            (1, 13.0, 10.0),
            (1, 50.0, 50.0),
        ];
        let s = score_grains(&truth, &features, None);
        assert!((s.recall - 2.0 / 3.0).abs() < 1e-12);
        assert!((s.precision - 0.5).abs() < 1e-12);
        assert!((s.rms_px - 0.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(s.truth, 3);
    }

    #[test]
    fn a_periodic_frame_scores_across_its_edge() {
        let truth = [TruthGrain {
            frame: 0,
            x: 10.0,
            y: 0.5,
            radius: 4.0,
        }];
        let features = [(0, 10.0, 59.8)];
        assert_eq!(score_grains(&truth, &features, None).recall, 0.0);
        let s = score_grains(&truth, &features, Some(60.0));
        assert_eq!(s.recall, 1.0);
        assert!((s.rms_px - 0.7).abs() < 1e-9, "{}", s.rms_px);
    }

    #[test]
    fn kinks_are_scored_by_their_mean_line() {
        let truth = mean_kink_x([(0, 10.0), (0, 12.0), (1, 10.0), (2, 10.0)]);
        let found = mean_kink_x([(0, 13.0), (2, 8.0)]);
        let s = score_kinks(&truth, &found);
        assert_eq!((s.truth_frames, s.found_frames), (3, 2));
        assert!((s.rms_px - ((4.0 + 4.0) / 2.0f64).sqrt()).abs() < 1e-12);
        assert!(s.usable(2.0) && !s.usable(1.9));
    }
}
