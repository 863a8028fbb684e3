//! Known-answer checks of the DEM engine (docs/engine.md, "Validation", issue 3), as library functions returning
//! table rows (check, expected, measured, tolerance, verdict), so that `kinkseg validate` and
//! `cargo test` run the same code.
//!
//! | module | checks |
//! |---|---|
//! | [`collisions`] | binary head-on e and t_c, e(v) rule, grain-plate and grain-wall, mixtures (glass-bronze), oblique wall impact, sliding to rolling |
//! | [`energy`] | e = 1, μ = 0 box under gravity: energy conserved, no drift |
//! | [`plate`] | lift-off phase, completely inelastic ball, thin layer f vs f/2 |
//! | [`determinism`] | bit-identical for 1 and 3 threads, and on a rerun |
//!
//! All in reduced units; the driven checks take f = 70 Hz, σ = 165 µm for the SI drive.

pub mod collisions;
pub mod determinism;
pub mod energy;
pub mod plate;

use nalgebra::Vector3;

use crate::dem::{CoeffTable, DemError, Material, Particles, Plate, Species, World, WorldConfig};

/// Whether a row passed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Within tolerance.
    Pass,
    /// Outside tolerance.
    Fail,
    /// Reported only (no tolerance applies).
    Info,
}

impl Verdict {
    /// `pass`, `FAIL`, `info`.
    pub fn word(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "FAIL",
            Verdict::Info => "info",
        }
    }
}

/// One row of the validation table.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// What is checked.
    pub check: String,
    /// The known answer.
    pub expected: String,
    /// What the engine gave.
    pub measured: String,
    /// The tolerance applied.
    pub tolerance: String,
    /// The verdict.
    pub verdict: Verdict,
}

impl Row {
    /// A row comparing `measured` to `expected` with relative tolerance `rel`.
    pub fn relative(check: impl Into<String>, expected: f64, measured: f64, rel: f64) -> Row {
        let ok = ((measured - expected) / expected).abs() <= rel && measured.is_finite();
        Row {
            check: check.into(),
            expected: format!("{expected:.4}"),
            measured: format!("{measured:.4}"),
            tolerance: format!("{:.2} %", rel * 100.0),
            verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        }
    }

    /// A row comparing `measured` to `expected` with absolute tolerance `abs` (unit in `unit`).
    pub fn absolute(
        check: impl Into<String>,
        expected: f64,
        measured: f64,
        abs: f64,
        unit: &str,
    ) -> Row {
        let ok = (measured - expected).abs() <= abs && measured.is_finite();
        Row {
            check: check.into(),
            expected: format!("{expected:.4}{unit}"),
            measured: format!("{measured:.4}{unit}"),
            tolerance: format!("± {abs}{unit}"),
            verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        }
    }

    /// A row with free-form texts and a given pass/fail.
    pub fn text(check: &str, expected: &str, measured: String, tolerance: &str, ok: bool) -> Row {
        Row {
            check: check.into(),
            expected: expected.into(),
            measured,
            tolerance: tolerance.into(),
            verdict: if ok { Verdict::Pass } else { Verdict::Fail },
        }
    }

    /// A row for an engine error: the check fails with the error as its measurement.
    pub fn error(check: &str, err: &DemError) -> Row {
        Row::text(check, "a run", format!("error: {err}"), "-", false)
    }
}

/// A group of checks: its name and the function producing its rows.
pub struct Group {
    /// Name shown while it runs.
    pub name: &'static str,
    /// Produces the rows; `quick` selects the subset.
    pub run: fn(quick: bool) -> Vec<Row>,
}

/// Every group, in table order.
pub const GROUPS: [Group; 10] = [
    Group {
        name: "binary head-on",
        run: collisions::head_on,
    },
    Group {
        name: "e(v) rule",
        run: collisions::velocity_dependent,
    },
    Group {
        name: "grain-plate and grain-wall",
        run: collisions::walls,
    },
    Group {
        name: "mixture",
        run: collisions::mixture,
    },
    Group {
        name: "oblique wall impact",
        run: collisions::oblique,
    },
    Group {
        name: "sliding to rolling",
        run: collisions::sliding_to_rolling,
    },
    Group {
        name: "energy conservation",
        run: energy::energy_conservation,
    },
    Group {
        name: "lift-off and inelastic ball",
        run: plate::ball_on_plate,
    },
    Group {
        name: "thin layer f vs f/2",
        run: plate::thin_layer,
    },
    Group {
        name: "thread-count determinism",
        run: determinism::thread_count,
    },
];

