//! Writing frames: `frame_NNNNN.png` / `.tif` (8- or 16-bit grey), or one multi-page TIFF, each
//! written under a temporary name and renamed.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use anyhow::{Context, anyhow};
use kinkseg_sim::render::Frame;

use crate::io::atomic::{finish_atomic, temp_path};

/// File type of single frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FrameFormat {
    /// PNG (8 or 16 bit grey).
    Png,
    /// TIFF (8 or 16 bit grey).
    Tiff,
}

/// The path of frame `k` in `dir`.
pub fn frame_path(dir: &Path, k: usize, format: FrameFormat) -> PathBuf {
    let ext = match format {
        FrameFormat::Png => "png",
        FrameFormat::Tiff => "tif",
    };
    dir.join(format!("frame_{k:05}.{ext}"))
}

/// Writes one frame, atomically.
pub fn write_frame(path: &Path, frame: &Frame, format: FrameFormat) -> anyhow::Result<()> {
    let tmp = temp_path(path);
    let fmt = match format {
        FrameFormat::Png => image::ImageFormat::Png,
        FrameFormat::Tiff => image::ImageFormat::Tiff,
    };
    let (w, h) = (frame.width as u32, frame.height as u32);
    let result = if frame.bits == 8 {
        let data: Vec<u8> = frame.data.iter().map(|&v| v.min(255) as u8).collect();
        image::GrayImage::from_raw(w, h, data)
            .ok_or_else(|| anyhow!("frame size"))?
            .save_with_format(&tmp, fmt)
    } else {
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(w, h, frame.data.clone())
            .ok_or_else(|| anyhow!("frame size"))?
            .save_with_format(&tmp, fmt)
    };
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(anyhow!(e).context(format!("writing {}", path.display())));
    }
    finish_atomic(&tmp, path)
}

/// A multi-page TIFF written page by page (memory stays at one frame), renamed into place by
/// [`StackWriter::finish`].
pub struct StackWriter {
    tmp: PathBuf,
    path: PathBuf,
    encoder: tiff::encoder::TiffEncoder<BufWriter<File>>,
}

impl StackWriter {
    /// Starts `path`.
    pub fn create(path: &Path) -> anyhow::Result<Self> {
        let tmp = temp_path(path);
        let file =
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        let encoder = tiff::encoder::TiffEncoder::new(BufWriter::new(file))?;
        Ok(Self {
            tmp,
            path: path.to_path_buf(),
            encoder,
        })
    }

    /// Appends one page.
    pub fn push(&mut self, frame: &Frame) -> anyhow::Result<()> {
        let (w, h) = (frame.width as u32, frame.height as u32);
        if frame.bits == 8 {
            let data: Vec<u8> = frame.data.iter().map(|&v| v.min(255) as u8).collect();
            self.encoder
                .write_image::<tiff::encoder::colortype::Gray8>(w, h, &data)?;
        } else {
            self.encoder
                .write_image::<tiff::encoder::colortype::Gray16>(w, h, &frame.data)?;
        }
        Ok(())
    }

    /// Flushes and renames into place.
    pub fn finish(self) -> anyhow::Result<()> {
        drop(self.encoder);
        finish_atomic(&self.tmp, &self.path)
    }
}
