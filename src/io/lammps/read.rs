//! Reading what a LAMMPS run wrote: `dump custom` snapshots (streamed a snapshot at a time),
//! `fix ave/time` and `fix ave/chunk` files. Errors name the file, the line and what was
//! expected.

use std::io::BufRead;
use std::path::{Path, PathBuf};

/// Why a LAMMPS file cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file cannot be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A line that is not what the format has there.
    #[error("{path}, line {line}: {what}")]
    Format {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What was wrong, and what was expected.
        what: String,
    },
}

fn open(path: &Path) -> Result<std::io::BufReader<std::fs::File>, ReadError> {
    std::fs::File::open(path)
        .map(std::io::BufReader::new)
        .map_err(|source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        })
}

/// Lines of a file with their 1-based numbers.
struct Lines {
    path: PathBuf,
    inner: std::io::Lines<std::io::BufReader<std::fs::File>>,
    number: usize,
}

impl Lines {
    fn new(path: &Path) -> Result<Self, ReadError> {
        Ok(Self {
            path: path.to_path_buf(),
            inner: open(path)?.lines(),
            number: 0,
        })
    }

    fn next_line(&mut self) -> Result<Option<String>, ReadError> {
        match self.inner.next() {
            None => Ok(None),
            Some(Ok(l)) => {
                self.number += 1;
                Ok(Some(l))
            }
            Some(Err(source)) => Err(ReadError::Io {
                path: self.path.clone(),
                source,
            }),
        }
    }

    fn fail(&self, what: impl Into<String>) -> ReadError {
        ReadError::Format {
            path: self.path.clone(),
            line: self.number,
            what: what.into(),
        }
    }

    /// The next line, which must be there.
    fn expect(&mut self, what: &str) -> Result<String, ReadError> {
        self.next_line()?
            .ok_or_else(|| self.fail(format!("the file ends where {what} was expected")))
    }

    fn numbers(&self, line: &str, n: usize, what: &str) -> Result<Vec<f64>, ReadError> {
        let v: Result<Vec<f64>, _> = line.split_whitespace().map(str::parse::<f64>).collect();
        match v {
            Ok(v) if v.len() == n && v.iter().all(|x| x.is_finite()) => Ok(v),
            Ok(v) if v.len() != n => {
                Err(self.fail(format!("{} values where {what} has {n}: `{line}`", v.len())))
            }
            _ => Err(self.fail(format!(
                "not {n} finite numbers ({what}): `{}`",
                line.trim()
            ))),
        }
    }
}

/// A `fix ave/time` file: its title lines (`#`) and one row of numbers per output step
/// (the step first).
#[derive(Debug, Clone, PartialEq)]
pub struct AveTime {
    /// The comment lines at the top, without their `#`.
    pub titles: Vec<String>,
    /// Rows: step, then the values.
    pub rows: Vec<Vec<f64>>,
}

/// Reads a `fix ave/time` file of `columns` values a row (besides the step).
pub fn read_ave_time(path: &Path, columns: usize) -> Result<AveTime, ReadError> {
    let mut lines = Lines::new(path)?;
    let mut out = AveTime {
        titles: Vec::new(),
        rows: Vec::new(),
    };
    while let Some(l) = lines.next_line()? {
        if let Some(t) = l.trim_start().strip_prefix('#') {
            out.titles.push(t.trim().to_string());
            continue;
        }
        if l.trim().is_empty() {
            continue;
        }
        out.rows
            .push(lines.numbers(&l, columns + 1, "a row of step and values")?);
    }
    Ok(out)
}

/// One output of a `fix ave/chunk` file: the step and, per chunk, (coord1, coord2, count, value).
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkBlock {
    /// The step.
    pub step: u64,
    /// Per chunk: the bin's centre (x, y), its atom count, its averaged value.
    pub chunks: Vec<[f64; 4]>,
}

