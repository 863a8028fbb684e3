//! Frame input: a folder of PNG/TIFF files, a glob, a multi-page TIFF, a Phantom `.cine`, or a
//! video through the `ffmpeg` command line, all read as a stream of grey [`Frame`]s.
//!
//! Files in a folder or glob are sorted by name (natural order: digit runs compare as numbers,
//! which equals plain order for zero-padded names) and numbered 0, 1, … in that order.
//! Random-access inputs (files, `.cine`) decode a batch in parallel; multi-page TIFF and video
//! decode sequentially. Only one batch is held at a time, so memory stays bounded for an input
//! of any length. Sizes are checked against the first frame read.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout};

use rayon::prelude::*;

use crate::error::{Result, TrackError};
use crate::frame::{Frame, FrameSelection};
use crate::frame_cine::{CineInfo, read_cine_frame, read_cine_info};
use crate::frame_video::{VideoStream, open_video};

/// How to read the input.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct InputOptions {
    /// For colour frames: which channel to use (0-based; 1 = green). Grey frames accept 0.
    pub channel: Option<usize>,
    /// Which frames to read.
    pub selection: FrameSelection,
    /// Largest frame, in pixels (None: [`DEFAULT_MAX_PIXELS`]); a larger PNG or TIFF page is
    /// refused before its pixels are decoded.
    pub max_pixels: Option<usize>,
}

/// The default pixel limit of one frame: 10⁸ px (a 10,000 × 10,000 frame, 400 MB as the f32
/// the tracker works in). A 20,000² PNG took 7.8 GB and 41 s before the limit.
pub const DEFAULT_MAX_PIXELS: usize = 100_000_000;

impl InputOptions {
    fn pixel_limit(&self) -> usize {
        self.max_pixels.unwrap_or(DEFAULT_MAX_PIXELS)
    }
}

/// Refuses a `w` × `h` frame over `limit` pixels.
fn check_pixels(w: u64, h: u64, limit: usize, number: usize, origin: &str) -> Result<()> {
    let n = w.saturating_mul(h);
    if n > limit as u64 {
        return Err(bad(
            number,
            origin,
            &format!(
                "{w} × {h} = {n} px, more than the limit of {limit} px a frame (raise it with --max-frame-pixels if the memory is there: about 4 B a pixel)"
            ),
        ));
    }
    Ok(())
}

/// One frame as read: its number and the frame or the reason it could not be read.
#[derive(Debug)]
pub struct FrameRead {
    /// Frame number (position in the whole input).
    pub number: usize,
    /// The frame, or why not.
    pub result: Result<Frame>,
}

/// What kind of input was opened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InputKind {
    /// PNG/TIFF files (a folder, a glob, or one file).
    Files,
    /// One multi-page TIFF.
    MultiPageTiff,
    /// A Phantom `.cine` file.
    Cine,
    /// A video decoded by `ffmpeg`.
    Video,
}

enum Inner {
    Files(Vec<PathBuf>),
    Tiff {
        path: PathBuf,
        decoder: Option<Box<tiff::decoder::Decoder<BufReader<File>>>>,
        next_page: usize,
        pages: usize,
    },
    Cine {
        path: PathBuf,
        info: Box<CineInfo>,
    },
    Video {
        stream: Box<VideoStream>,
        next: usize,
    },
}

/// A stream of frames from one input.
pub struct FrameReader {
    input: String,
    inner: Inner,
    options: InputOptions,
    /// Selected frame numbers still to read, for inputs whose length is known.
    pending: std::collections::VecDeque<usize>,
    total: Option<usize>,
    first_size: Option<(usize, usize)>,
}

impl std::fmt::Debug for FrameReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameReader")
            .field("input", &self.input)
            .field("total", &self.total)
            .finish()
    }
}

