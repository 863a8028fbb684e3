//! The files of a simulation folder (docs/file-formats.md): `series.csv`, `kinks.csv`, `strobe.parquet`
//! (spooled as fixed-size binary rows while the run goes, converted at the end), and
//! `checkpoint.bin`, which records the sim's state and how long each output was, so that a
//! resume cuts every file back to that point and continues bit-identically.
//!
//! Every value is converted to SI here, with the scene's `Scales`, and nowhere else.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use kinkseg_sim::dem::World;
use kinkseg_sim::observe::kinks::KinkLine;
use kinkseg_sim::run::{Observer, SeriesRow};
use kinkseg_sim::scene::{Scene, SceneError};
use kinkseg_sim::units::Scales;
use polars::prelude::*;

use crate::analysis::flow::Strobe;
use crate::analysis::kink_speed::KinkFrame;
use crate::analysis::trapping::Track;
use crate::io::atomic::{finish_atomic, temp_path};

/// Columns of one strobe row, in spool order (all f64).
pub const STROBE_COLUMNS: [&str; 11] = [
    "frame", "t_s", "id", "species", "radius_m", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s",
];

/// Bytes of one spooled strobe row (11 little-endian f64).
pub const STROBE_ROW_BYTES: u64 = 88;

/// The spool of strobe rows while a run goes.
pub const SPOOL: &str = "strobe.spool";

/// The writer of a simulation folder, as the runner's observer.
pub struct SimFiles {
    dir: PathBuf,
    scales: Scales,
    ly: f64,
    series: BufWriter<File>,
    kinks: BufWriter<File>,
    spool: BufWriter<File>,
    /// Called with (fraction done, particle-steps since the last call).
    pub on_progress: Box<dyn FnMut(f64, u64)>,
}

/// The SimFiles error: anything (I/O, the engine).
#[derive(Debug, thiserror::Error)]
#[error(transparent)]
pub struct SimFilesError(#[from] pub anyhow::Error);

impl From<SceneError> for SimFilesError {
    fn from(e: SceneError) -> Self {
        Self(anyhow::Error::new(e))
    }
}

fn open_append(
    path: &Path,
    header: Option<&str>,
    keep: Option<u64>,
) -> anyhow::Result<BufWriter<File>> {
    let mut f = OpenOptions::new()
        .create(true)
        .read(true)
        .write(true)
        .truncate(false)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    match keep {
        Some(len) => {
            let have = f.metadata()?.len();
            if have < len {
                bail!(
                    "{} is shorter ({have} bytes) than its checkpoint says ({len}): the folder was changed; rerun with --force",
                    path.display()
                );
            }
            f.set_len(len)?;
            f.seek(std::io::SeekFrom::End(0))?;
        }
        None => {
            f.set_len(0)?;
            if let Some(h) = header {
                writeln!(f, "{h}")?;
            }
        }
    }
    Ok(BufWriter::new(f))
}

impl SimFiles {
    /// Opens the outputs of `dir`: fresh (`keep = None`) or cut back to a checkpoint's lengths.
    pub fn open(dir: &Path, scene: &Scene, keep: Option<[u64; 3]>) -> anyhow::Result<Self> {
        Ok(Self {
            dir: dir.to_path_buf(),
            scales: scene.scales,
            ly: scene.ly,
            series: open_append(
                &dir.join("series.csv"),
                Some("t_s,plate_z_m,com_z_m,kinetic_energy_j,max_overlap_m"),
                keep.map(|k| k[0]),
            )?,
            kinks: open_append(
                &dir.join("kinks.csv"),
                Some("frame,t_s,kink,y_m,x_m"),
                keep.map(|k| k[1]),
            )?,
            spool: open_append(&dir.join(SPOOL), None, keep.map(|k| k[2]))?,
            on_progress: Box::new(|_, _| {}),
        })
    }

    fn lengths(&mut self) -> anyhow::Result<[u64; 3]> {
        let mut out = [0; 3];
        for (k, w) in [&mut self.series, &mut self.kinks, &mut self.spool]
            .into_iter()
            .enumerate()
        {
            w.flush()?;
            w.get_ref().sync_data()?;
            out[k] = w.get_ref().metadata()?.len();
        }
        Ok(out)
    }

    /// Flushes everything.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.lengths().map(|_| ())
    }
}

