//! `kinkseg tradeoff track --quick` and `kinkseg tradeoff kinematic --quick`: the files, their
//! columns, and the physical relations each table must obey.

use crate::common::{kinkseg, scratch, text};

/// A CSV with plain cells (or quoted ones without quotes inside) as header and rows of strings.
fn csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let split = |l: &str| -> Vec<String> {
        let (mut cells, mut cur, mut quoted) = (Vec::new(), String::new(), false);
        for ch in l.chars() {
            match ch {
                '"' => quoted = !quoted,
                ',' if !quoted => cells.push(std::mem::take(&mut cur)),
                c => cur.push(c),
            }
        }
        cells.push(cur);
        cells
    };
    let mut lines = t.lines();
    let head = split(lines.next().unwrap());
    (head, lines.map(split).collect())
}

fn num(row: &[String], head: &[String], col: &str) -> f64 {
    let i = head
        .iter()
        .position(|h| h == col)
        .unwrap_or_else(|| panic!("no column {col}"));
    row[i].parse().unwrap_or(f64::NAN)
}

#[test]
fn tradeoff_track_quick_writes_the_table_and_the_bound_holds() {
    let dir = scratch("tradeoff-track");
    let out = kinkseg(&dir, &["tradeoff", "track", "--quick", "--out", "t"]);
    assert!(out.status.success(), "{}", text(&out));
    for f in ["track.csv", "track.md", "track.png"] {
        assert!(
            dir.join("t").join(f).exists(),
            "missing {f}\n{}",
            text(&out)
        );
    }
    let (head, rows) = csv(&dir.join("t/track.csv"));
    for c in [
        "px_per_sigma",
        "blur_px",
        "noise_rel",
        "method",
        "rms_px",
        "crlb_px",
        "rms_over_crlb",
        "raft_recall",
        "locate_fps",
        "locate_link_fps",
    ] {
        assert!(head.iter().any(|h| h == c), "no column {c}: {head:?}");
    }
    let mi = head.iter().position(|h| h == "method").unwrap();
    // 1 scale × 1 blur × 2 noise levels × 3 methods.
    assert_eq!(rows.len(), 6, "{rows:?}");
    let md = std::fs::read_to_string(dir.join("t/track.md")).unwrap();
    assert!(
        md.contains("kinkseg tradeoff track --quick"),
        "provenance: {md}"
    );
    for method in ["centroid", "radial", "fit"] {
        let r: Vec<&Vec<String>> = rows.iter().filter(|r| r[mi] == method).collect();
        assert_eq!(r.len(), 2, "{method}");
        let (quiet, noisy) = (r[0], r[1]);
        assert_eq!(num(quiet, &head, "noise_rel"), 0.0);
        assert!(num(noisy, &head, "noise_rel") > 0.0);
        // No estimator beats the Cramér–Rao bound (0.9: the bound's own sampling over grains).
        let ratio = num(noisy, &head, "rms_over_crlb");
        assert!(ratio >= 0.9, "{method}: RMS / CRLB = {ratio} at 30 % noise");
        // The bound scales as the noise's standard deviation, rounding's 1/12 ADU² included:
        // the same grains at both levels, so the ratio is exact.
        let s = num(noisy, &head, "noise_adu");
        let want = ((s * s + 1.0 / 12.0) / (1.0 / 12.0)).sqrt();
        let got = num(noisy, &head, "crlb_px") / num(quiet, &head, "crlb_px");
        assert!(
            (got / want - 1.0).abs() < 1e-3,
            "{method}: CRLB ratio {got} vs {want}"
        );
        assert!(num(noisy, &head, "locate_fps") > 0.0);
    }
    // The layer's texture, not the noise, limits the error (docs/tradeoff.md): more noise may not raise
    // it, but the fit must stay far above the bound and find every isolated grain.
    let fit: Vec<&Vec<String>> = rows.iter().filter(|r| r[mi] == "fit").collect();
    assert!(num(fit[1], &head, "recall") > 0.9);
    assert!(num(fit[1], &head, "rms_px") < 0.6 * num(fit[1], &head, "px_per_sigma"));
}

#[test]
fn tradeoff_kinematic_quick_compares_dem_and_kinematic_frames() {
    let dir = scratch("tradeoff-kinematic");
    let out = kinkseg(&dir, &["tradeoff", "kinematic", "--quick", "--out", "k"]);
    assert!(out.status.success(), "{}", text(&out));
    for f in [
        "kinematic.csv",
        "kinematic.md",
        "kinematic.png",
        "kinematic-scene.toml",
        "dem/frames/truth_particles.csv",
        "kinematic/tracks/features.csv",
    ] {
        assert!(
            dir.join("k").join(f).exists(),
            "missing {f}\n{}",
            text(&out)
        );
    }
    let (head, rows) = csv(&dir.join("k/kinematic.csv"));
    assert_eq!(head, ["quantity", "unit", "dem", "kinematic"]);
    let get = |q: &str| -> (f64, f64) {
        let r = rows
            .iter()
            .find(|r| r[0].starts_with(q))
            .unwrap_or_else(|| panic!("no row {q}: {rows:?}"));
        (num(r, &head, "dem"), num(r, &head, "kinematic"))
    };
    assert_eq!(get("frames").0, get("frames").1);
    // Strobed once per period T, the DEM layer's f/2 domains swap brightness every frame; the
    // kinematic layer holds one landing phase.
    let flips = get("domain contrast changes sign");
    assert!(flips.0 > 0.5 && flips.1 == 0.0, "{flips:?}");
    let vis = get("visible part of their disk");
    assert!(
        vis.0 > 0.0 && vis.0 <= 1.0 && vis.1 > 0.9 && vis.1 <= 1.0,
        "{vis:?}"
    );
    let recall = get("grains: recall");
    assert!(recall.1 > 0.9, "{recall:?}");
}