const IMAGE_EXTENSIONS: [&str; 3] = ["png", "tif", "tiff"];

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Natural order of file names: digit runs compare by value.
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return std::cmp::Ordering::Equal,
            (None, _) => return std::cmp::Ordering::Less,
            (_, None) => return std::cmp::Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let na = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let nb = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let ta = trim_zeros(&a[..na]);
                let tb = trim_zeros(&b[..nb]);
                let ord = ta.len().cmp(&tb.len()).then(ta.cmp(tb)).then(na.cmp(&nb));
                if ord != std::cmp::Ordering::Equal {
                    return ord;
                }
                a = &a[na..];
                b = &b[nb..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

fn trim_zeros(s: &[u8]) -> &[u8] {
    let n = s.iter().take_while(|&&c| c == b'0').count();
    &s[n..]
}

/// Shell-style match of one file name against a pattern with `*` and `?`.
pub fn glob_match(pattern: &str, name: &str) -> bool {
    let (p, n): (Vec<char>, Vec<char>) = (pattern.chars().collect(), name.chars().collect());
    let (mut pi, mut ni, mut star, mut mark) = (0, 0, None, 0);
    while ni < n.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == n[ni]) {
            pi += 1;
            ni += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some(pi);
            mark = ni;
            pi += 1;
        } else if let Some(s) = star {
            pi = s + 1;
            mark += 1;
            ni = mark;
        } else {
            return false;
        }
    }
    while pi < p.len() && p[pi] == '*' {
        pi += 1;
    }
    pi == p.len()
}

fn list_dir(dir: &Path, keep: impl Fn(&str) -> bool) -> Result<Vec<PathBuf>> {
    let rd = std::fs::read_dir(dir).map_err(|error| TrackError::Io {
        path: dir.to_path_buf(),
        error,
    })?;
    let mut files: Vec<PathBuf> = rd
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .filter(|p| p.file_name().is_some_and(|n| keep(&n.to_string_lossy())))
        .collect();
    files.sort_by(|a, b| {
        natural_cmp(
            &a.file_name().unwrap().to_string_lossy(),
            &b.file_name().unwrap().to_string_lossy(),
        )
    });
    Ok(files)
}

impl FrameReader {
    /// Opens `input`: a folder, a glob (`*`, `?` in the file-name part), a PNG/TIFF file
    /// (a TIFF may have many pages), a `.cine` file, or any other file as a video via `ffmpeg`.
    pub fn open(input: &str, options: &InputOptions) -> Result<FrameReader> {
        let path = Path::new(input);
        let no_frames = || TrackError::NoFrames {
            input: input.to_string(),
        };
        let inner = if path.is_dir() {
            let files = list_dir(path, |n| {
                IMAGE_EXTENSIONS.contains(&extension(Path::new(n)).as_str())
            })?;
            if files.is_empty() {
                return Err(no_frames());
            }
            Inner::Files(files)
        } else if input.contains('*') || input.contains('?') {
            let dir = path
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            let pattern = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let files = list_dir(dir, |n| glob_match(&pattern, n))?;
            if files.is_empty() {
                return Err(no_frames());
            }
            Inner::Files(files)
        } else if path.is_file() {
            match extension(path).as_str() {
                "png" => Inner::Files(vec![path.to_path_buf()]),
                "tif" | "tiff" => {
                    let pages = count_tiff_pages(path)?;
                    let decoder = open_tiff(path)?;
                    Inner::Tiff {
                        path: path.to_path_buf(),
                        decoder: Some(Box::new(decoder)),
                        next_page: 0,
                        pages,
                    }
                }
                "cine" => {
                    let info = read_cine_info(path)?;
                    let origin = path.display().to_string();
                    check_pixels(
                        info.width as u64,
                        info.height as u64,
                        options.pixel_limit(),
                        0,
                        &origin,
                    )?;
                    Inner::Cine {
                        path: path.to_path_buf(),
                        info: Box::new(info),
                    }
                }
                _ => {
                    let stream = open_video(path, options.channel)?;
                    let origin = path.display().to_string();
                    check_pixels(
                        stream.width as u64,
                        stream.height as u64,
                        options.pixel_limit(),
                        0,
                        &origin,
                    )?;
                    Inner::Video {
                        stream: Box::new(stream),
                        next: 0,
                    }
                }
            }
        } else {
            return Err(TrackError::Io {
                path: path.to_path_buf(),
                error: std::io::Error::new(
                    std::io::ErrorKind::NotFound,
                    "no such file, folder or glob match",
                ),
            });
        };
        let count = match &inner {
            Inner::Files(f) => Some(f.len()),
            Inner::Tiff { pages, .. } => Some(*pages),
            Inner::Cine { info, .. } => Some(info.offsets.len()),
            Inner::Video { .. } => None,
        };
        let pending = count
            .map(|c| options.selection.numbers(c))
            .unwrap_or_default()
            .into();
        let total = count.map(|c| options.selection.numbers(c).len());
        Ok(FrameReader {
            input: input.to_string(),
            inner,
            options: options.clone(),
            pending,
            total,
            first_size: None,
        })
    }