impl Observer for SimFiles {
    type Error = SimFilesError;

    fn series(&mut self, r: &SeriesRow) -> Result<(), SimFilesError> {
        let s = &self.scales;
        let energy_j = r.kinetic_energy * s.mass_kg * s.gravity_m_s2 * s.sigma_m;
        writeln!(
            self.series,
            "{},{},{},{},{}",
            s.time_to_si(r.t),
            s.length_to_si(r.plate_z),
            s.length_to_si(r.com_z),
            energy_j,
            s.length_to_si(r.max_overlap)
        )
        .map_err(anyhow::Error::from)?;
        Ok(())
    }

    fn strobe(&mut self, frame: u64, w: &World) -> Result<(), SimFilesError> {
        let s = &self.scales;
        let p = w.particles();
        let t = s.time_to_si(w.time);
        let vel = s.velocity_m_s();
        let mut buf = Vec::with_capacity(p.len() * STROBE_ROW_BYTES as usize);
        for i in 0..p.len() {
            let y = p.pos[i].y + f64::from(p.image_y[i]) * self.ly;
            let row = [
                frame as f64,
                t,
                i as f64,
                f64::from(p.species[i]),
                s.length_to_si(p.radius[i]),
                s.length_to_si(p.pos[i].x),
                s.length_to_si(y),
                s.length_to_si(p.pos[i].z),
                p.vel[i].x * vel,
                p.vel[i].y * vel,
                p.vel[i].z * vel,
            ];
            row.iter()
                .for_each(|v| buf.extend_from_slice(&v.to_le_bytes()));
        }
        self.spool.write_all(&buf).map_err(anyhow::Error::from)?;
        Ok(())
    }

    fn kinks(&mut self, frame: u64, t: f64, lines: &[KinkLine]) -> Result<(), SimFilesError> {
        let s = &self.scales;
        for k in lines {
            for (y, x) in &k.points {
                writeln!(
                    self.kinks,
                    "{frame},{},{},{},{}",
                    s.time_to_si(t),
                    k.id,
                    s.length_to_si(*y),
                    s.length_to_si(*x)
                )
                .map_err(anyhow::Error::from)?;
            }
        }
        Ok(())
    }

    fn checkpoint(&mut self, state: Vec<u8>) -> Result<(), SimFilesError> {
        let lengths = self.lengths()?;
        let path = self.dir.join("checkpoint.bin");
        let tmp = temp_path(&path);
        let mut f = BufWriter::new(File::create(&tmp).map_err(anyhow::Error::from)?);
        f.write_all(&checkpoint_bytes(lengths, &state))
            .and_then(|()| f.flush())
            .and_then(|()| f.get_ref().sync_all())
            .map_err(anyhow::Error::from)?;
        drop(f);
        finish_atomic(&tmp, &path)?;
        Ok(())
    }

    fn progress(&mut self, done: f64, steps: u64) {
        (self.on_progress)(done, steps);
    }
}

/// The magic of a checkpoint file with a checksum.
const CHECKPOINT_MAGIC: &[u8; 4] = b"KSC2";
/// The magic of the earlier layout, without one (still read, with a warning).
const CHECKPOINT_MAGIC_V1: &[u8; 4] = b"KSCK";

/// CRC-32 (IEEE 802.3, reflected, the one of zlib and PNG): detects every single-bit error and
/// every burst of up to 32 bits in a checkpoint, and any other corruption but one in 2³².
pub fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    let mut c = !0u32;
    for &b in bytes {
        c = TABLE[((c ^ u32::from(b)) & 0xff) as usize] ^ (c >> 8);
    }
    !c
}

