//! The container's two sidewalls in a top-view frame, from the column-mean brightness profile
//! (px; the origin at the centre of pixel (0, 0), so a wall on the boundary between columns 9
//! and 10 is at 9.5).
//!
//! A lab's top view shows the granular layer between two walls that look brighter or darker
//! than the grains (the walls' tops, or the dark cell beyond them); `kinkseg render` draws no
//! walls (its camera frames the box exactly, the walls on the frame's outer pixel boundaries).
//! Averaged down the rows, the layer's grain texture cancels and each wall is a step of the
//! profile. The finder:
//!
//! 1. a step detector D(c) = mean(p[c, c+k)) − mean(p[c−k, c)), k = max(3, width/100): the
//!    step of brightness across the boundary between columns c−1 and c;
//! 2. candidates: the local maxima of |D| over ±k; significant when |D| exceeds
//!    [`NOISE_FACTOR`] robust standard deviations of D (its median absolute deviation, which
//!    the interior's texture sets) and [`MIN_CONTRAST`] of the largest |profile|;
//! 3. the left wall is the strongest candidate in the left half of the frame, the right wall
//!    the strongest in the right half; a second candidate within [`AMBIGUITY`] of the first
//!    (a wall's outer and inner edge, a strong kink) is refused as ambiguous, and so is a step
//!    whose level does not last over an eighth of the frame inwards ([`PERSIST`]: a bright
//!    wall top or a reflection, not the layer's edge), two steps the same way (a brightness
//!    gradient: the interior must be brighter than both sides, or darker than both) and walls
//!    less than a quarter of the frame apart;
//! 4. each wall's column to a fraction of a pixel: the centroid of the profile's first
//!    differences over the step (a step between two pixels lands on their boundary; a blurred
//!    step on its middle).
//!
//! Every refusal names the columns and steps it saw, so that a user can give the walls by hand
//! (`--wall-columns`).

/// The fraction of a wall's step that must remain over an eighth of the frame inside it.
pub const PERSIST: f64 = 0.65;
/// The fewest columns a profile may have.
pub const MIN_PROFILE_PX: usize = 32;
/// A wall's step must exceed this many robust standard deviations of the step detector.
pub const NOISE_FACTOR: f64 = 8.0;
/// … and this fraction of the profile's largest |value| (counts).
pub const MIN_CONTRAST: f64 = 0.03;
/// A second step at least this fraction of the strongest one, on the same side, makes the
/// wall ambiguous.
pub const AMBIGUITY: f64 = 0.7;

/// One wall found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// Column of the wall's inner face (px, pixel-centre convention).
    pub column_px: f64,
    /// Brightness inside (towards the layer) minus outside (profile units, e.g. counts).
    pub step: f64,
}

/// The two walls.
#[derive(Debug, Clone, PartialEq)]
pub struct Walls {
    /// The wall at the smaller column.
    pub left: Wall,
    /// The wall at the larger column.
    pub right: Wall,
    /// The smallest |step| that counted as a wall (profile units).
    pub needed: f64,
    /// Half window k of the step detector (px).
    pub half_window_px: usize,
}

