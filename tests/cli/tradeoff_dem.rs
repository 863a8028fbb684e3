//! `kinkseg tradeoff dem --quick` and `kinkseg tradeoff fidelity --quick` end to end: the files,
//! the columns, and that the reference row has zero error against itself (a study whose
//! reference row does not is comparing the wrong rows). The full studies are documented
//! commands (docs/tradeoff.md), not tests.

use crate::common::{kinkseg, scratch, text};

/// The cells of one CSV line: commas inside double quotes belong to the cell (the labels
/// hold them), `""` inside quotes is a quote.
fn split_csv(line: &str) -> Vec<String> {
    let (mut cells, mut cur, mut quoted) = (Vec::new(), String::new(), false);
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => cells.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    cells.push(cur);
    cells
}

/// Header and rows of a CSV.
fn csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let body = std::fs::read_to_string(path).unwrap();
    let mut lines = body.lines();
    let head = split_csv(lines.next().unwrap());
    let rows: Vec<Vec<String>> = lines.map(split_csv).collect();
    for r in &rows {
        assert_eq!(
            r.len(),
            head.len(),
            "{}: a row of {} cells",
            path.display(),
            r.len()
        );
    }
    (head, rows)
}

fn cell(head: &[String], row: &[String], name: &str) -> f64 {
    let i = head.iter().position(|h| h == name).expect(name);
    row[i].parse().unwrap_or(f64::NAN)
}

#[test]
fn tradeoff_dem_quick_writes_its_table_and_the_reference_has_no_error() {
    let dir = scratch("tradeoff-dem-quick");
    let out = kinkseg(
        &dir,
        &["tradeoff", "dem", "--quick", "--out", "t", "--threads", "2"],
    );
    assert!(out.status.success(), "{}", text(&out));
    for f in ["dem.csv", "dem.md", "dem.png"] {
        assert!(dir.join("t").join(f).is_file(), "no {f}: {}", text(&out));
    }
    let (head, rows) = csv(&dir.join("t/dem.csv"));
    for must in [
        "t_c_tau",
        "steps_per_contact",
        "status",
        "err_e_rel",
        "max_overlap_sigma",
        "err_airborne_rel",
        "err_drift_per_zone",
        "err_zone_rel",
        "particle_steps_per_s",
        "wall_s_per_cycle",
    ] {
        assert!(head.iter().any(|h| h == must), "no column {must}: {head:?}");
    }
    assert_eq!(rows.len(), 2, "{rows:?}");
    let reference = &rows[0];
    assert_eq!(cell(&head, reference, "steps_per_contact"), 50.0);
    for e in ["err_airborne_rel", "err_drift_per_zone", "err_zone_rel"] {
        assert_eq!(cell(&head, reference, e), 0.0, "{e} of the reference");
    }
    // e is measured against its target, so not zero, but small at t_c/50.
    assert!(cell(&head, reference, "err_e_rel") < 0.02);
    assert!(cell(&head, &rows[1], "particle_steps_per_s") > 0.0);
    let md = std::fs::read_to_string(dir.join("t/dem.md")).unwrap();
    assert!(md.contains("kinkseg tradeoff dem --quick"), "{md}");
}

#[test]
fn tradeoff_fidelity_quick_writes_its_table() {
    let dir = scratch("tradeoff-fidelity-quick");
    let out = kinkseg(
        &dir,
        &[
            "tradeoff",
            "fidelity",
            "--quick",
            "--out",
            "f",
            "--threads",
            "2",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    for f in ["fidelity.csv", "fidelity.md", "fidelity.png"] {
        assert!(dir.join("f").join(f).is_file(), "no {f}: {}", text(&out));
    }
    let (head, rows) = csv(&dir.join("f/fidelity.csv"));
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert_eq!(cell(&head, &rows[0], "d_zone_rel"), 0.0);
    assert_eq!(cell(&head, &rows[0], "cost_vs_full"), 1.0);
    assert_eq!(cell(&head, &rows[1], "friction"), 0.0);
}