/// `checkpoint.bin`: `KSC2`, the three output lengths, the state's length, the state, then
/// the CRC-32 of everything before it (all little-endian).
pub fn checkpoint_bytes(lengths: [u64; 3], state: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(40 + state.len());
    out.extend_from_slice(CHECKPOINT_MAGIC);
    for l in lengths {
        out.extend_from_slice(&l.to_le_bytes());
    }
    out.extend_from_slice(&(state.len() as u64).to_le_bytes());
    out.extend_from_slice(state);
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// Reads `checkpoint.bin`: the output lengths and the sim's bytes, once its checksum holds.
pub fn read_checkpoint(dir: &Path) -> anyhow::Result<([u64; 3], Vec<u8>)> {
    let path = dir.join("checkpoint.bin");
    let mut bytes = Vec::new();
    File::open(&path)
        .with_context(|| format!("{}: no checkpoint to resume from", path.display()))?
        .read_to_end(&mut bytes)?;
    parse_checkpoint(&bytes).map_err(|what| {
        anyhow::anyhow!(
            "{}: corrupt checkpoint ({what}); nothing was touched: rerun with --force, or restore the file",
            path.display()
        )
    })
}

fn parse_checkpoint(bytes: &[u8]) -> Result<([u64; 3], Vec<u8>), String> {
    if bytes.len() < 36 {
        return Err(format!("{} bytes, shorter than its header", bytes.len()));
    }
    let u = |k: usize| u64::from_le_bytes(bytes[4 + 8 * k..12 + 8 * k].try_into().unwrap());
    let (lengths, n) = ([u(0), u(1), u(2)], u(3));
    let body = match &bytes[..4] {
        m if m == CHECKPOINT_MAGIC => {
            let (body, tail) = bytes.split_at(bytes.len().saturating_sub(4).max(36));
            if tail.len() != 4 {
                return Err("no checksum".into());
            }
            let (want, got) = (u32::from_le_bytes(tail.try_into().unwrap()), crc32(body));
            if want != got {
                return Err(format!(
                    "checksum {got:08x}, the file records {want:08x}: a changed or damaged byte"
                ));
            }
            body
        }
        m if m == CHECKPOINT_MAGIC_V1 => {
            eprintln!(
                "warning: a checkpoint of an earlier kinkseg, without a checksum: its bytes cannot be verified"
            );
            bytes
        }
        _ => return Err("not a kinkseg checkpoint (bad magic)".into()),
    };
    if body.len() as u64 != 36 + n {
        return Err(format!(
            "{} state bytes recorded, {} present",
            n,
            body.len() as u64 - 36
        ));
    }
    Ok((lengths, body[36..].to_vec()))
}

/// Converts the spool into `strobe.parquet` (atomically), in batches, and removes the spool.
///
/// Idempotent: with the spool gone and strobe.parquet there (a kill between the two), it
/// returns the rows of the file already written.
pub fn finish_strobe(dir: &Path) -> anyhow::Result<u64> {
    let spool = dir.join(SPOOL);
    let out = dir.join("strobe.parquet");
    if !spool.exists() && out.is_file() {
        let f = File::open(&out).with_context(|| format!("opening {}", out.display()))?;
        let rows = ParquetReader::new(f)
            .get_metadata()
            .map(|m| m.num_rows as u64)
            .map_err(|e| anyhow::anyhow!("reading {}: {e}", out.display()))?;
        return Ok(rows);
    }
    let mut f = File::open(&spool).with_context(|| format!("opening {}", spool.display()))?;
    let tmp = temp_path(&out);
    let schema = Schema::from_iter([
        Field::new("frame".into(), DataType::UInt32),
        Field::new("t_s".into(), DataType::Float64),
        Field::new("id".into(), DataType::UInt32),
        Field::new("species".into(), DataType::UInt32),
        Field::new("radius_m".into(), DataType::Float64),
        Field::new("x_m".into(), DataType::Float64),
        Field::new("y_m".into(), DataType::Float64),
        Field::new("z_m".into(), DataType::Float64),
        Field::new("vx_m_s".into(), DataType::Float64),
        Field::new("vy_m_s".into(), DataType::Float64),
        Field::new("vz_m_s".into(), DataType::Float64),
    ]);
    let file = File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let mut writer = ParquetWriter::new(file).batched(&schema)?;
    let rows_per_batch = 1 << 18;
    let mut buf = vec![0u8; rows_per_batch * 88];
    let mut total = 0u64;
    loop {
        let mut got = 0;
        while got < buf.len() {
            let n = f.read(&mut buf[got..])?;
            if n == 0 {
                break;
            }
            got += n;
        }
        if got % 88 != 0 {
            bail!("{}: not a whole number of rows", spool.display());
        }
        let rows = got / 88;
        if rows == 0 {
            break;
        }
        let col = |k: usize| -> Vec<f64> {
            (0..rows)
                .map(|r| {
                    f64::from_le_bytes(buf[r * 88 + 8 * k..r * 88 + 8 * k + 8].try_into().unwrap())
                })
                .collect()
        };
        let as_u32 = |k: usize| -> Vec<u32> { col(k).into_iter().map(|v| v as u32).collect() };
        let mut columns: Vec<Column> = Vec::with_capacity(11);
        for (k, name) in STROBE_COLUMNS.iter().enumerate() {
            let s = if [0, 2, 3].contains(&k) {
                Series::new((*name).into(), as_u32(k))
            } else {
                Series::new((*name).into(), col(k))
            };
            columns.push(s.into());
        }
        let df = DataFrame::new(rows, columns)?;
        writer.write_batch(&df)?;
        total += rows as u64;
        if got < buf.len() {
            break;
        }
    }
    writer.finish()?;
    finish_atomic(&tmp, &out)?;
    std::fs::remove_file(&spool).ok();
    Ok(total)
}

/// A Parquet file ends in its footer's length (4 bytes, little-endian) and `PAR1`: a footer
/// claiming more bytes than the file holds is refused before the reader allocates it (the
/// upstream reader once asked for 102 GB).
fn check_parquet_footer(path: &Path, size: u64) -> anyhow::Result<()> {
    let mut f = File::open(path).with_context(|| format!("opening {}", path.display()))?;
    if size < 12 {
        bail!("{}: {size} bytes, too short for Parquet", path.display());
    }
    f.seek(std::io::SeekFrom::End(-8))?;
    let mut tail = [0u8; 8];
    f.read_exact(&mut tail)?;
    if &tail[4..] != b"PAR1" {
        bail!(
            "{}: not a Parquet file (no PAR1 at its end): truncated or corrupt",
            path.display()
        );
    }
    let footer = u64::from(u32::from_le_bytes([tail[0], tail[1], tail[2], tail[3]]));
    if footer + 12 > size {
        bail!(
            "{}: truncated or corrupt: its footer claims {footer} bytes but the file has {size}",
            path.display()
        );
    }
    Ok(())
}

/// Reads `strobe.parquet` back (for render and analyze).
pub fn read_strobe(dir: &Path) -> anyhow::Result<DataFrame> {
    let path = dir.join("strobe.parquet");
    let f = File::open(&path).with_context(|| {
        format!(
            "{}: no strobe.parquet (is this a `kinkseg simulate` folder?)",
            dir.display()
        )
    })?;
    let size = f.metadata().map(|m| m.len()).unwrap_or(0);
    check_parquet_footer(&path, size)?;
    let failed = |e: &dyn std::fmt::Display| anyhow::anyhow!("reading {}: {e}", path.display());
    let read = || -> anyhow::Result<DataFrame> {
        let mut reader = ParquetReader::new(f);
        // A column chunk past the end of the file (a file cut short) made polars panic on a
        // slice (found by the `strobe_parquet` fuzz target): checked against the length first.
        let meta = reader.get_metadata().map_err(|e| failed(&e))?;
        for range in meta.row_groups.iter().flat_map(|g| g.byte_ranges_iter()) {
            if range.start > range.end || range.end > size {
                bail!(
                    "{}: truncated or corrupt: a column chunk spans bytes {}..{} but the file has {size}",
                    path.display(),
                    range.start,
                    range.end
                );
            }
        }
        reader.finish().map_err(|e| failed(&e))
    };
    // Whatever else a corrupt file makes the reader do (its footer parser panics on some, also
    // found by the fuzzer), it ends as this error, not a crash.
    // The panic hook is silenced for the call, so that no panic text reaches the user.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let caught = std::panic::catch_unwind(std::panic::AssertUnwindSafe(read));
    std::panic::set_hook(hook);
    let df = caught.map_err(|_| failed(&"corrupt Parquet: the reader failed on it"))??;
    for c in STROBE_COLUMNS {
        if df.column(c).is_err() {
            bail!(
                "{}: column `{c}` is missing (expected {})",
                path.display(),
                STROBE_COLUMNS.join(", ")
            );
        }
    }
    Ok(df)
}

/// Row ranges of each strobe frame in `strobe.parquet`'s `frame` column (rows come grouped by
/// frame, in order).
pub fn frame_ranges(frame: &[u32]) -> Vec<(usize, usize)> {
    let mut ranges = Vec::new();
    let mut start = 0;
    for i in 1..=frame.len() {
        if i == frame.len() || frame[i] != frame[start] {
            ranges.push((start, i));
            start = i;
        }
    }
    ranges
}

/// One row of a simulation's `kinks.csv` (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KinkRow {
    /// Strobe frame.
    pub frame: u64,
    /// Time (s).
    pub t_s: f64,
    /// Kink id.
    pub kink: u32,
    /// y of the point (m).
    pub y_m: f64,
    /// x of the point (m).
    pub x_m: f64,
}

