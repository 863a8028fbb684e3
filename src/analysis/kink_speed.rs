//! The kink's speed under steering (the paper's Fig. 1), from a simulation's kink lines: the
//! seeded kink followed by its id through the run ([`follow_seeded`]) and its speed, the
//! least-squares slope of its mean x against time away from the walls ([`kink_speed`]). The
//! steering law over Δφ is [`crate::stats::fit_sine_law`].

use crate::Estimate;
use crate::stats::fit_line;

/// The kinks of one strobe: frame, time (s), and (id, mean x in m) of each kink line.
#[derive(Debug, Clone, PartialEq)]
pub struct KinkFrame {
    /// Strobe frame number.
    pub frame: u64,
    /// Time (s).
    pub t: f64,
    /// (id, mean x (m)) of each kink.
    pub kinks: Vec<(u32, f64)>,
}

/// The seeded kink followed through a run.
#[derive(Debug, Clone, PartialEq)]
pub struct KinkTrack {
    /// (t s, x m) of the followed kink, every strobe it was seen in.
    pub points: Vec<(f64, f64)>,
    /// Strobes that saw more than one kink.
    pub extra_kink_frames: usize,
    /// What became of it: "stayed" or "reached the left/right wall at t = … s", and how many
    /// strobes in between saw no kink.
    pub fate: String,
}

/// Follows the kink seen at the first strobe nearest `x_seed` (m) by its id (or, where that id
/// is gone, the kink nearest its last position), until it comes within `margin` of a wall.
pub fn follow_seeded(frames: &[KinkFrame], x_seed: f64, lx: f64, margin: f64) -> KinkTrack {
    let extra_kink_frames = frames.iter().filter(|f| f.kinks.len() > 1).count();
    let Some(first) = frames.first() else {
        return KinkTrack {
            points: Vec::new(),
            extra_kink_frames,
            fate: "no kink seen".into(),
        };
    };
    let mut id = first
        .kinks
        .iter()
        .min_by(|a, b| (a.1 - x_seed).abs().total_cmp(&(b.1 - x_seed).abs()))
        .map(|k| k.0);
    let mut points = Vec::new();
    let mut fate = "stayed".to_string();
    let mut last_frame = first.frame;
    let mut lost = 0;
    for f in frames {
        // By id; when the detector gave the line a new id (a jump of more than its 8 σ between
        // windows, as in the first windows after seeding), the kink nearest the last position.
        let last_x = points.last().map_or(x_seed, |p: &(f64, f64)| p.1);
        let Some(&(k, x)) = f.kinks.iter().find(|k| Some(k.0) == id).or_else(|| {
            f.kinks
                .iter()
                .min_by(|a, b| (a.1 - last_x).abs().total_cmp(&(b.1 - last_x).abs()))
        }) else {
            continue;
        };
        id = Some(k);
        lost += f.frame.saturating_sub(last_frame + 1);
        last_frame = f.frame;
        points.push((f.t, x));
        if x < margin || x > lx - margin {
            let side = if x < margin { "left" } else { "right" };
            fate = format!("reached the {side} wall at t = {:.3} s", f.t);
            break;
        }
    }
    if lost > 0 {
        fate = format!("{fate}; unseen in {lost} strobes");
    }
    KinkTrack {
        points,
        extra_kink_frames,
        fate,
    }
}

/// The followed kink's speed (m/s) ± standard error: the slope of x against t over its points
/// after the first `skip`, those within `margin` (m) of a wall left out (the kink stops there);
/// NaN below three points.
///
/// The error is the larger of the fit's standard error and the spread of the slopes of
/// [`SPEED_BLOCK_STROBES`]-strobe blocks (at least 3; standard deviation over √blocks) where
/// there are 30 points or more. A kink's position wanders (±2–3 σ over about 50 T on
/// `kink-steer`), so the residuals about the line are correlated and the fit's standard
/// error alone understated the uncertainty 10 to 20 times on 300 T runs.
pub fn kink_speed(track: &KinkTrack, skip: usize, lx: f64, margin: f64) -> Estimate {
    let (t, x): (Vec<f64>, Vec<f64>) = track
        .points
        .iter()
        .skip(skip)
        .copied()
        .filter(|p| p.1 >= margin && p.1 <= lx - margin)
        .unzip();
    let Some(line) = fit_line(&t, &x, None) else {
        return Estimate::NAN;
    };
    let n = t.len();
    let mut err = line.slope_err;
    if n >= 30 {
        let blocks = (n / SPEED_BLOCK_STROBES).max(3);
        let len = n / blocks;
        let slopes: Vec<f64> = (0..blocks)
            .filter_map(|b| fit_line(&t[b * len..(b + 1) * len], &x[b * len..(b + 1) * len], None))
            .map(|l| l.slope)
            .collect();
        if slopes.len() >= 3 {
            let m = slopes.iter().sum::<f64>() / slopes.len() as f64;
            let var =
                slopes.iter().map(|s| (s - m).powi(2)).sum::<f64>() / (slopes.len() - 1) as f64;
            err = err.max((var / slopes.len() as f64).sqrt());
        }
    }
    Estimate {
        value: line.slope,
        err,
    }
}

