//! The calibration of a lab's frames, as pure functions (`kinkseg calibrate`,
//! docs/calibration.md): what `camera.toml` records, measured from what a lab has.
//!
//! | module | job |
//! |---|---|
//! | [`walls`] | the container's two sidewalls in a column-mean brightness profile (px) |
//! | [`timing`] | the frame interval from per-frame time stamps, with jitter and dropped frames (s) |
//! | [`sync`] | the f/2 sync square wave and the camera's trigger pulses of a recording: the subharmonic's phase at each exposure, and from it the strobe's phase and parity |
//!
//! Units: pixels with the origin at the centre of pixel (0, 0) (x = column); seconds; radians.

pub mod sync;
pub mod timing;
pub mod walls;

/// The metres per pixel of a known distance `distance_m` (m) between two points `a`, `b` (px).
/// `None` when the points coincide or a value is not finite.
pub fn scale_from_points(a: [f64; 2], b: [f64; 2], distance_m: f64) -> Option<f64> {
    let d_px = (b[0] - a[0]).hypot(b[1] - a[1]);
    let m = distance_m / d_px;
    (d_px > 0.0 && m.is_finite() && m > 0.0).then_some(m)
}

/// The metres per pixel and the origin x0 (m) from the inner faces of the two sidewalls at
/// columns `left_px` < `right_px` (px, on the pixel-centre convention: a wall on the boundary
/// between columns 9 and 10 is at 9.5) and the inner width `width_m` (m) between them. The
/// left wall is x = 0 (the simulation's axes: sidewalls at x = 0 and x = Lx), so the centre of
/// pixel column 0 is at x0 = −left_px · m_per_px.
pub fn scale_from_walls(left_px: f64, right_px: f64, width_m: f64) -> Option<(f64, f64)> {
    let m = width_m / (right_px - left_px);
    (right_px > left_px && m.is_finite() && m > 0.0).then_some((m, -left_px * m))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scale_from_two_points_and_from_two_walls() {
        let m = scale_from_points([10.0, 20.0], [410.0, 20.0], 0.04).unwrap();
        assert!((m - 1e-4).abs() < 1e-18);
        let m = scale_from_points([0.0, 0.0], [3.0, 4.0], 5e-3).unwrap();
        assert!((m - 1e-3).abs() < 1e-18);
        assert_eq!(scale_from_points([1.0, 2.0], [1.0, 2.0], 1.0), None);
        assert_eq!(scale_from_points([1.0, 2.0], [3.0, 2.0], -1.0), None);
        // kinkseg render frames the box: walls on the outer pixel boundaries.
        let (m, x0) = scale_from_walls(-0.5, 319.5, 0.0264).unwrap();
        assert!((m - 8.25e-5).abs() < 1e-15);
        assert!((x0 - 0.5 * 8.25e-5).abs() < 1e-15);
        assert_eq!(scale_from_walls(5.0, 5.0, 1.0), None);
        assert_eq!(scale_from_walls(6.0, 5.0, 1.0), None);
    }
}