/// Reads `SIMDIR/kinks.csv` (`frame, t_s, kink, y_m, x_m`, every cell a finite number): the
/// one reader of the sim's kink lines.
pub fn read_kinks(dir: &Path) -> anyhow::Result<Vec<KinkRow>> {
    let path = dir.join("kinks.csv");
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: no kinks.csv", dir.display()))?;
    let mut out = Vec::new();
    for (ln, line) in text.lines().enumerate().skip(1) {
        // Every cell a finite number: a cell that does not parse must not shift the others
        // into its column.
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
            .collect::<Option<_>>()
            .unwrap_or_default();
        if v.len() != 5 {
            bail!(
                "{} line {}: expected frame,t_s,kink,y_m,x_m",
                path.display(),
                ln + 1
            );
        }
        out.push(KinkRow {
            frame: v[0] as u64,
            t_s: v[1],
            kink: v[2] as u32,
            y_m: v[3],
            x_m: v[4],
        });
    }
    Ok(out)
}

/// The sim's kink per strobe from `kinks.csv`: (frame, t_s, mean x_m over its points), for the
/// frames where a kink was seen.
pub fn mean_kink_x(dir: &Path) -> anyhow::Result<Vec<(u64, f64, f64)>> {
    let mut out: Vec<(u64, f64, f64, usize)> = Vec::new();
    for k in read_kinks(dir)? {
        match out.last_mut() {
            Some(last) if last.0 == k.frame => {
                last.2 += k.x_m;
                last.3 += 1;
            }
            _ => out.push((k.frame, k.t_s, k.x_m, 1)),
        }
    }
    Ok(out
        .into_iter()
        .map(|(f, t, sx, n)| (f, t, sx / n as f64))
        .collect())
}

