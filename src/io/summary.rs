//! The typed JSON summaries (`analysis.json` of a simulation or a track folder, `compare.json`,
//! the keys of a sweep's `fit.json` that others read), read and written with serde: a missing,
//! misspelt or mistyped key is an error naming the file and the key, never a NaN; NaN is written
//! as `null` and read back as NaN.

use std::io::Write as _;
use std::path::Path;

use anyhow::Context;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::io::atomic::write_atomic;

/// Reads `path` as `T`.
pub fn read<T: DeserializeOwned>(path: &Path) -> anyhow::Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: not the summary kinkseg writes (a key missing, misspelt or of the wrong type; rerun the command that wrote it)",
            path.display()
        )
    })
}

/// Writes `value` to `path` as pretty JSON (atomically).
pub fn write<T: Serialize>(path: &Path, value: &T) -> anyhow::Result<()> {
    let json = serde_json::to_string_pretty(value)?;
    write_atomic(path, |w| Ok(w.write_all(json.as_bytes())?))
}
