//! A recording's calibration in SI, and the rules that follow from it, written once: the drive
//! period, and the half window of every slope fit (radial speed, kink speed), ±2T in frames.

use crate::trapping::{DEFAULT_TRAP_DIAMETERS, TrappingParams};

/// What a trapping analysis needs to know about a recording (tracked frames or a
/// simulation's strobes), in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Time between frames (s).
    pub frame_interval_s: f64,
    /// Drive frequency f (Hz).
    pub drive_frequency_hz: f64,
    /// Layer depth (m), for kink speeds in layer depths per 2T.
    pub layer_depth_m: f64,
    /// Large-grain diameter (m).
    pub large_diameter_m: f64,
    /// Length of the kink line in view (m): the field of view's height.
    pub kink_length_m: f64,
    /// Whether y is periodic with period `kink_length_m` (frames of a simulation box).
    pub periodic_y: bool,
}

/// The half window (frames) of the slope fits: ±2T, at least 2 frames.
pub fn half_window(period_s: f64, frame_interval_s: f64) -> usize {
    ((2.0 * period_s / frame_interval_s).round() as usize).max(2)
}

impl Calibration {
    /// The drive period T = 1/f (s).
    pub fn period_s(&self) -> f64 {
        1.0 / self.drive_frequency_hz
    }

    /// The trapping analysis' parameters: the trap distance given, or
    /// [`DEFAULT_TRAP_DIAMETERS`] large diameters; slopes over [`half_window`].
    pub fn trapping_params(&self, trap_distance_m: Option<f64>) -> TrappingParams {
        let period_s = self.period_s();
        TrappingParams {
            frame_interval_s: self.frame_interval_s,
            period_s,
            layer_depth_m: self.layer_depth_m,
            large_diameter_m: self.large_diameter_m,
            trap_distance_m: trap_distance_m
                .unwrap_or(DEFAULT_TRAP_DIAMETERS * self.large_diameter_m),
            half_window: half_window(period_s, self.frame_interval_s),
            period_y_m: self.periodic_y.then_some(self.kink_length_m),
            kink_length_m: self.kink_length_m,
            field_x_m: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_half_window_spans_two_periods() {
        assert_eq!(half_window(0.01, 0.002), 10);
        assert_eq!(half_window(0.01, 0.01), 2);
        assert_eq!(half_window(0.01, 0.05), 2); // at least 2
    }
}
