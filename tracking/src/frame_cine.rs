//! Phantom `.cine` files, read directly (layout: docs/notes.md, "Phantom .cine layout", after the
//! maker's "Cine File Format" document): CINEFILEHEADER (44 bytes), BITMAPINFOHEADER, SETUP,
//! tagged blocks (1002 time stamps, 1003 exposures), the image offset table, then per image an
//! annotation and the pixels. Uncompressed 8/16-bit grey only. Raw counts are kept (no
//! rescaling by `RealBPP`, which is reported), and so are the time stamps.
//!
//! [`write_cine`] writes the same layout; the tests use it to round-trip synthetic frames.

use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::Path;

use crate::error::{Result, TrackError};
use crate::frame::Frame;

/// What the reader takes from a `.cine` header.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CineInfo {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// Container bits per pixel (8 or 16).
    pub bit_count: u16,
    /// Bits actually used (`RealBPP`, e.g. 12 in a 16-bit container).
    pub real_bpp: u32,
    /// Whether rows are stored top-down (`bFlipV` = 1); else bottom-up and flipped on reading.
    pub top_down: bool,
    /// Frame rate from SETUP, Hz (0 when not set).
    pub frame_rate_hz: u32,
    /// `FirstImageNo`: the camera's number of the first stored image (the tracker still numbers
    /// frames from 0).
    pub first_image_no: i32,
    /// Absolute file offset of each image.
    pub offsets: Vec<u64>,
    /// Per-frame time stamps, s since 1970 (tagged block 1002), empty when absent.
    pub timestamps_s: Vec<f64>,
    /// Per-frame exposures, s (tagged block 1003), empty when absent.
    pub exposures_s: Vec<f64>,
}

fn u16_at(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}
fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}
fn i32_at(b: &[u8], o: usize) -> i32 {
    i32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}
fn time64(b: &[u8], o: usize) -> f64 {
    u32_at(b, o + 4) as f64 + u32_at(b, o) as f64 / 4_294_967_296.0
}

fn read_at(file: &mut File, path: &Path, offset: u64, len: usize) -> Result<Vec<u8>> {
    let io = |error| TrackError::Io {
        path: path.to_path_buf(),
        error,
    };
    // Check against the file's length before allocating: a corrupt header may ask for
    // gigabytes (found by the `cine_reader` fuzz target).
    let size = file.metadata().map_err(io)?.len();
    if offset.checked_add(len as u64).is_none_or(|end| end > size) {
        return Err(TrackError::Cine {
            path: path.to_path_buf(),
            reason: format!(
                "file ends before byte {} (wanted {len} bytes at offset {offset}; the file has {size})",
                offset.saturating_add(len as u64)
            ),
        });
    }
    file.seek(SeekFrom::Start(offset)).map_err(io)?;
    let mut buf = vec![0u8; len];
    file.read_exact(&mut buf).map_err(|_| TrackError::Cine {
        path: path.to_path_buf(),
        reason: format!(
            "file ends before byte {} (wanted {len} bytes at offset {offset})",
            offset + len as u64
        ),
    })?;
    Ok(buf)
}

