//! Regressions of the table readers (`fuzz/fuzz_targets/table_csv.rs`, `strobe_parquet.rs`):
//! each input that broke a reader, refused now with an error naming the file. Fixture inputs
//! are the fuzzer's own; the CSV lines are the cases its properties were written against.

use std::path::{Path, PathBuf};

use crate::common::scratch;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/cli/fixtures")
        .join(name)
}

/// Found by `strobe_parquet` in its first seconds: a strobe.parquet whose column chunks reach
/// past the end of the file (the fuzzer erased bytes from a real one) made polars panic on a
/// slice, so `kinkseg analyze` or `render` of a folder with a cut-short file crashed.
#[test]
fn strobe_parquet_with_a_chunk_past_its_end_is_refused() {
    let dir = scratch("fuzz-strobe");
    std::fs::copy(
        fixture("fuzz-strobe-chunk-past-end.parquet"),
        dir.join("strobe.parquet"),
    )
    .unwrap();
    let e = kinkseg::io::simdir::read_strobe(&dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("strobe.parquet") && e.contains("truncated or corrupt"),
        "{e}"
    );
    // The same file cut short anywhere: an error every time, never a panic.
    let whole = std::fs::read(fixture("fuzz-strobe-chunk-past-end.parquet")).unwrap();
    for cut in [8, 100, whole.len() / 2, whole.len() - 9] {
        std::fs::write(dir.join("strobe.parquet"), &whole[..cut]).unwrap();
        assert!(
            kinkseg::io::simdir::read_strobe(&dir).is_err(),
            "cut at {cut}"
        );
    }
}

/// A simulation's kinks.csv: a cell that did not parse was dropped and the others slid into
/// its column (`0,x,1,2,3,4` read as frame 0, t 1, …), and `inf` was taken as a position.
#[test]
fn sim_kinks_csv_takes_only_whole_rows_of_finite_numbers() {
    let dir = scratch("fuzz-kinks");
    let head = "frame,t_s,kink,y_m,x_m\n";
    for bad in [
        "0,x,1,2,3,4",
        "0,0.1,0,0.001,inf",
        "0,0.1,0,NaN,0.002",
        "0,0.1,0,,0.002",
    ] {
        std::fs::write(dir.join("kinks.csv"), format!("{head}{bad}\n")).unwrap();
        let e = kinkseg::io::simdir::mean_kink_x(&dir)
            .map(|v| format!("accepted as {v:?}"))
            .unwrap_or_else(|e| e.to_string());
        assert!(e.contains("kinks.csv line 2"), "{bad}: {e}");
    }
    std::fs::write(
        dir.join("kinks.csv"),
        format!("{head}2,0.13,0,0.001,0.003\n2,0.13,0,0.002,0.005\n"),
    )
    .unwrap();
    assert_eq!(
        kinkseg::io::simdir::mean_kink_x(&dir).unwrap(),
        vec![(2, 0.13, 0.004)]
    );
}

/// Found by `strobe_parquet` in fork mode: a footer whose thrift statistics hold a byte where a
/// bool belongs made polars-parquet panic while reading the metadata ("thrift bool field"); the
/// reader's panics now end as an error naming the file.
#[test]
fn strobe_parquet_with_a_corrupt_footer_is_refused() {
    let dir = scratch("fuzz-strobe-footer");
    std::fs::copy(
        fixture("fuzz-strobe-footer-bool.parquet"),
        dir.join("strobe.parquet"),
    )
    .unwrap();
    let e = kinkseg::io::simdir::read_strobe(&dir)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("strobe.parquet") && e.contains("corrupt Parquet"),
        "{e}"
    );
}
