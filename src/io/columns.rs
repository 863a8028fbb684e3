//! The one CSV reader of the project: a file with a header row, read as named columns of finite
//! numbers (tracks.csv, kinks.csv, truth_*.csv, features.csv, series.csv). Errors name the
//! file, the line and the column.

use std::path::Path;

use anyhow::Context;

/// A CSV with a header, as named columns of numbers; errors name the file, line and column.
pub fn read_columns(path: &Path, names: &[&str]) -> anyhow::Result<Vec<Vec<f64>>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let head: Vec<&str> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(str::trim)
        .collect();
    let idx: Vec<usize> = names
        .iter()
        .map(|n| {
            head.iter().position(|h| h == n).with_context(|| {
                format!(
                    "{}: no column `{n}` (columns: {})",
                    path.display(),
                    head.join(", ")
                )
            })
        })
        .collect::<anyhow::Result<_>>()?;
    let mut cols = vec![Vec::new(); names.len()];
    for (ln, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        for (c, &i) in idx.iter().enumerate() {
            let v: f64 = cells
                .get(i)
                .and_then(|s| s.trim().parse().ok())
                .filter(|v: &f64| v.is_finite())
                .with_context(|| {
                    format!(
                        "{} line {}: column `{}` is `{}`, not a finite number",
                        path.display(),
                        ln + 2,
                        names[c],
                        cells.get(i).unwrap_or(&"")
                    )
                })?;
            cols[c].push(v);
        }
    }
    Ok(cols)
}