/// Reads the headers, tagged blocks and image offsets of a `.cine` file.
pub fn read_cine_info(path: &Path) -> Result<CineInfo> {
    let cine = |reason: String| TrackError::Cine {
        path: path.to_path_buf(),
        reason,
    };
    let mut file = File::open(path).map_err(|error| TrackError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let h = read_at(&mut file, path, 0, 44)?;
    if &h[0..2] != b"CI" {
        return Err(cine("missing \"CI\" signature".into()));
    }
    let compression = u16_at(&h, 4);
    if compression != 0 {
        return Err(cine(format!(
            "compression {compression} (only 0, uncompressed grey, is read)"
        )));
    }
    let image_count = u32_at(&h, 20) as usize;
    let first_image_no = i32_at(&h, 16);
    let (off_image_header, off_setup, off_offsets) = (
        u32_at(&h, 24) as u64,
        u32_at(&h, 28) as u64,
        u32_at(&h, 32) as u64,
    );
    let bi = read_at(&mut file, path, off_image_header, 40)?;
    let width = i32_at(&bi, 4);
    let height = i32_at(&bi, 8);
    let bit_count = u16_at(&bi, 14);
    let bi_compression = u32_at(&bi, 16);
    if width <= 0 || height == 0 {
        return Err(cine(format!("bad image size {width}×{height}")));
    }
    if bit_count != 8 && bit_count != 16 {
        return Err(cine(format!(
            "{bit_count} bits per pixel (only 8- and 16-bit grey are read)"
        )));
    }
    if bi_compression != 0 {
        return Err(cine(format!(
            "biCompression {bi_compression:#x} (packed 10/12-bit is not read)"
        )));
    }
    let setup_head = read_at(&mut file, path, off_setup, 144)?;
    if u16_at(&setup_head, 140) != 0x5453 {
        return Err(cine("SETUP block lacks its \"ST\" marker".into()));
    }
    let setup_len = u16_at(&setup_head, 142) as u64;
    let setup = read_at(&mut file, path, off_setup, (setup_len as usize).max(900))?;
    let field = |o: usize| {
        if o + 4 <= setup_len as usize {
            u32_at(&setup, o)
        } else {
            0
        }
    };
    let top_down = field(760) != 0;
    let frame_rate_hz = field(768);
    let real_bpp = match field(896) {
        0 => bit_count as u32,
        r => r,
    };
    if real_bpp > u32::from(bit_count) {
        return Err(cine(format!(
            "RealBPP {real_bpp} is more bits than the {bit_count}-bit container holds"
        )));
    }
    let mut timestamps_s = Vec::new();
    let mut exposures_s = Vec::new();
    let mut pos = off_setup + setup_len;
    while pos + 8 <= off_offsets {
        let head = read_at(&mut file, path, pos, 8)?;
        let size = u32_at(&head, 0) as u64;
        let kind = u16_at(&head, 4);
        if size < 8 || pos + size > off_offsets {
            return Err(cine(format!(
                "tagged block at offset {pos} has size {size}"
            )));
        }
        if kind == 1002 || kind == 1003 {
            let data = read_at(&mut file, path, pos + 8, (size - 8) as usize)?;
            if kind == 1002 {
                timestamps_s = (0..data.len() / 8).map(|i| time64(&data, 8 * i)).collect();
            } else {
                exposures_s = (0..data.len() / 4)
                    .map(|i| u32_at(&data, 4 * i) as f64 * 1e-9)
                    .collect();
            }
        }
        pos += size;
    }
    let table = read_at(&mut file, path, off_offsets, 8 * image_count)?;
    let offsets = (0..image_count)
        .map(|i| i64::from_le_bytes(table[8 * i..8 * i + 8].try_into().unwrap()) as u64)
        .collect();
    Ok(CineInfo {
        width: width as usize,
        height: height.unsigned_abs() as usize,
        bit_count,
        real_bpp,
        top_down: top_down || height < 0,
        frame_rate_hz,
        first_image_no,
        offsets,
        timestamps_s,
        exposures_s,
    })
}

/// Reads image `n` (0-based in the file) as a frame of raw counts.
pub fn read_cine_frame(path: &Path, info: &CineInfo, n: usize) -> Result<Frame> {
    let origin = format!("{} image {n}", path.display());
    let bad = |reason: String| TrackError::BadFrame {
        frame: n,
        origin: origin.clone(),
        reason,
    };
    let mut file = File::open(path).map_err(|error| TrackError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let offset = *info
        .offsets
        .get(n)
        .ok_or_else(|| bad("no such image".into()))?;
    let head = read_at(&mut file, path, offset, 4).map_err(|e| bad(e.to_string()))?;
    let annotation = u32_at(&head, 0) as u64;
    if annotation < 8 {
        return Err(bad(format!("annotation size {annotation} < 8")));
    }
    let size_b =
        read_at(&mut file, path, offset + annotation - 4, 4).map_err(|e| bad(e.to_string()))?;
    let image_size = u32_at(&size_b, 0) as usize;
    let bytes = (info.bit_count / 8) as usize;
    let row = info.width * bytes;
    let stride = if image_size >= row * info.height {
        image_size / info.height
    } else {
        row
    };
    let data =
        read_at(&mut file, path, offset + annotation, stride * info.height).map_err(|_| {
            bad(format!(
                "truncated: {} bytes of pixels expected at offset {}",
                stride * info.height,
                offset + annotation
            ))
        })?;
    let mut pixels = Vec::with_capacity(info.width * info.height);
    for r in 0..info.height {
        let src = if info.top_down {
            r
        } else {
            info.height - 1 - r
        };
        let line = &data[src * stride..src * stride + row];
        if bytes == 1 {
            pixels.extend(line.iter().map(|&v| v as f32));
        } else {
            pixels.extend(
                line.chunks_exact(2)
                    .map(|c| u16::from_le_bytes([c[0], c[1]]) as f32),
            );
        }
    }
    let mut f = Frame::new(
        n,
        info.width,
        info.height,
        ((1u64 << info.real_bpp) - 1) as f32,
        pixels,
    );
    f.time_s = info.timestamps_s.get(n).copied();
    f.exposure_s = info.exposures_s.get(n).copied();
    Ok(f)
}

/// What [`write_cine`] writes.
#[derive(Debug, Clone)]
pub struct CineWrite<'a> {
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// 8 or 16.
    pub bit_count: u16,
    /// Bits used (≤ `bit_count`).
    pub real_bpp: u32,
    /// Rows top-down (`bFlipV` = 1) or bottom-up (0).
    pub top_down: bool,
    /// Frames, row-major top-down counts.
    pub frames: &'a [Vec<u16>],
    /// Time stamps, s since 1970, one per frame.
    pub timestamps_s: &'a [f64],
    /// Exposures, s, one per frame.
    pub exposures_s: &'a [f64],
}

const SETUP_LEN: usize = 5692;

/// Writes an uncompressed grey `.cine` (the tests' round-trip fixture writer).
pub fn write_cine(path: &Path, c: &CineWrite<'_>) -> std::io::Result<()> {
    let n = c.frames.len();
    let bytes = (c.bit_count / 8) as usize;
    let image_size = c.width * c.height * bytes;
    let off_image_header = 44u32;
    let off_setup = off_image_header + 40;
    let ts_block = 8 + 8 * n;
    let exp_block = 8 + 4 * n;
    let off_offsets = off_setup as usize + SETUP_LEN + ts_block + exp_block;
    let first_image = off_offsets + 8 * n;
    let mut w = BufWriter::new(File::create(path)?);
    let mut h = Vec::with_capacity(44);
    h.extend_from_slice(b"CI");
    h.extend_from_slice(&44u16.to_le_bytes());
    h.extend_from_slice(&0u16.to_le_bytes());
    h.extend_from_slice(&1u16.to_le_bytes());
    h.extend_from_slice(&0i32.to_le_bytes());
    h.extend_from_slice(&(n as u32).to_le_bytes());
    h.extend_from_slice(&0i32.to_le_bytes());
    h.extend_from_slice(&(n as u32).to_le_bytes());
    h.extend_from_slice(&off_image_header.to_le_bytes());
    h.extend_from_slice(&off_setup.to_le_bytes());
    h.extend_from_slice(&(off_offsets as u32).to_le_bytes());
    h.extend_from_slice(&[0u8; 8]);
    w.write_all(&h)?;
    let mut bi = Vec::with_capacity(40);
    bi.extend_from_slice(&40u32.to_le_bytes());
    bi.extend_from_slice(&(c.width as i32).to_le_bytes());
    bi.extend_from_slice(&(c.height as i32).to_le_bytes());
    bi.extend_from_slice(&1u16.to_le_bytes());
    bi.extend_from_slice(&c.bit_count.to_le_bytes());
    bi.extend_from_slice(&0u32.to_le_bytes());
    bi.extend_from_slice(&(image_size as u32).to_le_bytes());
    bi.extend_from_slice(&[0u8; 16]);
    w.write_all(&bi)?;
    let mut setup = vec![0u8; SETUP_LEN];
    setup[140..142].copy_from_slice(&0x5453u16.to_le_bytes());
    setup[142..144].copy_from_slice(&(SETUP_LEN as u16).to_le_bytes());
    setup[760..764].copy_from_slice(&(c.top_down as u32).to_le_bytes());
    setup[768..772].copy_from_slice(&1000u32.to_le_bytes());
    setup[896..900].copy_from_slice(&c.real_bpp.to_le_bytes());
    w.write_all(&setup)?;
    w.write_all(&(ts_block as u32).to_le_bytes())?;
    w.write_all(&1002u16.to_le_bytes())?;
    w.write_all(&0u16.to_le_bytes())?;
    for &t in c.timestamps_s {
        let secs = t.floor();
        let frac = ((t - secs) * 4_294_967_296.0).round().min(u32::MAX as f64) as u32;
        w.write_all(&frac.to_le_bytes())?;
        w.write_all(&(secs as u32).to_le_bytes())?;
    }
    w.write_all(&(exp_block as u32).to_le_bytes())?;
    w.write_all(&1003u16.to_le_bytes())?;
    w.write_all(&0u16.to_le_bytes())?;
    for &e in c.exposures_s {
        w.write_all(&((e * 1e9).round() as u32).to_le_bytes())?;
    }
    for i in 0..n {
        let off = (first_image + i * (8 + image_size)) as i64;
        w.write_all(&off.to_le_bytes())?;
    }
    for frame in c.frames {
        w.write_all(&8u32.to_le_bytes())?;
        w.write_all(&(image_size as u32).to_le_bytes())?;
        for r in 0..c.height {
            let src = if c.top_down { r } else { c.height - 1 - r };
            for &v in &frame[src * c.width..(src + 1) * c.width] {
                if bytes == 1 {
                    w.write_all(&[v as u8])?;
                } else {
                    w.write_all(&v.to_le_bytes())?;
                }
            }
        }
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression (found by the `cine_reader` fuzz target): a header whose image size asks for
    /// 2 GB is refused with an error naming the file's length, not attempted.
    #[test]
    fn fuzz_cine_huge_image_is_refused_without_allocating() {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/fuzz-cine-huge-image.cine");
        let info = read_cine_info(&path).expect("the headers themselves parse");
        let n = info.offsets.len();
        assert!(n > 0);
        let last = read_cine_frame(&path, &info, n - 1);
        let first = read_cine_frame(&path, &info, 0);
        let msg = format!("{:?}{:?}", first.err(), last.err());
        assert!(msg.contains("the file has"), "{msg}");
    }
}