/// Runs every group (the subset with `quick`), calling `progress(name)` before each.
pub fn run_all(quick: bool, mut progress: impl FnMut(&str)) -> Vec<Row> {
    let mut rows = Vec::new();
    for g in &GROUPS {
        progress(g.name);
        rows.extend((g.run)(quick));
    }
    rows
}

/// The table as aligned text, a header line first.
pub fn format_table(rows: &[Row]) -> String {
    let head = ["check", "expected", "measured", "tolerance", "pass"];
    let cells: Vec<[&str; 5]> = rows
        .iter()
        .map(|r| {
            [
                r.check.as_str(),
                r.expected.as_str(),
                r.measured.as_str(),
                r.tolerance.as_str(),
                r.verdict.word(),
            ]
        })
        .collect();
    let mut width = head.map(|h| h.chars().count());
    for c in &cells {
        for k in 0..5 {
            width[k] = width[k].max(c[k].chars().count());
        }
    }
    let line = |c: &[&str; 5]| -> String {
        let mut s = String::new();
        for k in 0..5 {
            let pad = width[k] - c[k].chars().count();
            s.push_str(c[k]);
            if k < 4 {
                s.push_str(&" ".repeat(pad + 2));
            }
        }
        s.trim_end().to_string() + "\n"
    };
    let mut out = line(&head);
    for c in &cells {
        out.push_str(&line(c));
    }
    out
}

/// A small laboratory: one material for grains and walls, a plate, optional sidewalls.
#[derive(Debug, Clone)]
pub(crate) struct Lab {
    pub material: Material,
    pub dt: f64,
    pub gravity: f64,
    pub plate: Plate,
    pub sidewalls: Option<f64>,
    pub ly: f64,
}

impl Lab {
    /// Free space: no gravity, no walls, t_c/50.
    pub fn free(material: Material) -> Lab {
        Lab {
            dt: material.t_c / 50.0,
            material,
            gravity: 0.0,
            plate: Plate::None,
            sidewalls: None,
            ly: 10.0,
        }
    }

    /// A world of unit grains at the given (position, velocity), on a 1-thread pool's
    /// caller (tiny worlds gain nothing from threads).
    pub fn world(&self, grains: &[(Vector3<f64>, Vector3<f64>)]) -> Result<World, DemError> {
        let species = vec![Species::UNIT];
        let mut p = Particles::new();
        for (x, v) in grains {
            p.push(&Species::UNIT, 0, *x, *v);
        }
        let coeffs = CoeffTable::uniform(&species, &self.material);
        let config = WorldConfig {
            dt: self.dt,
            gravity: self.gravity,
            ly: self.ly,
            sidewalls: self.sidewalls,
            ..WorldConfig::DEFAULT
        };
        World::new(p, species, coeffs, config, self.plate.clone())
    }
}

/// The rms of each component of `d` over its entries (for checks pooled over seeds).
pub(crate) fn rms_pairs(d: &[(f64, f64)]) -> (f64, f64) {
    let n = d.len() as f64;
    let (a, b) = d
        .iter()
        .fold((0.0, 0.0), |(a, b), x| (a + x.0 * x.0, b + x.1 * x.1));
    ((a / n).sqrt(), (b / n).sqrt())
}

/// Runs `f` on a private pool of `threads` threads.
pub(crate) fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a rayon pool")
        .install(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Prints the quick table: `cargo test -p kinkseg-sim -- --ignored --nocapture print_quick_table`.
    #[test]
    #[ignore]
    fn print_quick_table() {
        let only = std::env::var("KINKSEG_VALIDATE_GROUP").unwrap_or_default();
        let quick = std::env::var("KINKSEG_VALIDATE_FULL").is_err();
        for g in &GROUPS {
            if only.is_empty() || g.name.contains(only.as_str()) {
                let t0 = std::time::Instant::now();
                let rows = (g.run)(quick);
                print!("{}", format_table(&rows));
                println!("[{}: {:.1} s]", g.name, t0.elapsed().as_secs_f64());
            }
        }
    }

    #[test]
    fn table_is_aligned_and_marks_failures() {
        let rows = vec![
            Row::relative("a", 1.0, 1.001, 0.01),
            Row::relative("longer check", 1.0, 1.1, 0.01),
        ];
        let t = format_table(&rows);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 3);
        assert!(lines[0].starts_with("check") && lines[0].ends_with("pass"));
        assert!(lines[1].ends_with("pass") && lines[2].ends_with("FAIL"));
        // Columns start at the same offsets.
        assert_eq!(lines[0].find("expected"), lines[1].find("1.0000"));
    }
}
