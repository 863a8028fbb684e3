//! Locate on a frame that is one period of a box periodic in y (a simulation's render, one
//! period high): the frame is padded above with its own bottom rows and below with its top
//! rows, located whole, and only the features whose centre lies in the frame are kept.
//!
//! Why: in a narrow periodic box (the paper's is 13 σ across, three large diameters) a large
//! share of the grains crosses the top or bottom edge at any time. Located on the bare frame,
//! each such grain is two partial disks (or none, inside trackpy's edge margin); with the wrap it
//! is one whole disk, found at its true centre, and the linker (which already takes y modulo the
//! period) keeps its id across the edge.
//!
//! The wrap applies only when the period equals the frame's height (within half a pixel); any
//! other period locates the bare frame.

use crate::frame::Frame;
use crate::locate::{Features, LocateParams, locate};

/// Whether frames of height `height` px tile with period `period_y` px.
pub fn tiles(height: usize, period_y: Option<f64>) -> bool {
    period_y.is_some_and(|p| (p - height as f64).abs() < 0.5)
}

/// Rows added above and below: a diameter and a half plus half the bandpass's background box
/// (so that a grain's whole neighbourhood, background included, is the periodic one), even (the
/// 2 × 2 binned detection keeps its alignment with the frame's own rows). It may exceed the
/// frame's height: the frame then repeats.
pub fn pad_rows(p: &LocateParams) -> usize {
    let reach = 1.5 * p.diameter + 0.5 * p.smoothing_size as f64 + 2.0;
    (reach.ceil() as usize).next_multiple_of(2)
}

/// `frame` with `pad` rows above and below, row r of the result being row (r − pad) mod height.
pub fn wrapped(frame: &Frame, pad: usize) -> Frame {
    let (w, h) = (frame.width, frame.height);
    let mut pixels = Vec::with_capacity(w * (h + 2 * pad));
    for r in 0..h + 2 * pad {
        let src = (r + h * pad.div_ceil(h) - pad) % h;
        pixels.extend_from_slice(&frame.pixels[src * w..(src + 1) * w]);
    }
    let mut out = Frame::new(frame.number, w, h + 2 * pad, frame.max_value, pixels);
    out.time_s = frame.time_s;
    out.exposure_s = frame.exposure_s;
    out
}

/// Locates `frame`, wrapped in y when it tiles with `period_y` ([`tiles`]), else bare.
pub fn locate_tiled(frame: &Frame, p: &LocateParams, period_y: Option<f64>) -> Features {
    if !tiles(frame.height, period_y) {
        return locate(frame, p);
    }
    let pad = pad_rows(p);
    let all = locate(&wrapped(frame, pad), p);
    let (lo, hi) = (-0.5, frame.height as f64 - 0.5);
    let mut f = all.select(|i| (lo..hi).contains(&(all.y[i] - pad as f64)));
    f.y.iter_mut().for_each(|y| *y -= pad as f64);
    f
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A dark disk of radius `r` centred at (`cx`, `cy`) drawn periodically in y on a grey
    /// field of `w` × `h`.
    fn periodic_disk(w: usize, h: usize, cx: f64, cy: f64, r: f64) -> Frame {
        let mut px = vec![200.0f32; w * h];
        for y in 0..h {
            for x in 0..w {
                for image in [-1.0, 0.0, 1.0] {
                    let dy = y as f64 - cy - image * h as f64;
                    let d = ((x as f64 - cx).powi(2) + dy * dy).sqrt();
                    let cover = (r - d + 0.5).clamp(0.0, 1.0) as f32;
                    px[y * w + x] -= 150.0 * cover;
                }
            }
        }
        Frame::new(0, w, h, 255.0, px)
    }

    /// A grain across the top edge: found once and whole when wrapped, where it is.
    #[test]
    fn a_grain_across_the_edge_is_found_whole() {
        let (w, h) = (80, 40);
        let frame = periodic_disk(w, h, 40.3, 1.7, 8.0);
        let mut p = LocateParams::granular(17.0, 500.0, true, crate::locate::RefineMethod::Fit);
        p.validate().unwrap();
        p.minmass = 500.0;
        let f = locate_tiled(&frame, &p, Some(h as f64));
        assert_eq!(f.len(), 1, "{f:?}");
        // The same frame rolled by half its height puts the grain inside: located bare, it is
        // the wrapped result moved by h/2.
        let mut rolled = frame.clone();
        rolled.pixels = [&frame.pixels[h / 2 * w..], &frame.pixels[..h / 2 * w]].concat();
        let inside = locate(&rolled, &p);
        assert_eq!(inside.len(), 1, "{inside:?}");
        assert!(
            (f.x[0] - inside.x[0]).abs() < 0.02
                && (f.y[0] - (inside.y[0] - (h / 2) as f64)).abs() < 0.02,
            "{f:?} against {inside:?}"
        );
        assert!(
            (f.x[0] - 40.3).abs() < 0.2 && (f.y[0] - 1.7).abs() < 0.2,
            "{f:?}"
        );
        // Bare, the grain is a partial disk at the edge (less of its mass is seen).
        let bare = locate_tiled(&frame, &p, None);
        assert!(
            bare.len() == 1 && bare.raw_mass[0] < 0.8 * f.raw_mass[0],
            "{bare:?}"
        );
        // A period other than the height: the bare frame.
        assert_eq!(locate_tiled(&frame, &p, Some(50.0)), bare);
    }

    #[test]
    fn wrapping_puts_the_bottom_above_and_the_top_below() {
        let px: Vec<f32> = (0..12).map(|v| v as f32).collect();
        let f = Frame::new(0, 2, 6, 255.0, px);
        let w = wrapped(&f, 2);
        assert_eq!(w.height, 10);
        assert_eq!(&w.pixels[..4], &[8.0, 9.0, 10.0, 11.0]);
        assert_eq!(&w.pixels[4..16], &f.pixels[..]);
        assert_eq!(&w.pixels[16..], &[0.0, 1.0, 2.0, 3.0]);
        // A pad over the height repeats the frame.
        let w = wrapped(&f, 7);
        assert_eq!(w.height, 20);
        assert_eq!(&w.pixels[..2], &[10.0, 11.0]);
        assert_eq!(&w.pixels[14..26], &f.pixels[..]);
        assert_eq!(&w.pixels[38..], &[0.0, 1.0]);
    }
}
