//! Video input through the `ffmpeg` command line (when installed): `ffprobe` gives the size,
//! `ffmpeg` streams raw grey (or one RGB channel) frames through a pipe, one frame at a time.
//! A missing `ffmpeg` is a clear error naming the package.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::error::{Result, TrackError};
use crate::frame::Frame;
use crate::frame_input::{ChildPipe, read_full};

/// A running `ffmpeg` decode.
pub struct VideoStream {
    path: PathBuf,
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    deep: bool,
    channel: Option<usize>,
    pipe: Option<ChildPipe>,
}

impl std::fmt::Debug for VideoStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "VideoStream({}, {}×{})",
            self.path.display(),
            self.width,
            self.height
        )
    }
}

/// Whether a program runs (`PROG -version`).
pub fn have_program(prog: &str) -> bool {
    Command::new(prog)
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Starts decoding `path` with ffmpeg.
pub fn open_video(path: &Path, channel: Option<usize>) -> Result<VideoStream> {
    if !have_program("ffmpeg") || !have_program("ffprobe") {
        return Err(TrackError::FfmpegMissing {
            path: path.to_path_buf(),
        });
    }
    let failed = |reason: String| TrackError::Ffmpeg {
        path: path.to_path_buf(),
        reason,
    };
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-show_entries",
            "stream=width,height,pix_fmt",
            "-of",
            "csv=p=0",
        ])
        .arg(path)
        .output()
        .map_err(|e| failed(e.to_string()))?;
    if !out.status.success() {
        return Err(failed(
            String::from_utf8_lossy(&out.stderr).trim().to_string(),
        ));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let fields: Vec<&str> = text.trim().split(',').collect();
    if fields.len() < 3 {
        return Err(failed(format!(
            "no video stream found (ffprobe said {text:?})"
        )));
    }
    let width: usize = fields[0]
        .parse()
        .map_err(|_| failed(format!("width {:?}", fields[0])))?;
    let height: usize = fields[1]
        .parse()
        .map_err(|_| failed(format!("height {:?}", fields[1])))?;
    let pix = fields[2];
    let deep = ["10", "12", "14", "16"].iter().any(|d| pix.contains(d));
    if let Some(c) = channel
        && c > 2
    {
        return Err(TrackError::InvalidParameter {
            name: "--channel",
            value: c.to_string(),
            reason: "a video has channels 0, 1, 2".into(),
        });
    }
    let fmt = match (channel.is_some(), deep) {
        (false, false) => "gray",
        (false, true) => "gray16le",
        (true, false) => "rgb24",
        (true, true) => "rgb48le",
    };
    let mut child = Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-i"])
        .arg(path)
        .args(["-map", "0:v:0", "-f", "rawvideo", "-pix_fmt", fmt, "-"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .map_err(|e| failed(e.to_string()))?;
    let stdout = child
        .stdout
        .take()
        .ok_or_else(|| failed("no pipe".into()))?;
    Ok(VideoStream {
        path: path.to_path_buf(),
        width,
        height,
        deep,
        channel,
        pipe: Some(ChildPipe { child, stdout }),
    })
}

impl VideoStream {
    /// The next frame (numbered `number`), `None` at the end of the video.
    pub fn read_frame(&mut self, number: usize) -> Option<Result<Frame>> {
        let pipe = self.pipe.as_mut()?;
        let channels = if self.channel.is_some() { 3 } else { 1 };
        let bytes = if self.deep { 2 } else { 1 };
        let mut buf = vec![0u8; self.width * self.height * channels * bytes];
        let got = match read_full(&mut pipe.stdout, &mut buf) {
            Ok(g) => g,
            Err(e) => {
                return Some(Err(TrackError::Io {
                    path: self.path.clone(),
                    error: e,
                }));
            }
        };
        if got == 0 {
            self.pipe = None;
            return None;
        }
        if got < buf.len() {
            self.pipe = None;
            return Some(Err(TrackError::BadFrame {
                frame: number,
                origin: format!("{} frame {number}", self.path.display()),
                reason: format!("truncated: {got} of {} bytes", buf.len()),
            }));
        }
        let c = self.channel.unwrap_or(0);
        let pixels: Vec<f32> = if bytes == 1 {
            buf.iter()
                .skip(c)
                .step_by(channels)
                .map(|&v| v as f32)
                .collect()
        } else {
            buf.chunks_exact(2)
                .skip(c)
                .step_by(channels)
                .map(|b| u16::from_le_bytes([b[0], b[1]]) as f32)
                .collect()
        };
        let max = if self.deep { 65535.0 } else { 255.0 };
        let _ = pipe.stdout.by_ref();
        Some(Ok(Frame::new(number, self.width, self.height, max, pixels)))
    }
}
