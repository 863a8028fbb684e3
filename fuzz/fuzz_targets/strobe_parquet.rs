//! `sim_out::read_strobe` on arbitrary bytes as `strobe.parquet`, then the column reads its
//! callers make (analyze, render, compare: `f64`/`u32` columns by name) and the per-frame row
//! ranges. Each step reads or is refused with an error, never a panic or a huge allocation.
//!
//! `read_strobe` turns a panic inside polars into an error (`catch_unwind`); libfuzzer-sys's
//! panic hook would abort on it before it unwinds, so the default hook is put back once: a
//! panic that escapes `read_strobe` still reaches libfuzzer-sys's own catch and is a crash.
#![no_main]
use libfuzzer_sys::fuzz_target;

static DEFAULT_HOOK: std::sync::Once = std::sync::Once::new();

fuzz_target!(|data: &[u8]| {
    DEFAULT_HOOK.call_once(|| drop(std::panic::take_hook()));
    let dir = std::env::temp_dir().join(format!("kinkseg-fuzz-pq-{}", std::process::id()));
    std::fs::create_dir_all(&dir).ok();
    if std::fs::write(dir.join("strobe.parquet"), data).is_err() {
        return;
    }
    let Ok(df) = kinkseg::io::simdir::read_strobe(&dir) else {
        return;
    };
    let f64s = |n: &str| -> Option<Vec<f64>> {
        Some(df.column(n).ok()?.f64().ok()?.into_no_null_iter().collect())
    };
    let u32s = |n: &str| -> Option<Vec<u32>> {
        Some(df.column(n).ok()?.u32().ok()?.into_no_null_iter().collect())
    };
    for n in [
        "t_s", "radius_m", "x_m", "y_m", "z_m", "vx_m_s", "vy_m_s", "vz_m_s",
    ] {
        let _ = f64s(n);
    }
    for n in ["id", "species"] {
        let _ = u32s(n);
    }
    if let Some(frame) = u32s("frame") {
        let ranges = kinkseg::io::simdir::frame_ranges(&frame);
        assert_eq!(ranges.iter().map(|r| r.1 - r.0).sum::<usize>(), frame.len());
    }
});