/// One [`KinkFrame`] per strobe that saw a kink: each kink's id and mean x.
pub fn read_kink_frames(dir: &Path) -> anyhow::Result<Vec<KinkFrame>> {
    let mut out: Vec<KinkFrame> = Vec::new();
    let mut sums: Vec<Vec<(u32, f64, usize)>> = Vec::new();
    for k in read_kinks(dir)? {
        if out.last().is_none_or(|f| f.frame != k.frame) {
            out.push(KinkFrame {
                frame: k.frame,
                t: k.t_s,
                kinks: Vec::new(),
            });
            sums.push(Vec::new());
        }
        let s = sums.last_mut().expect("pushed above");
        match s.iter_mut().find(|e| e.0 == k.kink) {
            Some(e) => {
                e.1 += k.x_m;
                e.2 += 1;
            }
            None => s.push((k.kink, k.x_m, 1)),
        }
    }
    for (f, s) in out.iter_mut().zip(sums) {
        f.kinks = s.into_iter().map(|(id, x, n)| (id, x / n as f64)).collect();
    }
    Ok(out)
}

/// The mean kink x (m) of each of `frames` strobes (NaN where none was seen).
pub fn kink_x_per_strobe(dir: &Path, frames: usize) -> anyhow::Result<Vec<f64>> {
    let mut x = vec![f64::NAN; frames];
    for (f, _, xk) in mean_kink_x(dir)? {
        if let Some(slot) = x.get_mut(f as usize) {
            *slot = xk;
        }
    }
    Ok(x)
}

