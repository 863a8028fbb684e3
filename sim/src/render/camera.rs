//! The camera: an orthographic top view looking down −z (docs/physics.md, "Conventions").
//!
//! column = (x − x0) / m_per_px, row = (y − y0) / m_per_px, with (x0, y0) = `origin_m` the
//! centre of pixel (0, 0). Positions in m (SI: the renderer sits at the boundary between the
//! simulation and the image files), image coordinates in px.

use crate::render::RenderError;

/// An orthographic top-view camera.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Image width (px, columns).
    pub width: usize,
    /// Image height (px, rows).
    pub height: usize,
    /// Metres per pixel.
    pub m_per_px: f64,
    /// [x0, y0] (m): the point imaged at the centre of pixel (0, 0).
    pub origin_m: [f64; 2],
}

impl Camera {
    /// A camera of `width` × `height` px at `m_per_px`, with pixel (0, 0) centred on `origin_m`.
    pub fn new(
        width: usize,
        height: usize,
        m_per_px: f64,
        origin_m: [f64; 2],
    ) -> Result<Self, RenderError> {
        if width == 0 || height == 0 || width > 16_384 || height > 16_384 {
            return Err(RenderError::BadCamera(format!(
                "size {width} × {height} px: allowed 1…16384 each"
            )));
        }
        if !(m_per_px.is_finite() && m_per_px > 0.0) {
            return Err(RenderError::BadCamera(format!(
                "m_per_px = {m_per_px}: must be a finite number > 0"
            )));
        }
        if !origin_m.iter().all(|v| v.is_finite()) {
            return Err(RenderError::BadCamera(format!(
                "origin_m = {origin_m:?}: must be finite"
            )));
        }
        Ok(Self {
            width,
            height,
            m_per_px,
            origin_m,
        })
    }

    /// Image coordinates (column, row) in px of the point (x, y) in m.
    pub fn to_px(&self, x_m: f64, y_m: f64) -> (f64, f64) {
        (
            (x_m - self.origin_m[0]) / self.m_per_px,
            (y_m - self.origin_m[1]) / self.m_per_px,
        )
    }

    /// The point (x, y) in m imaged at (column, row) px.
    pub fn to_m(&self, col: f64, row: f64) -> (f64, f64) {
        (
            self.origin_m[0] + col * self.m_per_px,
            self.origin_m[1] + row * self.m_per_px,
        )
    }

    /// The field of view (m): [x_min, x_max] × [y_min, y_max] covered by the pixels' areas.
    pub fn field_m(&self) -> ([f64; 2], [f64; 2]) {
        let (x0, y0) = self.to_m(-0.5, -0.5);
        let (x1, y1) = self.to_m(self.width as f64 - 0.5, self.height as f64 - 0.5);
        ([x0, x1], [y0, y1])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pixel_convention_round_trips() {
        let c = Camera::new(640, 480, 2e-5, [1e-3, -2e-3]).unwrap();
        assert_eq!(c.to_px(1e-3, -2e-3), (0.0, 0.0));
        let (col, row) = c.to_px(1e-3 + 10.5 * 2e-5, -2e-3 + 3.25 * 2e-5);
        assert!((col - 10.5).abs() < 1e-9 && (row - 3.25).abs() < 1e-9);
        let (x, y) = c.to_m(col, row);
        assert!(
            (x - (1e-3 + 10.5 * 2e-5)).abs() < 1e-15 && (y - (-2e-3 + 3.25 * 2e-5)).abs() < 1e-15
        );
        assert!(Camera::new(0, 10, 1e-5, [0.0, 0.0]).is_err());
        assert!(Camera::new(10, 10, -1.0, [0.0, 0.0]).is_err());
    }
}
