//! The tracker's one error type. Every variant carries the values that make it actionable: the
//! frame number and file, the sizes that disagree, the parameter and its value.

use std::path::PathBuf;

/// Everything that can go wrong in `kinkseg-tracking`.
#[derive(Debug, thiserror::Error)]
pub enum TrackError {
    /// The input path, folder or glob yields no frame.
    #[error(
        "no frames found at {input}: expected a folder of PNG/TIFF files, a glob, a multi-page TIFF, a .cine file or a video"
    )]
    NoFrames {
        /// The input as given.
        input: String,
    },
    /// A file could not be opened or read.
    #[error("cannot read {path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error (in the message, not repeated as a cause).
        error: std::io::Error,
    },
    /// One frame is unreadable, truncated or has an unsupported pixel type.
    #[error("frame {frame} ({origin}): {reason}")]
    BadFrame {
        /// Frame number (0-based, in input order).
        frame: usize,
        /// Where it came from (file name, page, offset).
        origin: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A frame's size differs from the first frame's.
    #[error(
        "frame {frame} ({origin}) is {width}×{height} px but the first frame is {first_width}×{first_height} px"
    )]
    SizeMismatch {
        /// Frame number.
        frame: usize,
        /// Where it came from.
        origin: String,
        /// Its width, px.
        width: usize,
        /// Its height, px.
        height: usize,
        /// The first frame's width, px.
        first_width: usize,
        /// The first frame's height, px.
        first_height: usize,
    },
    /// A video needs the `ffmpeg` command line, which is not on `PATH`.
    #[error(
        "{path}: reading video needs the `ffmpeg` command line (package `ffmpeg`: `apt-get install ffmpeg`, `brew install ffmpeg`), which is not installed; or convert the video to PNG/TIFF frames"
    )]
    FfmpegMissing {
        /// The video file.
        path: PathBuf,
    },
    /// `ffmpeg`/`ffprobe` ran but failed.
    #[error("{path}: ffmpeg failed: {reason}")]
    Ffmpeg {
        /// The video file.
        path: PathBuf,
        /// ffmpeg's message.
        reason: String,
    },
    /// A `.cine` file that this reader cannot use.
    #[error("{path}: not a usable Phantom .cine file: {reason}")]
    Cine {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A parameter out of its range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name as on the command line.
        name: &'static str,
        /// Its value, as text.
        value: String,
        /// The allowed range.
        reason: String,
    },
}

/// Shorthand for results in this crate.
pub type Result<T> = std::result::Result<T, TrackError>;