/// Reads a `fix ave/chunk` file of 2-d bins with one value, calling `each` per output step;
/// returns the title lines.
pub fn read_ave_chunk(
    path: &Path,
    mut each: impl FnMut(ChunkBlock) -> Result<(), ReadError>,
) -> Result<Vec<String>, ReadError> {
    let mut lines = Lines::new(path)?;
    let mut titles = Vec::new();
    while let Some(l) = lines.next_line()? {
        if let Some(t) = l.trim_start().strip_prefix('#') {
            titles.push(t.trim().to_string());
            continue;
        }
        if l.trim().is_empty() {
            continue;
        }
        let head = lines.numbers(&l, 3, "a block's header (step, chunks, total count)")?;
        let n = head[1] as usize;
        let mut chunks = Vec::with_capacity(n);
        for _ in 0..n {
            let row = lines.expect("a chunk's row")?;
            let v = lines.numbers(&row, 5, "a chunk's row (chunk, x, y, count, value)")?;
            chunks.push([v[1], v[2], v[3], v[4]]);
        }
        each(ChunkBlock {
            step: head[0] as u64,
            chunks,
        })?;
    }
    Ok(titles)
}

/// One `dump custom` snapshot: the step, the box, and the columns by name.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// The step.
    pub step: u64,
    /// Box bounds [lo, hi] along x, y, z.
    pub bounds: [[f64; 2]; 3],
    /// Column names (`ITEM: ATOMS` line).
    pub columns: Vec<String>,
    /// Rows, one per atom, in the file's order.
    pub rows: Vec<Vec<f64>>,
    /// `ITEM: TIME` (`dump_modify time yes`), in the run's time unit.
    pub time: Option<f64>,
    /// `ITEM: UNITS` (`dump_modify units yes`): the run's `units` style.
    pub units: Option<String>,
}