    /// The kind of input.
    pub fn kind(&self) -> InputKind {
        match self.inner {
            Inner::Files(_) => InputKind::Files,
            Inner::Tiff { .. } => InputKind::MultiPageTiff,
            Inner::Cine { .. } => InputKind::Cine,
            Inner::Video { .. } => InputKind::Video,
        }
    }

    /// The `.cine` header, when the input is one.
    pub fn cine_info(&self) -> Option<&CineInfo> {
        match &self.inner {
            Inner::Cine { info, .. } => Some(info),
            _ => None,
        }
    }

    /// The folder the frames are in (where a `camera.toml` would be).
    pub fn folder(&self) -> PathBuf {
        let p = Path::new(&self.input);
        if p.is_dir() {
            p.to_path_buf()
        } else {
            p.parent().map(Path::to_path_buf).unwrap_or_default()
        }
    }

    /// How many selected frames the input holds, when known before reading (not for video).
    pub fn total(&self) -> Option<usize> {
        self.total
    }

    /// A one-line description for logs.
    pub fn describe(&self) -> String {
        match &self.inner {
            Inner::Files(f) => format!("{} PNG/TIFF file(s) from {}", f.len(), self.input),
            Inner::Tiff { pages, .. } => format!("multi-page TIFF {} ({pages} pages)", self.input),
            Inner::Cine { info, .. } => format!(
                "Phantom cine {} ({} frames, {}×{}, {}-bit container, {} real bits)",
                self.input,
                info.offsets.len(),
                info.width,
                info.height,
                info.bit_count,
                info.real_bpp
            ),
            Inner::Video { stream, .. } => format!(
                "video {} via ffmpeg ({}×{})",
                self.input, stream.width, stream.height
            ),
        }
    }

    /// Reads up to `max` selected frames; an empty vector at the end of the input. A frame that
    /// fails comes back as an `Err` in its slot; the caller decides whether that ends the run.
    pub fn next_batch(&mut self, max: usize) -> Vec<FrameRead> {
        let max = max.max(1);
        let mut out: Vec<FrameRead> = match &mut self.inner {
            Inner::Files(files) => {
                let numbers: Vec<usize> =
                    (0..max).map_while(|_| self.pending.pop_front()).collect();
                let (channel, limit) = (self.options.channel, self.options.pixel_limit());
                let files = &*files;
                numbers
                    .into_par_iter()
                    .map(|n| FrameRead {
                        number: n,
                        result: read_image_file(&files[n], n, channel, limit),
                    })
                    .collect()
            }
            Inner::Cine { path, info } => {
                let numbers: Vec<usize> =
                    (0..max).map_while(|_| self.pending.pop_front()).collect();
                let (path, info) = (&*path, &**info);
                numbers
                    .into_par_iter()
                    .map(|n| FrameRead {
                        number: n,
                        result: read_cine_frame(path, info, n),
                    })
                    .collect()
            }
            Inner::Tiff {
                path,
                decoder,
                next_page,
                pages,
            } => {
                let mut out = Vec::new();
                while out.len() < max {
                    let Some(&want) = self.pending.front() else {
                        break;
                    };
                    let Some(dec) = decoder.as_mut() else { break };
                    // Pages are read in order; unselected ones are skipped without decoding.
                    if *next_page < want {
                        if dec.next_image().is_err() {
                            let e = bad(
                                want,
                                &format!("{} page {want}", path.display()),
                                "page directory unreadable",
                            );
                            self.pending.pop_front();
                            out.push(FrameRead {
                                number: want,
                                result: Err(e),
                            });
                            *decoder = None;
                            continue;
                        }
                        *next_page += 1;
                        continue;
                    }
                    self.pending.pop_front();
                    let origin = format!("{} page {want}", path.display());
                    let result = decode_tiff_page(
                        dec,
                        want,
                        &origin,
                        self.options.channel,
                        self.options.pixel_limit(),
                    );
                    let failed = result.is_err();
                    out.push(FrameRead {
                        number: want,
                        result,
                    });
                    if want + 1 < *pages {
                        if dec.next_image().is_err() && !failed {
                            *decoder = None;
                        }
                        *next_page += 1;
                    }
                }
                // A broken page chain: every remaining selected page is reported, never dropped.
                if decoder.is_none() {
                    while out.len() < max {
                        let Some(n) = self.pending.pop_front() else {
                            break;
                        };
                        out.push(FrameRead {
                            number: n,
                            result: Err(bad(
                                n,
                                &format!("{} page {n}", path.display()),
                                "page directory unreadable (the file is truncated or broken at or before this page)",
                            )),
                        });
                    }
                }
                out
            }
            Inner::Video { stream, next } => {
                let mut out = Vec::new();
                while out.len() < max {
                    let n = *next;
                    if self.options.selection.past_end(n) {
                        break;
                    }
                    match stream.read_frame(n) {
                        None => break,
                        Some(r) => {
                            *next += 1;
                            if self.options.selection.contains(n) {
                                let failed = r.is_err();
                                out.push(FrameRead {
                                    number: n,
                                    result: r,
                                });
                                if failed {
                                    break;
                                }
                            }
                        }
                    }
                }
                out
            }
        };
        for fr in &mut out {
            if let Ok(f) = &fr.result {
                match self.first_size {
                    None => self.first_size = Some((f.width, f.height)),
                    Some((w, h)) if (w, h) != (f.width, f.height) => {
                        fr.result = Err(TrackError::SizeMismatch {
                            frame: fr.number,
                            origin: self.origin(fr.number),
                            width: f.width,
                            height: f.height,
                            first_width: w,
                            first_height: h,
                        })
                    }
                    _ => {}
                }
            }
        }
        out
    }

