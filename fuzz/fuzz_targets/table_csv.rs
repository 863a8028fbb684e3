//! The CSV table readers on arbitrary bytes: `analyze_track::read_columns` with the column sets
//! of tracks.csv and of the tracker's and the simulator's kinks.csv, `sim_out::mean_kink_x`
//! (a simulation's kinks.csv) and the Δφ table (`t_s,dphi_rad`, also through the `table:`
//! program). The first byte picks the reader, the rest is the file. Each reads or is refused
//! with an error, never a panic; what is accepted keeps the reader's documented promise
//! (finite numbers, whole rows, times strictly increasing).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::PathBuf;

/// A folder of this process's own under the temp dir (the readers take paths).
fn scratch() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("kinkseg-fuzz-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).ok();
    dir
}

fn check_columns(cols: &[Vec<f64>], names: &[&str]) {
    assert_eq!(cols.len(), names.len());
    for c in cols {
        assert_eq!(c.len(), cols[0].len(), "ragged columns");
        assert!(c.iter().all(|v| v.is_finite()), "non-finite value accepted");
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&pick, body)) = data.split_first() else {
        return;
    };
    let dir = scratch();
    match pick % 5 {
        0 | 1 | 2 => {
            let path = dir.join("table.csv");
            if std::fs::write(&path, body).is_err() {
                return;
            }
            let names: &[&str] = match pick % 5 {
                0 => &["frame", "particle", "x", "y", "size"],
                1 => &["frame", "kink", "y", "x"],
                _ => &["frame", "kink", "y_m", "x_m"],
            };
            if let Ok(cols) = kinkseg::io::columns::read_columns(&path, names) {
                check_columns(&cols, names);
            }
        }
        3 => {
            if std::fs::write(dir.join("kinks.csv"), body).is_err() {
                return;
            }
            if let Ok(rows) = kinkseg::io::simdir::mean_kink_x(&dir) {
                for (_, t, x) in rows {
                    assert!(t.is_finite() && x.is_finite(), "non-finite kink accepted");
                }
            }
        }
        _ => {
            let path = dir.join("dphi.csv");
            if std::fs::write(&path, body).is_err() {
                return;
            }
            if let Ok((t, p)) = kinkseg_sim::drive::read_table(&path) {
                assert!(!t.is_empty() && t.len() == p.len());
                assert!(t.windows(2).all(|w| w[0] < w[1]), "times not increasing");
                assert!(t.iter().chain(&p).all(|v| v.is_finite()));
            }
            let program = format!("table:{}", path.display());
            if let Ok(prog) = kinkseg_sim::drive::DphiProgram::parse(&program, None) {
                for t in [-1.0, 0.0, 0.5, 1.0, 1e3, 1e9] {
                    let s = prog.state(t);
                    assert!(s.phi.is_finite(), "phi({t}) = {}", s.phi);
                }
            }
        }
    }
});
