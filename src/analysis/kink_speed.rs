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
pub fn kink_speed(track: &KinkTrack, skip: usize, lx: f64, margin: f64) -> Estimate {
    let (t, x): (Vec<f64>, Vec<f64>) = track
        .points
        .iter()
        .skip(skip)
        .copied()
        .filter(|p| p.1 >= margin && p.1 <= lx - margin)
        .unzip();
    fit_line(&t, &x, None).map_or(Estimate::NAN, |l| Estimate {
        value: l.slope,
        err: l.slope_err,
    })
}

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
