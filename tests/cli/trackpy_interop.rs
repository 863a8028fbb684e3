//! The tracker's files in trackpy itself: `kinkseg track` on trackpy's own frames with trackpy's
//! parameters, its tracks.csv read by pandas and its tracks.parquet by pyarrow (`frame` and
//! `particle` int64, trackpy's columns, `ep` included), then `tp.compute_drift` and `tp.emsd`
//! on them against the same calls on trackpy's own trajectories of those frames. The positions
//! agree with trackpy's within 3 × 10⁻⁴ px a feature and the trajectories are the same, so the
//! drift and the MSD, means over hundreds of features, agree within 10⁻⁴ (measured: 7 × 10⁻⁷ px
//! and 5 × 10⁻⁷ relative).
//!
//! Needs a Python with trackpy 0.7 and pyarrow: `KINKSEG_TRACKPY_PYTHON` names it (`.ci/run`
//! makes one and sets it; the test then fails if it does not work); otherwise `python3` is tried,
//! and without trackpy the test says so and checks nothing (outside CI only).

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{kinkseg, scratch, text};

const CHECK: &str = r#"
import sys
import numpy as np, pandas as pd, trackpy as tp
csv_dir, pq_dir, ref_path = sys.argv[1:4]
ours = pd.read_csv(f"{csv_dir}/tracks.csv")
pq = pd.read_parquet(f"{pq_dir}/tracks.parquet")
ref = pd.read_csv(ref_path)
for name, t in (("tracks.csv", ours), ("tracks.parquet", pq)):
    for c in ("frame", "particle"):
        assert t[c].dtype == np.int64, f"{name}: {c} is {t[c].dtype}, not int64"
    missing = set(ref.columns) - set(t.columns)
    assert not missing, f"{name}: no {sorted(missing)}"
    assert t["ep"].dtype == np.float64, f"{name}: ep is {t['ep'].dtype}"
key = ["frame", "particle"]
a = ours.sort_values(key).reset_index(drop=True)
b = pq.sort_values(key).reset_index(drop=True)
assert len(a) == len(b) and (a[key].values == b[key].values).all(), "csv and parquet rows differ"
for c in ("x", "y", "mass", "ep"):
    assert np.allclose(a[c], b[c], rtol=1e-12, equal_nan=True), f"csv and parquet {c} differ"
assert len(ours) == len(ref), f"{len(ours)} rows, trackpy {len(ref)}"
d_ours, d_ref = tp.compute_drift(ours), tp.compute_drift(ref)
assert list(d_ours.index) == list(d_ref.index), "drift frames differ"
drift = float(np.abs(d_ours.values - d_ref.values).max())
m_ours = tp.emsd(ours, mpp=1.0, fps=1.0, max_lagtime=4)
m_ref = tp.emsd(ref, mpp=1.0, fps=1.0, max_lagtime=4)
msd = float((np.abs(m_ours.values - m_ref.values) / m_ref.values).max())
print(f"drift differs by {drift:.2e} px, emsd by {msd:.2e} (relative), "
      f"emsd {', '.join(f'{v:.4f}' for v in m_ours.values)} px^2")
assert drift < 1e-4, f"drift differs by {drift} px"
assert msd < 1e-4, f"emsd differs by {msd} relative"
"#;

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/trackpy-image-sequence")
}

/// The Python to use, or `None` (outside CI) where none has trackpy.
fn python() -> Option<String> {
    if let Some(p) = std::env::var_os("KINKSEG_TRACKPY_PYTHON") {
        return Some(p.to_string_lossy().into_owned());
    }
    let ok = Command::new("python3")
        .args(["-c", "import trackpy, pyarrow"])
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return Some("python3".into());
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI needs trackpy and pyarrow (set KINKSEG_TRACKPY_PYTHON, as .ci/run does)"
    );
    eprintln!("trackpy or pyarrow not installed for python3: skipping the trackpy check");
    None
}

fn track(dir: &Path, out: &Path, format: &str) {
    let o = kinkseg(
        dir,
        &[
            "track",
            data().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--refine",
            "centroid",
            "--diameter",
            "9",
            "--minmass",
            "140",
            "--invert",
            "yes",
            "--search-range",
            "5",
            "--memory",
            "2",
            "--no-predict",
            "--no-kinks",
            "--format",
            format,
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn tracks_load_in_trackpy_with_its_types_and_give_its_drift_and_msd() {
    let Some(py) = python() else { return };
    let dir = scratch("trackpy-interop");
    let (csv, pq) = (dir.join("csv"), dir.join("pq"));
    track(&dir, &csv, "csv");
    track(&dir, &pq, "parquet");
    let o = Command::new(&py)
        .arg("-c")
        .arg(CHECK)
        .arg(&csv)
        .arg(&pq)
        .arg(data().join("trackpy_link_sr5_mem2.csv"))
        .output()
        .unwrap_or_else(|e| panic!("{py}: {e}"));
    eprintln!("{}", String::from_utf8_lossy(&o.stdout));
    assert!(o.status.success(), "trackpy check failed:\n{}", text(&o));
}