/// `strobe.parquet` as plain columns (SI), every position finite: the one strobe reader
/// (analyze, the sim's trapping, render).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StrobeTable {
    /// Strobe frame of each row.
    pub frame: Vec<u32>,
    /// Time (s).
    pub t_s: Vec<f64>,
    /// Grain id.
    pub id: Vec<u32>,
    /// Species (0: small).
    pub species: Vec<u32>,
    /// Radius (m).
    pub radius_m: Vec<f64>,
    /// x (m).
    pub x_m: Vec<f64>,
    /// y (m).
    pub y_m: Vec<f64>,
    /// z (m).
    pub z_m: Vec<f64>,
}

/// Reads `strobe.parquet` into a [`StrobeTable`]; a non-finite time, radius or position is an
/// error naming the column and row.
pub fn read_strobes(dir: &Path) -> anyhow::Result<StrobeTable> {
    let df = read_strobe(dir)?;
    let path = dir.join("strobe.parquet");
    let no_nulls = |n: &str, c: &Column| -> anyhow::Result<()> {
        if c.null_count() > 0 {
            let row = (0..c.len())
                .find(|&i| c.get(i).is_ok_and(|v| v.is_null()))
                .unwrap_or(0);
            bail!(
                "{}: column `{n}` row {row} is empty (null): every cell must hold a number",
                path.display()
            );
        }
        Ok(())
    };
    let f = |n: &str| -> anyhow::Result<Vec<f64>> {
        let c = df.column(n)?;
        no_nulls(n, c)?;
        let v: Vec<f64> = c
            .f64()
            .map_err(|e| anyhow::anyhow!("{}: column `{n}`: {e}", path.display()))?
            .into_no_null_iter()
            .collect();
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            bail!(
                "{}: column `{n}` row {i} is {}: every position, radius and time must be a finite number",
                path.display(),
                v[i]
            );
        }
        Ok(v)
    };
    let u = |n: &str| -> anyhow::Result<Vec<u32>> {
        let c = df.column(n)?;
        no_nulls(n, c)?;
        Ok(c.u32()
            .map_err(|e| anyhow::anyhow!("{}: column `{n}`: {e}", path.display()))?
            .into_no_null_iter()
            .collect())
    };
    let radius_m = f("radius_m")?;
    if let Some(i) = radius_m.iter().position(|r| *r <= 0.0) {
        bail!(
            "{}: column `radius_m` row {i} is {}: a radius must be > 0",
            path.display(),
            radius_m[i]
        );
    }
    Ok(StrobeTable {
        frame: u("frame")?,
        t_s: f("t_s")?,
        id: u("id")?,
        species: u("species")?,
        radius_m,
        x_m: f("x_m")?,
        y_m: f("y_m")?,
        z_m: f("z_m")?,
    })
}