/// Strobes per block of the kink speed's block error ([`kink_speed`]).
pub const SPEED_BLOCK_STROBES: usize = 50;

#[cfg(test)]
mod tests {
    use super::*;

    /// A kink moving at 2 m/s with ±0.1 m jitter: the speed within the jitter's reach; the
    /// points within the wall margin and the first `skip` left out.
    #[test]
    fn the_kink_speed_is_the_slope_away_from_the_walls() {
        let points: Vec<(f64, f64)> = (0..10)
            .map(|k| {
                let t = f64::from(k);
                (t, 1.0 + 2.0 * t + if k % 2 == 0 { 0.1 } else { -0.1 })
            })
            .collect();
        let track = KinkTrack {
            points,
            extra_kink_frames: 0,
            fate: "stayed".into(),
        };
        let v = kink_speed(&track, 0, 100.0, 0.5);
        assert!(
            (v.value - 2.0).abs() < 0.03 && v.err > 0.0 && v.err < 0.05,
            "{v:?}"
        );
        // Only x in [0.5, 6]: three points (t = 1, 2 … x = 2.9, 5.1 and t = 0 x = 1.1).
        let near = kink_speed(&track, 0, 6.5, 0.5);
        assert!(near.value.is_finite());
        assert!(kink_speed(&track, 9, 100.0, 0.5).value.is_nan());
    }

    /// A kink drifting at 1 m/s on a wandering walk (steps of ±0.3 m, a fixed pseudo-random
    /// sequence): the error is the blocks' spread, several times the line fit's alone.
    #[test]
    fn a_wandering_kink_gets_the_error_of_its_blocks() {
        let mut x = 0.0;
        let mut state = 12345u64;
        let points: Vec<(f64, f64)> = (0..300)
            .map(|k| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                x += 1.0 + if (state >> 33) % 2 == 0 { 0.3 } else { -0.3 };
                (f64::from(k), x)
            })
            .collect();
        let track = KinkTrack {
            points: points.clone(),
            extra_kink_frames: 0,
            fate: "stayed".into(),
        };
        let v = kink_speed(&track, 0, 1e9, -1e9);
        let (t, xs): (Vec<f64>, Vec<f64>) = points.into_iter().unzip();
        let ols = fit_line(&t, &xs, None).unwrap();
        assert_eq!(v.value, ols.slope);
        assert!((v.value - 1.0).abs() < 4.0 * v.err, "{v:?}");
        assert!(
            v.err > 3.0 * ols.slope_err,
            "{v:?} against {}",
            ols.slope_err
        );
    }

    /// The seeded kink is followed by id past a second kink and stops at the wall.
    #[test]
    fn the_seeded_kink_is_followed_to_the_wall() {
        let frames: Vec<KinkFrame> = (0..10)
            .map(|k| KinkFrame {
                frame: k,
                t: k as f64 * 0.01,
                kinks: if k == 3 {
                    vec![(0, 5.0 - k as f64), (1, 8.0)]
                } else {
                    vec![(0, 5.0 - k as f64)]
                },
            })
            .collect();
        let t = follow_seeded(&frames, 5.0, 10.0, 0.5);
        assert_eq!(t.extra_kink_frames, 1);
        assert_eq!(t.points.len(), 6, "{t:?}");
        assert!(t.fate.contains("left wall"), "{}", t.fate);
        // A new id for the same line (a jump between windows) and a strobe with no kink.
        let mut renamed = frames[..4].to_vec();
        renamed[2].kinks = vec![(7, 9.5)];
        renamed[3].frame = 5;
        renamed[3].kinks = vec![(8, 2.1), (7, 9.0)];
        let t = follow_seeded(&renamed, 5.0, 10.0, 0.5);
        assert_eq!(t.points.len(), 4);
        assert_eq!(t.points[3].1, 9.0, "{t:?}");
        assert_eq!(t.fate, "stayed; unseen in 2 strobes");
    }
}
