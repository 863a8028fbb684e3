//! A lab's recording of the drive's sync channel and the camera's trigger pulses, as
//! `kinkseg calibrate --sync` reads it: a WAV file (a sound card or a DAQ's export: PCM 8, 16,
//! 24 or 32 bit, or float 32/64, plain or WAVE_FORMAT_EXTENSIBLE; samples in units of full
//! scale) or a CSV with a header, a `t_s` column (s) and one column per channel (any unit,
//! volts from a DAQ). Channels are numbered from 1 in file order (a CSV's columns other than
//! `t_s`), or, in a CSV, named by their header.
//!
//! Only the channels asked for are kept, as `f32`, so a long recording holds 4 bytes a sample
//! a kept channel.

use std::io::Read;
use std::path::Path;

use anyhow::{Context, bail};

/// The channels asked for, and when their samples were taken.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// A WAV's sample rate (Hz); `None` for a CSV, whose times are listed.
    pub rate_hz: Option<f64>,
    /// A CSV's `t_s` column (s); empty for a WAV.
    pub t_s: Vec<f64>,
    /// The channels asked for, in the order asked.
    pub channels: Vec<Vec<f32>>,
    /// Their names as a user would give them (`1`, `2` …, or a CSV header).
    pub names: Vec<String>,
    /// How many channels the file has.
    pub file_channels: usize,
    /// A one-line description for messages and provenance.
    pub description: String,
}

impl Recording {
    /// Samples per channel.
    pub fn len(&self) -> usize {
        self.channels.first().map_or(0, Vec::len)
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Duration covered (s).
    pub fn span_s(&self) -> (f64, f64) {
        match self.rate_hz {
            Some(r) => (0.0, self.len().saturating_sub(1) as f64 / r),
            None => (
                self.t_s.first().copied().unwrap_or(0.0),
                self.t_s.last().copied().unwrap_or(0.0),
            ),
        }
    }
}

/// Reads `path` (`.wav` or `.csv`, by its extension), keeping the channels `wanted` (each a
/// 1-based number, or a CSV column name).
pub fn read(path: &Path, wanted: &[&str]) -> anyhow::Result<Recording> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "wav" => read_wav(path, wanted),
        "csv" => read_csv(path, wanted),
        _ => bail!(
            "{}: a sync recording is a .wav or a .csv file (t_s and one column per channel)",
            path.display()
        ),
    }
}

/// The 1-based channel numbers of `wanted` among `count` (names not allowed).
fn numbers(path: &Path, wanted: &[&str], count: usize) -> anyhow::Result<Vec<usize>> {
    wanted
        .iter()
        .map(|w| match w.trim().parse::<usize>() {
            Ok(n) if (1..=count).contains(&n) => Ok(n - 1),
            Ok(n) => bail!(
                "{}: channel {n} asked for, the file has channels 1 … {count}",
                path.display()
            ),
            Err(_) => bail!(
                "{}: channel `{w}`: a WAV's channels are numbers 1 … {count}",
                path.display()
            ),
        })
        .collect()
}

fn u16_le(b: &[u8], o: usize) -> u16 {
    u16::from_le_bytes([b[o], b[o + 1]])
}

fn u32_le(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}

/// The most samples a kept channel may hold (4 bytes each: 2 GB).
pub const MAX_SAMPLES: usize = 500_000_000;