    /// Where frame `n` comes from, for messages.
    pub fn origin(&self, n: usize) -> String {
        match &self.inner {
            Inner::Files(f) => f
                .get(n)
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            Inner::Tiff { path, .. } => format!("{} page {n}", path.display()),
            Inner::Cine { path, .. } => format!("{} image {n}", path.display()),
            Inner::Video { .. } => format!("{} frame {n}", self.input),
        }
    }
}

fn bad(frame: usize, origin: &str, reason: &str) -> TrackError {
    TrackError::BadFrame {
        frame,
        origin: origin.to_string(),
        reason: reason.to_string(),
    }
}

/// Picks the grey values out of interleaved samples: `channels` per pixel, keep `channel`.
fn pick_channel<T: Copy + Into<f32>>(
    data: &[T],
    channels: usize,
    channel: Option<usize>,
    frame: usize,
    origin: &str,
) -> Result<Vec<f32>> {
    let c = match (channels, channel) {
        (1, None | Some(0)) => 0,
        (2, None | Some(0)) => 0, // grey + alpha: the grey
        (_, Some(c)) if c < channels => c,
        (1 | 2, Some(c)) => {
            return Err(bad(
                frame,
                origin,
                &format!("grey frame has no channel {c}; use --channel 0 or leave it out"),
            ));
        }
        (n, Some(c)) => {
            return Err(bad(
                frame,
                origin,
                &format!("--channel {c} out of range: the frame has {n} channels"),
            ));
        }
        (n, None) => {
            return Err(bad(
                frame,
                origin,
                &format!(
                    "colour frame with {n} channels: choose one with --channel N (0-based; 1 = green)"
                ),
            ));
        }
    };
    Ok(data
        .iter()
        .skip(c)
        .step_by(channels)
        .map(|&v| v.into())
        .collect())
}

