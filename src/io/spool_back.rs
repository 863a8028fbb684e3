//! A finished run's `strobe.parquet` written back as its spool, byte for byte what the run
//! spooled, so that `simulate --resume SIMDIR --cycles C` can extend a finished run: the runner
//! appends to the spool and finishing converts the whole spool into a new strobe.parquet.
//!
//! Every column of the spool is a little-endian f64; the parquet holds `frame`, `id` and
//! `species` as u32, which were whole numbers below 2³² when spooled, so the round trip is
//! exact.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use anyhow::{Context, bail};
use polars::prelude::DataType;

use crate::io::atomic::{finish_atomic, temp_path};
use crate::io::simdir::{SPOOL, STROBE_COLUMNS, STROBE_ROW_BYTES, read_strobe};

/// Writes `dir/strobe.spool` (atomically) from `dir/strobe.parquet`, checking that it holds
/// `rows` rows (the checkpoint's record); returns the spool's length in bytes.
pub fn spool_from_strobe(dir: &Path, rows: u64) -> anyhow::Result<u64> {
    let df = read_strobe(dir)?;
    let path = dir.join("strobe.parquet");
    if df.height() as u64 != rows {
        bail!(
            "{}: {} rows, but the checkpoint records {rows}: the folder was changed; nothing was touched",
            path.display(),
            df.height()
        );
    }
    let mut columns: Vec<Vec<f64>> = Vec::with_capacity(STROBE_COLUMNS.len());
    for name in STROBE_COLUMNS {
        let col = df
            .column(name)?
            .cast(&DataType::Float64)
            .map_err(|e| anyhow::anyhow!("{}: column `{name}`: {e}", path.display()))?;
        let values: Vec<f64> = col.f64()?.iter().map(|v| v.unwrap_or(f64::NAN)).collect();
        if let Some(r) = values.iter().position(|v| v.is_nan()) {
            bail!(
                "{}: column `{name}` has no value in row {r}: not a file `simulate` wrote",
                path.display()
            );
        }
        columns.push(values);
    }
    let spool = dir.join(SPOOL);
    let tmp = temp_path(&spool);
    let file = File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let mut w = BufWriter::new(file);
    for r in 0..df.height() {
        for c in &columns {
            w.write_all(&c[r].to_le_bytes())?;
        }
    }
    w.into_inner()
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", tmp.display()))?
        .sync_all()?;
    finish_atomic(&tmp, &spool)?;
    Ok(rows * STROBE_ROW_BYTES)
}