/// How many box widths an unwrapped y may reach before it is taken for a corrupt value (a
/// grain diffusing at 1 m/s for a year crosses about 10¹⁰ σ; 10⁹ box widths is far past any
/// run and far under the overflow of the analyses' arithmetic).
pub const MAX_Y_BOX_WIDTHS: f64 = 1e9;

impl StrobeTable {
    /// Refuses a grain that cannot be in this box: x outside the sidewalls (0…Lx, with one
    /// diameter of slack), an unwrapped |y| over [`MAX_Y_BOX_WIDTHS`] box widths. Such a value
    /// is a corrupt file or positions in another unit (mm, σ) than metres.
    pub fn check_in_box(&self, path: &Path, lx_m: f64, ly_m: f64) -> anyhow::Result<()> {
        for i in 0..self.x_m.len() {
            let (x, y, d) = (self.x_m[i], self.y_m[i], 2.0 * self.radius_m[i]);
            if x < -d || x > lx_m + d {
                bail!(
                    "{}: column `x_m` row {i} is {x:e} m, outside the box (sidewalls at 0 and {lx_m} m): a corrupt file, or positions not in metres?",
                    path.display()
                );
            }
            if y.abs() > MAX_Y_BOX_WIDTHS * ly_m {
                bail!(
                    "{}: column `y_m` row {i} is {y:e} m, over {MAX_Y_BOX_WIDTHS:e} box widths ({ly_m} m) from the box: a corrupt file, or positions not in metres?",
                    path.display()
                );
            }
        }
        Ok(())
    }

    /// Row ranges of each strobe frame (rows come grouped by frame, in order).
    pub fn ranges(&self) -> Vec<(usize, usize)> {
        frame_ranges(&self.frame)
    }

    /// One [`Strobe`] per frame.
    pub fn strobes(&self) -> Vec<Strobe> {
        self.ranges()
            .into_iter()
            .map(|(a, b)| Strobe {
                t_s: self.t_s[a],
                x_m: self.x_m[a..b].to_vec(),
                y_m: self.y_m[a..b].to_vec(),
                z_m: self.z_m[a..b].to_vec(),
                radius_m: self.radius_m[a..b].to_vec(),
                species: self.species[a..b].to_vec(),
            })
            .collect()
    }

    /// The large grains' (species ≥ 1) trajectories.
    pub fn large_grain_tracks(&self) -> Vec<Track> {
        Track::group(
            (0..self.frame.len())
                .filter(|&i| self.species[i] >= 1)
                .map(|i| {
                    (
                        u64::from(self.id[i]),
                        u64::from(self.frame[i]),
                        self.x_m[i],
                        self.y_m[i],
                    )
                }),
        )
    }

    /// Strobe frames (the largest frame number + 1).
    pub fn frames(&self) -> usize {
        self.frame
            .iter()
            .copied()
            .max()
            .map_or(0, |m| m as usize + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_is_the_ieee_one() {
        // The check value of CRC-32/ISO-HDLC (zlib, PNG).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn a_checkpoint_reads_back_and_every_flipped_bit_is_caught() {
        let bytes = checkpoint_bytes([10, 20, 880], b"state bytes");
        assert_eq!(
            parse_checkpoint(&bytes).unwrap(),
            ([10, 20, 880], b"state bytes".to_vec())
        );
        for bit in 0..bytes.len() * 8 {
            let mut bad = bytes.clone();
            bad[bit / 8] ^= 1 << (bit % 8);
            assert!(parse_checkpoint(&bad).is_err(), "bit {bit} went unnoticed");
        }
    }
}