fn read_image_file(
    path: &Path,
    number: usize,
    channel: Option<usize>,
    limit: usize,
) -> Result<Frame> {
    let origin = path.display().to_string();
    if matches!(extension(path).as_str(), "tif" | "tiff") {
        let mut dec = open_tiff(path).map_err(|e| bad(number, &origin, &e.to_string()))?;
        return decode_tiff_page(&mut dec, number, &origin, channel, limit);
    }
    // The size from the header first: nothing is decoded past the limit.
    let (w, h) = image::ImageReader::open(path)
        .map_err(|e| bad(number, &origin, &e.to_string()))?
        .with_guessed_format()
        .map_err(|e| bad(number, &origin, &e.to_string()))?
        .into_dimensions()
        .map_err(|e| bad(number, &origin, &e.to_string()))?;
    check_pixels(u64::from(w), u64::from(h), limit, number, &origin)?;
    let img = image::ImageReader::open(path)
        .map_err(|e| bad(number, &origin, &e.to_string()))?
        .with_guessed_format()
        .map_err(|e| bad(number, &origin, &e.to_string()))?
        .decode()
        .map_err(|e| bad(number, &origin, &e.to_string()))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    use image::DynamicImage as D;
    let (max, pixels) = match &img {
        D::ImageLuma8(b) => (
            255.0,
            pick_channel(b.as_raw(), 1, channel, number, &origin)?,
        ),
        D::ImageLumaA8(b) => (
            255.0,
            pick_channel(b.as_raw(), 2, channel, number, &origin)?,
        ),
        D::ImageRgb8(b) => (
            255.0,
            pick_channel(b.as_raw(), 3, channel, number, &origin)?,
        ),
        D::ImageRgba8(b) => (
            255.0,
            pick_channel(b.as_raw(), 4, channel, number, &origin)?,
        ),
        D::ImageLuma16(b) => (
            65535.0,
            pick_channel(b.as_raw(), 1, channel, number, &origin)?,
        ),
        D::ImageLumaA16(b) => (
            65535.0,
            pick_channel(b.as_raw(), 2, channel, number, &origin)?,
        ),
        D::ImageRgb16(b) => (
            65535.0,
            pick_channel(b.as_raw(), 3, channel, number, &origin)?,
        ),
        D::ImageRgba16(b) => (
            65535.0,
            pick_channel(b.as_raw(), 4, channel, number, &origin)?,
        ),
        other => {
            return Err(bad(
                number,
                &origin,
                &format!("unsupported pixel type {:?}", other.color()),
            ));
        }
    };
    Ok(Frame::new(number, w, h, max, pixels))
}

fn open_tiff(path: &Path) -> Result<tiff::decoder::Decoder<BufReader<File>>> {
    let file = File::open(path).map_err(|error| TrackError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    tiff::decoder::Decoder::new(BufReader::new(file))
        .map(|d| d.with_limits(tiff::decoder::Limits::unlimited()))
        .map_err(|e| TrackError::BadFrame {
            frame: 0,
            origin: path.display().to_string(),
            reason: e.to_string(),
        })
}

fn count_tiff_pages(path: &Path) -> Result<usize> {
    let mut dec = open_tiff(path)?;
    let mut n = 1;
    while dec.more_images() {
        // A page the chain points to but whose directory cannot be read (a file cut short) is
        // still a page: it is reported as unreadable, never silently dropped.
        n += 1;
        if dec.next_image().is_err() {
            break;
        }
    }
    Ok(n)
}

fn decode_tiff_page(
    dec: &mut tiff::decoder::Decoder<BufReader<File>>,
    number: usize,
    origin: &str,
    channel: Option<usize>,
    limit: usize,
) -> Result<Frame> {
    use tiff::ColorType as C;
    use tiff::decoder::DecodingResult as R;
    let err = |e: tiff::TiffError| bad(number, origin, &e.to_string());
    let (w, h) = dec.dimensions().map_err(err)?;
    check_pixels(u64::from(w), u64::from(h), limit, number, origin)?;
    let channels = match dec.colortype().map_err(err)? {
        C::Gray(_) => 1,
        C::GrayA(_) => 2,
        C::RGB(_) => 3,
        C::RGBA(_) => 4,
        C::Multiband { num_samples, .. } => num_samples as usize,
        other => {
            return Err(bad(
                number,
                origin,
                &format!("unsupported TIFF colour type {other:?}"),
            ));
        }
    };
    let (max, pixels) = match dec.read_image().map_err(err)? {
        R::U8(v) => (255.0, pick_channel(&v, channels, channel, number, origin)?),
        R::U16(v) => (
            65535.0,
            pick_channel(&v, channels, channel, number, origin)?,
        ),
        R::F32(v) => {
            let mx = v.iter().cloned().fold(0.0f32, f32::max).max(1.0);
            (mx, pick_channel(&v, channels, channel, number, origin)?)
        }
        _ => {
            return Err(bad(
                number,
                origin,
                "unsupported TIFF sample type (8/16-bit integer or 32-bit float expected)",
            ));
        }
    };
    let (w, h) = (w as usize, h as usize);
    if pixels.len() != w * h {
        return Err(bad(
            number,
            origin,
            &format!("truncated: {} of {} pixels", pixels.len(), w * h),
        ));
    }
    Ok(Frame::new(number, w, h, max, pixels))
}

/// Reads exactly `buf.len()` bytes, or reports how many arrived (for truncated streams).
pub(crate) fn read_full(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match r.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

/// Keeps a child process and its stdout together so that dropping one ends the other.
pub(crate) struct ChildPipe {
    pub child: Child,
    pub stdout: ChildStdout,
}

impl Drop for ChildPipe {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