impl Snapshot {
    /// The index of column `name`, if the dump has it.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}

/// Reads a `dump custom` text file snapshot by snapshot, calling `each` with each.
pub fn read_dump(
    path: &Path,
    mut each: impl FnMut(Snapshot) -> Result<(), ReadError>,
) -> Result<(), ReadError> {
    let mut lines = Lines::new(path)?;
    let (mut time, mut units) = (None, None);
    while let Some(l) = lines.next_line()? {
        if l.trim().is_empty() {
            continue;
        }
        // `dump_modify units yes` and `time yes` put these before the step.
        if l.trim() == "ITEM: UNITS" {
            units = Some(lines.expect("the units style")?.trim().to_string());
            continue;
        }
        if l.trim() == "ITEM: TIME" {
            let t = lines.expect("the time")?;
            time = Some(lines.numbers(&t, 1, "the time")?[0]);
            continue;
        }
        if l.trim() != "ITEM: TIMESTEP" {
            return Err(lines.fail(format!(
                "`{}` where a snapshot starts (`ITEM: TIMESTEP`): not a text `dump custom` file",
                l.trim()
            )));
        }
        let step = lines.expect("the step")?;
        let step = step
            .trim()
            .parse::<u64>()
            .map_err(|_| lines.fail(format!("`{step}` is not a step number")))?;
        let item = lines.expect("`ITEM: NUMBER OF ATOMS`")?;
        if item.trim() != "ITEM: NUMBER OF ATOMS" {
            return Err(lines.fail(format!("`{item}` where `ITEM: NUMBER OF ATOMS` belongs")));
        }
        let n = lines.expect("the number of atoms")?;
        let n = n
            .trim()
            .parse::<usize>()
            .map_err(|_| lines.fail(format!("`{n}` is not a number of atoms")))?;
        let item = lines.expect("`ITEM: BOX BOUNDS`")?;
        if !item.starts_with("ITEM: BOX BOUNDS") {
            return Err(lines.fail(format!("`{item}` where `ITEM: BOX BOUNDS` belongs")));
        }
        if item.contains("xy") {
            return Err(lines.fail("a triclinic box (xy xz yz): only orthogonal boxes are read"));
        }
        let mut bounds = [[0.0; 2]; 3];
        for b in &mut bounds {
            let l = lines.expect("a box bound line")?;
            let v = lines.numbers(&l, 2, "a box bound (lo hi)")?;
            *b = [v[0], v[1]];
        }
        let item = lines.expect("`ITEM: ATOMS`")?;
        let Some(names) = item.strip_prefix("ITEM: ATOMS") else {
            return Err(lines.fail(format!("`{item}` where `ITEM: ATOMS ...` belongs")));
        };
        let columns: Vec<String> = names.split_whitespace().map(String::from).collect();
        let mut rows = Vec::with_capacity(n);
        for _ in 0..n {
            let l = lines.expect("an atom's row")?;
            rows.push(lines.numbers(&l, columns.len(), "an atom's row")?);
        }
        each(Snapshot {
            step,
            bounds,
            columns,
            rows,
            time: time.take(),
            units: units.take(),
        })?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file in this test process's own scratch folder (removed with the guard).
    fn write(name: &str, text: &str) -> (Scratch, PathBuf) {
        let d = std::env::temp_dir().join(format!("kinkseg-lmpread-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        (Scratch(d), p)
    }

    struct Scratch(PathBuf);

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    #[test]
    fn a_dump_of_two_snapshots() {
        let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff pp fm\n0 10\n0 5\n-1 20\nITEM: ATOMS id type x y z\n1 1 0.5 1 2\n2 1 1.5 1 2\n\
                    ITEM: TIMESTEP\n100\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff pp fm\n0 10\n0 5\n-1 20\nITEM: ATOMS id type x y z\n1 1 0.6 1 2\n2 1 1.6 1 2.5\n";
        let (_d, p) = write("a.dump", text);
        let mut got = Vec::new();
        read_dump(&p, |s| {
            got.push(s);
            Ok(())
        })
        .unwrap();
        assert_eq!(got.len(), 2);
        assert_eq!(got[1].step, 100);
        assert_eq!(got[1].column("z"), Some(4));
        assert_eq!(got[1].rows[1][4], 2.5);
        assert_eq!(got[0].bounds[2], [-1.0, 20.0]);
    }

    #[test]
    fn a_cut_dump_names_its_line() {
        let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff pp fm\n0 10\n0 5\n-1 20\nITEM: ATOMS id type x y z\n1 1 0.5 1 2\n";
        let (_d, p) = write("cut.dump", text);
        let e = read_dump(&p, |_| Ok(())).unwrap_err().to_string();
        assert!(e.contains("cut.dump, line 10"), "{e}");
        assert!(e.contains("an atom's row"), "{e}");
    }

    #[test]
    fn ave_time_and_ave_chunk() {
        let (_d, p) = write(
            "s.txt",
            "# kinkseg deck 0badcafe\n# TimeStep v_t v_zp\n0 1.5 0.1\n10 1.6 0.2\n",
        );
        let a = read_ave_time(&p, 2).unwrap();
        assert_eq!(a.titles[0], "kinkseg deck 0badcafe");
        assert_eq!(a.rows[1], vec![10.0, 1.6, 0.2]);
        let (_d2, p2) = write(
            "h.txt",
            "# kinkseg deck 0badcafe\n# Timestep Number-of-chunks Total-count\n# Chunk Coord1 Coord2 Ncount z\n0 2 3\n  1 0.5 1 2 3.25\n  2 1.5 1 1 3.5\n10 2 3\n  1 0.5 1 0 0\n  2 1.5 1 3 3.0\n",
        );
        let mut blocks = Vec::new();
        let titles = read_ave_chunk(&p2, |b| {
            blocks.push(b);
            Ok(())
        })
        .unwrap();
        assert_eq!(titles.len(), 3);
        assert_eq!(blocks.len(), 2);
        assert_eq!(blocks[1].step, 10);
        assert_eq!(blocks[1].chunks[1], [1.5, 1.0, 3.0, 3.0]);
        let e = read_ave_time(&p2, 2).unwrap_err().to_string();
        assert!(e.contains("h.txt, line 5"), "{e}");
    }
}