fn read_wav(path: &Path, wanted: &[&str]) -> anyhow::Result<Recording> {
    let bad = |what: String| anyhow::anyhow!("{}: {what}", path.display());
    let file = std::fs::File::open(path).with_context(|| format!("reading {}", path.display()))?;
    let size = file.metadata()?.len();
    let mut r = std::io::BufReader::new(file);
    let mut head = [0u8; 12];
    r.read_exact(&mut head)
        .map_err(|_| bad("shorter than a RIFF header".into()))?;
    if &head[0..4] != b"RIFF" || &head[8..12] != b"WAVE" {
        bail!("{}: not a RIFF WAVE file", path.display());
    }
    let mut fmt: Option<(u16, usize, u32, u16)> = None;
    let mut pos = 12u64;
    loop {
        let mut ch = [0u8; 8];
        if r.read_exact(&mut ch).is_err() {
            bail!("{}: no `data` chunk", path.display());
        }
        pos += 8;
        let len = u64::from(u32_le(&ch, 4));
        match &ch[0..4] {
            b"fmt " => {
                if !(16..=1024).contains(&len) {
                    bail!("{}: a `fmt ` chunk of {len} bytes", path.display());
                }
                let mut b = vec![0u8; len as usize];
                r.read_exact(&mut b)
                    .map_err(|_| bad("the `fmt ` chunk is cut short".into()))?;
                let mut tag = u16_le(&b, 0);
                if tag == 0xFFFE && b.len() >= 26 {
                    tag = u16_le(&b, 24); // the sub-format GUID's first two bytes
                }
                fmt = Some((
                    tag,
                    usize::from(u16_le(&b, 2)),
                    u32_le(&b, 4),
                    u16_le(&b, 14),
                ));
                if len % 2 == 1 {
                    r.read_exact(&mut [0u8; 1]).ok();
                }
                pos += len + len % 2;
            }
            b"data" => {
                let Some((tag, count, rate, bits)) = fmt else {
                    bail!("{}: `data` before `fmt `", path.display());
                };
                let kind = match (tag, bits) {
                    (1, 8 | 16 | 24 | 32) => "PCM",
                    (3, 32 | 64) => "float",
                    _ => bail!(
                        "{}: WAV format tag {tag} with {bits} bits a sample: kinkseg reads PCM 8/16/24/32 and float 32/64",
                        path.display()
                    ),
                };
                if count == 0 || rate == 0 {
                    bail!("{}: {count} channels at {rate} Hz", path.display());
                }
                let idx = numbers(path, wanted, count)?;
                let bytes = usize::from(bits / 8);
                let frame = bytes * count;
                // A streamed WAV may give 0 or 0xFFFFFFFF for its length: take the file's rest.
                let avail = size.saturating_sub(pos);
                let len = if len == 0 || len == 0xFFFF_FFFF || len > avail {
                    avail
                } else {
                    len
                };
                let frames = (len / frame as u64) as usize;
                if frames > MAX_SAMPLES {
                    bail!(
                        "{}: {frames} samples a channel, over the {MAX_SAMPLES} kinkseg holds (cut the recording)",
                        path.display()
                    );
                }
                let mut channels = vec![Vec::with_capacity(frames); idx.len()];
                let mut buf = vec![0u8; frame * 4096];
                let mut left = frames;
                while left > 0 {
                    let n = left.min(4096);
                    r.read_exact(&mut buf[..n * frame])
                        .map_err(|_| bad("the `data` chunk is cut short".into()))?;
                    for f in buf[..n * frame].chunks_exact(frame) {
                        for (out, &c) in channels.iter_mut().zip(&idx) {
                            let s = &f[c * bytes..(c + 1) * bytes];
                            out.push(sample(s, tag, bits));
                        }
                    }
                    left -= n;
                }
                return Ok(Recording {
                    rate_hz: Some(f64::from(rate)),
                    t_s: Vec::new(),
                    channels,
                    names: idx.iter().map(|i| (i + 1).to_string()).collect(),
                    file_channels: count,
                    description: format!(
                        "{} ({count} channels, {rate} Hz, {bits}-bit {kind}, {:.3} s)",
                        path.display(),
                        frames as f64 / f64::from(rate)
                    ),
                });
            }
            _ => {
                let skip = len + len % 2;
                std::io::copy(&mut (&mut r).take(skip), &mut std::io::sink())?;
                pos += skip;
            }
        }
    }
}

/// One sample in units of full scale.
fn sample(s: &[u8], tag: u16, bits: u16) -> f32 {
    match (tag, bits) {
        (3, 32) => f32::from_le_bytes([s[0], s[1], s[2], s[3]]),
        (3, _) => f64::from_le_bytes(s[..8].try_into().expect("8 bytes")) as f32,
        (_, 8) => (f32::from(s[0]) - 128.0) / 128.0,
        (_, 16) => f32::from(i16::from_le_bytes([s[0], s[1]])) / 32768.0,
        (_, 24) => (i32::from_le_bytes([0, s[0], s[1], s[2]]) >> 8) as f32 / 8_388_608.0,
        _ => i32::from_le_bytes([s[0], s[1], s[2], s[3]]) as f32 / 2_147_483_648.0,
    }
}

