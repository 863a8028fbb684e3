//! One grey frame in memory, and the `A:B[:STEP]` frame selection.
//!
//! Pixels are kept as raw counts (8-, 12- or 16-bit values stored exactly in `f32`), row-major,
//! x = column, y = row pointing down, origin at the centre of pixel (0, 0) (docs/physics.md, "Conventions").
//! Frame numbers are positions in the sorted input (0, 1, …), never parsed from file names.

use crate::error::{Result, TrackError};

/// A grey frame: raw counts, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Frame number: position in the input (0-based), kept under `--frames` selection.
    pub number: usize,
    /// Width, px (columns).
    pub width: usize,
    /// Height, px (rows).
    pub height: usize,
    /// Full scale of the container: 255 for 8-bit, 65535 for 16-bit, 2^bits − 1 for a `.cine`
    /// that reports fewer real bits. Used by `invert`.
    pub max_value: f32,
    /// Raw counts, `pixels[y * width + x]`.
    pub pixels: Vec<f32>,
    /// Time stamp, s (from a `.cine` file's tagged block 1002, else `None`).
    pub time_s: Option<f64>,
    /// Exposure, s (from a `.cine` file's tagged block 1003, else `None`).
    pub exposure_s: Option<f64>,
}

impl Frame {
    /// A frame from raw counts; `pixels.len()` must be `width * height`.
    pub fn new(
        number: usize,
        width: usize,
        height: usize,
        max_value: f32,
        pixels: Vec<f32>,
    ) -> Self {
        assert_eq!(pixels.len(), width * height, "frame {number}: pixel count");
        Frame {
            number,
            width,
            height,
            max_value,
            pixels,
            time_s: None,
            exposure_s: None,
        }
    }

    /// The count at column `x`, row `y`.
    #[inline]
    pub fn at(&self, x: usize, y: usize) -> f32 {
        self.pixels[y * self.width + x]
    }
}

/// Which frames to use: Python-slice semantics `start:end:step` on frame numbers
/// (end exclusive, `None` = to the end). Selected frames keep their original numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct FrameSelection {
    /// First frame number.
    pub start: usize,
    /// One past the last frame number, or `None` for all.
    pub end: Option<usize>,
    /// Take every `step`-th frame (≥ 1).
    pub step: usize,
}

impl Default for FrameSelection {
    fn default() -> Self {
        FrameSelection {
            start: 0,
            end: None,
            step: 1,
        }
    }
}

impl FrameSelection {
    /// Parses `A:B[:STEP]`, where A or B may be empty (`:100`, `10:`, `::2`), or a single `A`
    /// meaning just frame A.
    pub fn parse(spec: &str) -> Result<Self> {
        let bad = |reason: &str| TrackError::InvalidParameter {
            name: "--frames",
            value: spec.to_string(),
            reason: format!("{reason}; expected A:B[:STEP] (B exclusive, A or B may be empty)"),
        };
        let parts: Vec<&str> = spec.split(':').collect();
        let num = |s: &str| -> Result<Option<usize>> {
            let s = s.trim();
            if s.is_empty() {
                Ok(None)
            } else {
                s.parse::<usize>()
                    .map(Some)
                    .map_err(|_| bad("not a non-negative integer"))
            }
        };
        let sel = match parts.len() {
            1 => {
                let a = num(parts[0])?.ok_or_else(|| bad("empty"))?;
                FrameSelection {
                    start: a,
                    end: Some(a + 1),
                    step: 1,
                }
            }
            2 | 3 => FrameSelection {
                start: num(parts[0])?.unwrap_or(0),
                end: num(parts[1])?,
                step: if parts.len() == 3 {
                    num(parts[2])?.unwrap_or(1)
                } else {
                    1
                },
            },
            _ => return Err(bad("too many ':'")),
        };
        if sel.step == 0 {
            return Err(bad("STEP must be at least 1"));
        }
        if let Some(end) = sel.end
            && end <= sel.start
        {
            return Err(bad("B must be larger than A"));
        }
        Ok(sel)
    }

    /// Whether frame `number` is selected.
    pub fn contains(&self, number: usize) -> bool {
        number >= self.start
            && self.end.is_none_or(|e| number < e)
            && (number - self.start) % self.step == 0
    }

    /// The selected numbers among `0..count`.
    pub fn numbers(&self, count: usize) -> Vec<usize> {
        let end = self.end.map_or(count, |e| e.min(count));
        (self.start..end).step_by(self.step).collect()
    }

    /// Whether nothing at or beyond `number` can be selected.
    pub fn past_end(&self, number: usize) -> bool {
        self.end.is_some_and(|e| number >= e)
    }
}