/// Why two walls could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WallError {
    /// Too few columns.
    #[error("the frame is {width} px wide: the wall finder needs at least {MIN_PROFILE_PX}")]
    TooNarrow {
        /// Columns.
        width: usize,
    },
    /// A NaN or infinite column mean.
    #[error("the column-mean profile is not finite at column {column}")]
    NotFinite {
        /// The column.
        column: usize,
    },
    /// No significant step in one half.
    #[error(
        "no wall in the {side} half of the frame: the strongest step of the column-mean brightness there is {strongest_step:.3} at column {strongest_px:.1}, and a wall needs at least {needed:.3} (the frames may end inside the walls, as kinkseg render's do, whose walls are the frame's outer pixel boundaries)"
    )]
    NoWall {
        /// `left` or `right`.
        side: &'static str,
        /// Where the strongest step is (px).
        strongest_px: f64,
        /// Its size (profile units).
        strongest_step: f64,
        /// The size a wall needs.
        needed: f64,
    },
    /// Two comparable steps on one side.
    #[error(
        "the {side} wall is ambiguous: two steps of the column-mean brightness, {first_step:.3} at column {first_px:.1} and {second_step:.3} at column {second_px:.1} (a wall's outer and inner edge, a bright wall top, or a kink)"
    )]
    Ambiguous {
        /// `left` or `right`.
        side: &'static str,
        /// The strongest step's column (px).
        first_px: f64,
        /// Its size (inside − outside).
        first_step: f64,
        /// The runner-up's column (px).
        second_px: f64,
        /// Its size (inside − outside).
        second_step: f64,
    },
    /// The strongest step does not lead to a level that lasts: a narrow band (a wall top, a
    /// reflection), not the edge of the layer.
    #[error(
        "the {side} wall is doubtful: the step of {step:.3} at column {column_px:.1} does not last (over the next {stretch_px} px towards the centre only {kept:.3} of it remains: a bright or dark band such as a wall top or a reflection, not the layer's edge)"
    )]
    Transient {
        /// `left` or `right`.
        side: &'static str,
        /// The step's column (px).
        column_px: f64,
        /// Its size (inside − outside).
        step: f64,
        /// How far in the level was checked (px).
        stretch_px: usize,
        /// The step that remains there (inside − outside).
        kept: f64,
    },
    /// The two steps go the same way: a gradient, not walls.
    #[error(
        "the two strongest steps go the same way (inside − outside = {left_step:.3} at column {left_px:.1}, {right_step:.3} at column {right_px:.1}): walls make the layer brighter than both sides or darker than both; this is a brightness gradient"
    )]
    SameWay {
        /// Left step's column (px).
        left_px: f64,
        /// Left step (inside − outside).
        left_step: f64,
        /// Right step's column (px).
        right_px: f64,
        /// Right step (inside − outside).
        right_step: f64,
    },
    /// The walls are too close together.
    #[error(
        "the two steps found, at columns {left_px:.1} and {right_px:.1}, are less than a quarter of the {width}-px frame apart: not the container's walls"
    )]
    TooClose {
        /// Left column (px).
        left_px: f64,
        /// Right column (px).
        right_px: f64,
        /// Frame width (px).
        width: usize,
    },
}

