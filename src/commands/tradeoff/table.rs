//! A study's table: named columns with units, rows of numbers or words, written as CSV (for
//! pandas) and Markdown (for docs/tradeoff.md) side by side, atomically; and the plot of error
//! against cost that every study draws.

use std::io::Write as _;
use std::path::Path;

use crate::io::atomic::write_atomic;
use crate::report::xyplot::{Chart, Mark, PALETTE, Series, chart};

/// One cell.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number, printed with the column's significant digits.
    Num(f64),
    /// A word (e.g. `refused`, a method name).
    Text(String),
}

impl From<f64> for Cell {
    fn from(v: f64) -> Self {
        Cell::Num(v)
    }
}

impl From<&str> for Cell {
    fn from(v: &str) -> Self {
        Cell::Text(v.to_string())
    }
}

impl From<String> for Cell {
    fn from(v: String) -> Self {
        Cell::Text(v)
    }
}

/// A table: column names (with units, e.g. `dt_tau`, `err_e_rel`), rows, and a provenance line
/// (the command and the machine) written above the Markdown table and as a `#` comment-free
/// sidecar so the CSV stays plain.
#[derive(Debug, Clone, Default)]
pub struct Table {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows, each as long as `columns`.
    pub rows: Vec<Vec<Cell>>,
    /// Where the numbers come from: the command line, the date, the machine.
    pub provenance: String,
}

impl Table {
    /// An empty table with these columns.
    pub fn new(columns: &[&str], provenance: &str) -> Self {
        Self {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
            provenance: provenance.to_string(),
        }
    }

    /// Appends a row; panics if its length differs from the columns' (a programming error).
    pub fn push(&mut self, row: Vec<Cell>) {
        assert_eq!(row.len(), self.columns.len(), "row length != column count");
        self.rows.push(row);
    }

    /// The numbers of one column (words and missing columns give nothing).
    pub fn column(&self, name: &str) -> Vec<Option<f64>> {
        let Some(i) = self.columns.iter().position(|c| c == name) else {
            return Vec::new();
        };
        self.rows
            .iter()
            .map(|r| match r[i] {
                Cell::Num(v) => Some(v),
                Cell::Text(_) => None,
            })
            .collect()
    }

    /// The CSV text (header line, then rows; numbers in full precision).
    pub fn to_csv(&self) -> String {
        let mut s = self.columns.join(",");
        s.push('\n');
        for r in &self.rows {
            let cells: Vec<String> = r
                .iter()
                .map(|c| match c {
                    Cell::Num(v) => format!("{v}"),
                    Cell::Text(t) if t.contains([',', '"', '\n']) => {
                        format!("\"{}\"", t.replace('"', "\"\""))
                    }
                    Cell::Text(t) => t.clone(),
                })
                .collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// The Markdown text: provenance line, then a pipe table with 4 significant digits.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        if !self.provenance.is_empty() {
            s.push_str(&format!("<!-- {} -->\n", self.provenance));
        }
        s.push_str(&format!("| {} |\n", self.columns.join(" | ")));
        s.push_str(&format!(
            "|{}\n",
            self.columns.iter().map(|_| "---|").collect::<String>()
        ));
        for r in &self.rows {
            let cells: Vec<String> = r
                .iter()
                .map(|c| match c {
                    Cell::Num(v) => sig4(*v),
                    Cell::Text(t) => t.replace('|', "\\|"),
                })
                .collect();
            s.push_str(&format!("| {} |\n", cells.join(" | ")));
        }
        s
    }

    /// Writes `DIR/STEM.csv` and `DIR/STEM.md`, each atomically.
    pub fn write(&self, dir: &Path, stem: &str) -> anyhow::Result<()> {
        std::fs::create_dir_all(dir)?;
        let csv = self.to_csv();
        write_atomic(&dir.join(format!("{stem}.csv")), |w| {
            Ok(w.write_all(csv.as_bytes())?)
        })?;
        let md = self.to_markdown();
        write_atomic(&dir.join(format!("{stem}.md")), |w| {
            Ok(w.write_all(md.as_bytes())?)
        })
    }
}

/// A number with 4 significant digits, plain for 1e-3 ≤ |v| < 1e5, scientific otherwise.
pub fn sig4(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// The provenance line of a study's table: the command, the date (UTC), kinkseg's version and
/// git hash, the machine (cores, CPU), the 1-minute load average before and after, and the
/// wall time.
pub fn provenance(command: &str, load_before: &str, wall_s: f64) -> String {
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    format!(
        "`{command}`, {} UTC, kinkseg {} (git {}), {cores} cores ({cpu}), load average {load_before} before and {} after, wall {wall_s:.0} s",
        utc_now(),
        env!("CARGO_PKG_VERSION"),
        env!("KINKSEG_GIT_HASH"),
        load_average()
    )
}

/// The 1-minute load average (from /proc/loadavg), or `unknown`.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|t| t.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "unknown".into())
}

/// Now as `YYYY-MM-DD HH:MM` (UTC) from the system clock ([`crate::io::outdir::utc_now`] to the
/// minute).
pub fn utc_now() -> String {
    let full = crate::io::outdir::utc_now(); // YYYY-MM-DDTHH:MM:SSZ
    format!("{} {}", &full[..10], &full[11..16])
}

/// The plot every study draws: one series per group (e.g. per t_c, per method), error on y
/// against cost on x, log–log. `points` are (group, cost, error); groups keep their first-seen
/// order and take the palette's colours in turn.
pub fn error_cost_plot(
    path: &Path,
    title: &str,
    cost_label: &str,
    error_label: &str,
    points: &[(String, f64, f64)],
) -> anyhow::Result<()> {
    let mut groups: Vec<String> = Vec::new();
    for (g, _, _) in points {
        if !groups.contains(g) {
            groups.push(g.clone());
        }
    }
    let series = groups
        .iter()
        .enumerate()
        .map(|(i, g)| {
            let pts: Vec<(f64, f64)> = points
                .iter()
                .filter(|p| &p.0 == g && p.1 > 0.0 && p.2 > 0.0)
                .map(|p| (p.1, p.2))
                .collect();
            Series::xy(g, pts, PALETTE[i % PALETTE.len()], Mark::Dots)
        })
        .collect();
    chart(
        path,
        &Chart {
            title: title.into(),
            x_label: cost_label.into(),
            y_label: error_label.into(),
            series,
            guides: Vec::new(),
            log: true,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_and_markdown_hold_the_same_rows() {
        let mut t = Table::new(&["dt_tau", "method"], "test");
        t.push(vec![Cell::Num(0.000125), "fit, refined".into()]);
        t.push(vec![Cell::Num(12345.678), "refused".into()]);
        assert_eq!(
            t.to_csv(),
            "dt_tau,method\n0.000125,\"fit, refined\"\n12345.678,refused\n"
        );
        let md = t.to_markdown();
        assert!(md.contains("| 1.250e-4 | fit, refined |"), "{md}");
        assert!(md.contains("| 12346 | refused |"), "{md}");
        assert_eq!(t.column("dt_tau"), vec![Some(0.000125), Some(12345.678)]);
    }

    #[test]
    fn sig4_keeps_four_digits() {
        assert_eq!(sig4(0.012345), "0.01235");
        assert_eq!(sig4(1.0), "1.000");
        assert_eq!(sig4(-250.0), "-250.0");
        assert_eq!(sig4(1e-6), "1.000e-6");
    }
}