fn read_csv(path: &Path, wanted: &[&str]) -> anyhow::Result<Recording> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let head: Vec<&str> = text
        .lines()
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    if !head.contains(&"t_s") {
        bail!(
            "{}: no column `t_s` (the sample times, s); columns: {}",
            path.display(),
            head.join(", ")
        );
    }
    let others: Vec<&str> = head.iter().copied().filter(|h| *h != "t_s").collect();
    let names: Vec<String> = wanted
        .iter()
        .map(|w| match w.trim().parse::<usize>() {
            Ok(n) if (1..=others.len()).contains(&n) => Ok(others[n - 1].to_string()),
            Ok(n) => bail!(
                "{}: channel {n} asked for, the file has channels 1 … {} ({})",
                path.display(),
                others.len(),
                others.join(", ")
            ),
            Err(_) if others.contains(&w.trim()) => Ok(w.trim().to_string()),
            Err(_) => bail!(
                "{}: no channel `{w}` (channels: {})",
                path.display(),
                others.join(", ")
            ),
        })
        .collect::<anyhow::Result<_>>()?;
    let mut cols: Vec<&str> = vec!["t_s"];
    cols.extend(names.iter().map(String::as_str));
    let mut data = crate::io::columns::read_columns(path, &cols)?;
    let t_s = data.remove(0);
    if t_s.len() < 2 {
        bail!("{}: {} rows: too short", path.display(), t_s.len());
    }
    if let Some(i) = t_s.windows(2).position(|w| w[1] <= w[0]) {
        bail!(
            "{} line {}: t_s = {} is not after the row before ({}): the times must increase",
            path.display(),
            i + 3,
            t_s[i + 1],
            t_s[i]
        );
    }
    let channels: Vec<Vec<f32>> = data
        .into_iter()
        .map(|c| c.into_iter().map(|v| v as f32).collect())
        .collect();
    let (a, b) = (t_s[0], t_s[t_s.len() - 1]);
    Ok(Recording {
        rate_hz: None,
        description: format!(
            "{} ({} channels, {} rows, {a} … {b} s)",
            path.display(),
            others.len(),
            t_s.len()
        ),
        t_s,
        channels,
        names,
        file_channels: others.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::drive_files::{WavFormat, write_wav};

    #[test]
    fn wav_and_csv_recordings_read_back() {
        let dir = std::env::temp_dir().join(format!("kinkseg-syncrec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a: Vec<f64> = (0..100).map(|i| (i as f64 / 50.0) - 1.0).collect();
        let b: Vec<f64> = (0..100)
            .map(|i| if i % 10 == 0 { 0.9 } else { 0.0 })
            .collect();
        for (name, format, tol) in [
            ("f.wav", WavFormat::Float32, 1e-7),
            ("p16.wav", WavFormat::Pcm16, 1e-4),
            ("p24.wav", WavFormat::Pcm24, 1e-6),
        ] {
            let p = dir.join(name);
            write_wav(&p, 48_000, format, &[a.clone(), b.clone()]).unwrap();
            let r = read(&p, &["2", "1"]).unwrap();
            assert_eq!(r.rate_hz, Some(48_000.0));
            assert_eq!((r.len(), r.file_channels), (100, 2));
            for i in 0..100 {
                assert!(
                    (f64::from(r.channels[0][i]) - b[i]).abs() < tol,
                    "{name} {i}"
                );
                assert!(
                    (f64::from(r.channels[1][i]) - a[i]).abs() < tol,
                    "{name} {i}"
                );
            }
            let e = read(&p, &["3"]).unwrap_err().to_string();
            assert!(
                e.contains("channel 3 asked for, the file has channels 1 … 2"),
                "{e}"
            );
        }
        let p = dir.join("daq.csv");
        std::fs::write(&p, "t_s,sync,cam\n0.0,0,5\n0.001,2.5,0\n0.002,2.5,0\n").unwrap();
        let r = read(&p, &["sync", "2"]).unwrap();
        assert_eq!(r.names, vec!["sync".to_string(), "cam".to_string()]);
        assert_eq!(r.channels[1], vec![5.0, 0.0, 0.0]);
        assert_eq!(r.span_s(), (0.0, 0.002));
        let e = read(&p, &["x"]).unwrap_err().to_string();
        assert!(e.contains("no channel `x` (channels: sync, cam)"), "{e}");
        std::fs::write(&p, "t_s,sync\n0.0,0\n0.0,1\n").unwrap();
        let e = read(&p, &["1"]).unwrap_err().to_string();
        assert!(e.contains("line 3") && e.contains("must increase"), "{e}");
        std::fs::write(dir.join("x.wav"), b"RIFX").unwrap();
        assert!(read(&dir.join("x.wav"), &["1"]).is_err());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