/// The mean of each column of a row-major frame of `width` columns.
pub fn column_means(pixels: &[f32], width: usize) -> Vec<f64> {
    let mut sum = vec![0.0f64; width];
    if width == 0 {
        return sum;
    }
    let rows = pixels.len() / width;
    for row in pixels.chunks_exact(width) {
        for (s, &v) in sum.iter_mut().zip(row) {
            *s += f64::from(v);
        }
    }
    sum.iter_mut().for_each(|s| *s /= rows.max(1) as f64);
    sum
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A candidate step: the boundary index c (between columns c−1 and c) and D(c).
#[derive(Debug, Clone, Copy)]
struct Candidate {
    c: usize,
    d: f64,
}

/// The centroid of the first differences of `p` over the step at boundary `c` (px).
fn refine(p: &[f64], c: usize, k: usize, sign: f64) -> f64 {
    let n = p.len();
    let g = |j: usize| sign * (p[j] - p[j - 1]);
    let lo = c.saturating_sub(k).max(1);
    let hi = (c + k).min(n - 1);
    let peak = (lo..=hi)
        .max_by(|&a, &b| g(a).total_cmp(&g(b)))
        .unwrap_or(c);
    let floor = 0.2 * g(peak);
    let mut a = peak;
    while a > lo && g(a - 1) > floor {
        a -= 1;
    }
    let mut b = peak;
    while b < hi && g(b + 1) > floor {
        b += 1;
    }
    let (mut w, mut wx) = (0.0, 0.0);
    for j in a..=b {
        w += g(j);
        wx += g(j) * (j as f64 - 0.5);
    }
    if w > 0.0 { wx / w } else { c as f64 - 0.5 }
}

/// Finds the two walls in a column-mean profile (module docs).
pub fn find_walls(profile: &[f64]) -> Result<Walls, WallError> {
    let n = profile.len();
    if n < MIN_PROFILE_PX {
        return Err(WallError::TooNarrow { width: n });
    }
    if let Some(column) = profile.iter().position(|v| !v.is_finite()) {
        return Err(WallError::NotFinite { column });
    }
    let k = (n / 100).max(3);
    let mut prefix = vec![0.0; n + 1];
    for (i, v) in profile.iter().enumerate() {
        prefix[i + 1] = prefix[i] + v;
    }
    let mean = |a: usize, b: usize| (prefix[b] - prefix[a]) / (b - a) as f64;
    // D(c) for c in k..=n−k, stored at index c.
    let mut d = vec![0.0; n + 1];
    for (c, dc) in d.iter_mut().enumerate().take(n - k + 1).skip(k) {
        *dc = mean(c, c + k) - mean(c - k, c);
    }
    let range = k..=n - k;
    let mut ds: Vec<f64> = d[range.clone()].to_vec();
    let mid = median(&mut ds);
    let mut dev: Vec<f64> = ds.iter().map(|v| (v - mid).abs()).collect();
    let sigma = 1.4826 * median(&mut dev);
    let top = profile.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let needed = (NOISE_FACTOR * sigma)
        .max(MIN_CONTRAST * top)
        .max(f64::MIN_POSITIVE);
    // Local maxima of |D| over ±k: strictly above those to the left, at least those to the
    // right (one per plateau).
    let mut cands: Vec<Candidate> = Vec::new();
    for c in range.clone() {
        let a = d[c].abs();
        let lo = c.saturating_sub(k).max(k);
        let hi = (c + k).min(n - k);
        if (lo..c).all(|j| d[j].abs() < a) && (c + 1..=hi).all(|j| d[j].abs() <= a) && a > 0.0 {
            cands.push(Candidate { c, d: d[c] });
        }
    }
    let half = n / 2;
    let pick = |left: bool| -> Result<Wall, WallError> {
        let side = if left { "left" } else { "right" };
        // inside − outside: the layer lies towards the frame's centre.
        let inside = |cd: &Candidate| if left { cd.d } else { -cd.d };
        let mut mine: Vec<Candidate> = cands
            .iter()
            .copied()
            .filter(|cd| (cd.c < half) == left)
            .collect();
        mine.sort_by(|a, b| b.d.abs().total_cmp(&a.d.abs()));
        let at = |cd: &Candidate| refine(profile, cd.c, k, cd.d.signum());
        let Some(first) = mine.first().filter(|cd| cd.d.abs() >= needed) else {
            let (px, step) = mine
                .first()
                .map_or((f64::NAN, 0.0), |cd| (at(cd), inside(cd)));
            return Err(WallError::NoWall {
                side,
                strongest_px: px,
                strongest_step: step,
                needed,
            });
        };
        if let Some(second) = mine
            .get(1)
            .filter(|cd| cd.d.abs() >= needed && cd.d.abs() >= AMBIGUITY * first.d.abs())
        {
            return Err(WallError::Ambiguous {
                side,
                first_px: at(first),
                first_step: inside(first),
                second_px: at(second),
                second_step: inside(second),
            });
        }
        // The level reached must last over an eighth of the frame towards the centre.
        let stretch = (n / 8).max(k);
        let c = first.c;
        let (inner, outer) = if left {
            (&profile[c..(c + stretch).min(n)], mean(c - k, c))
        } else {
            (&profile[c.saturating_sub(stretch)..c], mean(c, c + k))
        };
        let kept = median(&mut inner.to_vec()) - outer;
        if kept / inside(first) < PERSIST {
            return Err(WallError::Transient {
                side,
                column_px: at(first),
                step: inside(first),
                stretch_px: stretch,
                kept,
            });
        }
        Ok(Wall {
            column_px: at(first),
            step: inside(first),
        })
    };
    let left = pick(true)?;
    let right = pick(false)?;
    if left.step.signum() != right.step.signum() {
        return Err(WallError::SameWay {
            left_px: left.column_px,
            left_step: left.step,
            right_px: right.column_px,
            right_step: right.step,
        });
    }
    if right.column_px - left.column_px < n as f64 / 4.0 {
        return Err(WallError::TooClose {
            left_px: left.column_px,
            right_px: right.column_px,
            width: n,
        });
    }
    Ok(Walls {
        left,
        right,
        needed,
        half_window_px: k,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A layer of brightness `inside` between columns [l, r) and `outside` elsewhere, with a
    /// deterministic texture of amplitude `texture`.
    fn profile(n: usize, l: usize, r: usize, inside: f64, outside: f64, texture: f64) -> Vec<f64> {
        (0..n)
            .map(|c| {
                let base = if (l..r).contains(&c) { inside } else { outside };
                // a fixed pseudo-random texture (a sum of incommensurate sines)
                let t = (c as f64 * 1.7).sin() + (c as f64 * 0.37 + 1.0).sin() * 0.5;
                base + texture * t
            })
            .collect()
    }

    #[test]
    fn sharp_walls_land_on_pixel_boundaries() {
        let p = profile(400, 23, 371, 120.0, 15.0, 2.0);
        let w = find_walls(&p).unwrap();
        assert!((w.left.column_px - 22.5).abs() < 0.05, "{w:?}");
        assert!((w.right.column_px - 370.5).abs() < 0.05, "{w:?}");
        assert!(w.left.step > 90.0 && w.right.step > 90.0, "{w:?}");
    }

    #[test]
    fn bright_walls_and_blurred_steps_are_found_too() {
        // Walls brighter than the layer, and a three-pixel linear blur of the steps.
        let sharp = profile(300, 40, 260, 60.0, 200.0, 1.0);
        let p: Vec<f64> = (0..300usize)
            .map(|c| {
                let a = sharp[c.saturating_sub(1)];
                let b = sharp[(c + 1).min(299)];
                (a + sharp[c] + b) / 3.0
            })
            .collect();
        let w = find_walls(&p).unwrap();
        assert!((w.left.column_px - 39.5).abs() < 0.15, "{w:?}");
        assert!((w.right.column_px - 259.5).abs() < 0.15, "{w:?}");
        assert!(w.left.step < 0.0 && w.right.step < 0.0);
    }

    #[test]
    fn a_weaker_kink_between_the_walls_is_not_a_wall() {
        let mut p = profile(400, 20, 380, 120.0, 10.0, 1.5);
        for v in p.iter_mut().take(380).skip(150) {
            *v -= 25.0; // the other f/2 domain, darker
        }
        let w = find_walls(&p).unwrap();
        assert!((w.left.column_px - 19.5).abs() < 0.05, "{w:?}");
        assert!((w.right.column_px - 379.5).abs() < 0.05, "{w:?}");
    }

    #[test]
    fn refusals_name_what_was_seen() {
        // Frames that end inside the walls (kinkseg render's): no step on either side.
        let flat = profile(320, 0, 320, 120.0, 120.0, 2.0);
        assert!(matches!(
            find_walls(&flat),
            Err(WallError::NoWall { side: "left", .. })
        ));
        // One wall only.
        let one = profile(320, 30, 320, 120.0, 10.0, 1.0);
        assert!(matches!(
            find_walls(&one),
            Err(WallError::NoWall { side: "right", .. })
        ));
        // A wall top brighter than both the layer and the dark beyond: two edges on the left.
        let mut top = profile(400, 30, 370, 100.0, 10.0, 1.0);
        for v in top.iter_mut().take(30).skip(12) {
            *v = 200.0;
        }
        let e = find_walls(&top).unwrap_err();
        assert!(
            matches!(e, WallError::Transient { side: "left", .. }),
            "{e}"
        );
        assert!(e.to_string().contains("column 11.5"), "{e}");
        // Two comparable steps on one side: ambiguous.
        let mut two = profile(400, 20, 380, 100.0, 10.0, 1.0);
        for v in two.iter_mut().take(100).skip(20) {
            *v = 55.0;
        }
        let e = find_walls(&two).unwrap_err();
        assert!(
            matches!(e, WallError::Ambiguous { side: "left", .. }),
            "{e}"
        );
        // A gradient: dark, middle, bright.
        let ramp: Vec<f64> = (0..300)
            .map(|c| match c {
                0..40 => 10.0,
                40..260 => 100.0,
                _ => 190.0,
            })
            .collect();
        assert!(matches!(find_walls(&ramp), Err(WallError::SameWay { .. })));
        // Too narrow, not finite.
        assert!(matches!(
            find_walls(&[1.0; 10]),
            Err(WallError::TooNarrow { width: 10 })
        ));
        let mut nan = profile(100, 10, 90, 100.0, 10.0, 0.0);
        nan[7] = f64::NAN;
        assert!(matches!(
            find_walls(&nan),
            Err(WallError::NotFinite { column: 7 })
        ));
        // Two steps close together in the middle: not the container.
        let narrow = profile(400, 170, 230, 100.0, 10.0, 0.5);
        assert!(matches!(
            find_walls(&narrow),
            Err(WallError::TooClose { .. }) | Err(WallError::NoWall { .. })
        ));
    }

    #[test]
    fn column_means_average_down_the_rows() {
        let px = [1.0f32, 2.0, 3.0, 5.0, 6.0, 7.0];
        assert_eq!(column_means(&px, 3), vec![3.0, 4.0, 5.0]);
    }
}
