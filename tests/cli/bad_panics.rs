//! Inputs that made kinkseg panic (issue "Bad input gets a clear error", class 1), each now an
//! error naming the file, the field and the value, with no panic text on stderr.

use std::path::Path;

use crate::common::{TINY_SCENE, kinkseg, poke_strobe, refused, scratch, text, tiny_run};

/// A grain 1e80 m above the layer asked for 10⁸⁴ grid rows (`capacity overflow`); 1e5 m for
/// 155 GB. Both refused before any output, naming the height and the limit.
#[test]
fn analyze_refuses_a_grain_far_above_the_layer() {
    let dir = scratch("bad-panic-tall");
    let sim = tiny_run(&dir, "sim");
    for z in [1e80, 1e5] {
        poke_strobe(&sim, "z_m", 5, z);
        let out = kinkseg(&dir, &["analyze", "sim"]);
        refused(&out, &["layer height", "at most 100000 cells"]);
        assert!(!sim.join("analysis/analysis.json").exists());
    }
}

/// A grain at y = 1e160 m made |u|² infinite and plotters spin forever after analysis.json and
/// u2_profile.csv were written with `inf`: refused before any output, naming grain and strobe.
#[test]
fn analyze_refuses_an_infinite_velocity_before_writing() {
    let dir = scratch("bad-panic-inf-u");
    let sim = tiny_run(&dir, "sim");
    poke_strobe(&sim, "y_m", 7, 1e160);
    let out = kinkseg(&dir, &["analyze", "sim"]);
    // Refused as it is read (a y over 10⁹ box widths); the flow analysis also refuses a
    // non-finite |u|² itself (analysis::flow::tests::refuses_a_velocity_that_is_not_finite).
    refused(
        &out,
        &[
            "strobe.parquet",
            "column `y_m` row 7 is 1e160 m",
            "box widths",
        ],
    );
    assert!(!sim.join("analysis").exists(), "{}", text(&out));
}

/// A NaN position in strobe.parquet was binned silently (a NaN row in u2_profile.csv).
#[test]
fn analyze_refuses_a_nan_position() {
    let dir = scratch("bad-panic-nan-x");
    let sim = tiny_run(&dir, "sim");
    poke_strobe(&sim, "x_m", 3, f64::NAN);
    let out = kinkseg(&dir, &["analyze", "sim"]);
    refused(&out, &["strobe.parquet", "column `x_m` row 3 is NaN"]);
}

/// polars' footer parser panicked on this fuzz-found file: the error is clean and the panic
/// text (and its backtrace) no longer reaches stderr.
#[test]
fn a_corrupt_parquet_footer_prints_no_panic() {
    let dir = scratch("bad-panic-footer");
    let sim = tiny_run(&dir, "sim");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/cli/fixtures/fuzz-strobe-footer-bool.parquet"),
        sim.join("strobe.parquet"),
    )
    .unwrap();
    let out = kinkseg(&dir, &["analyze", "sim"]);
    refused(&out, &["strobe.parquet"]);
    // A footer that claims more bytes than the file holds is refused before polars reads it.
    let mut bytes = std::fs::read(sim.join("strobe.parquet")).unwrap();
    let n = bytes.len();
    bytes[n - 8..n - 4].copy_from_slice(&u32::MAX.to_le_bytes());
    std::fs::write(sim.join("strobe.parquet"), &bytes).unwrap();
    let out = kinkseg(&dir, &["analyze", "sim"]);
    refused(&out, &["strobe.parquet", "footer claims 4294967295 bytes"]);
}

/// `lx_m = 1e300` divided by zero in the preparation; a box of 1e9 grains died after 2.6 GB.
#[test]
fn a_scene_too_big_to_hold_is_refused_with_its_size() {
    let dir = scratch("bad-panic-huge-scene");
    let cases = [
        ("lx_m = 1.98e-3", "lx_m = 1e300", "layer.lx_m"),
        ("lx_m = 1.98e-3", "lx_m = 1e3", "layer.lx_m"),
        ("ly_m = 0.66e-3\ndepth = 3", "ly_m = 1.0\ndepth = 200", "GB"),
    ];
    for (from, to, wanted) in cases {
        let big = if wanted == "GB" {
            TINY_SCENE
                .replace("lx_m = 1.98e-3", "lx_m = 1.0")
                .replace(from, to)
        } else {
            TINY_SCENE.replace(from, to)
        };
        assert_ne!(big, TINY_SCENE);
        std::fs::write(dir.join("big.toml"), big).unwrap();
        let out = kinkseg(&dir, &["simulate", "--scene", "big.toml", "--out", "big"]);
        refused(&out, &[wanted]);
        assert!(!dir.join("big").exists(), "{}", text(&out));
    }
}

/// One `x = 1e300` in tracks.csv indexed out of bounds; frames of 2.5, -1 or 1e11 were taken
/// (the last asked for 2.4 TB); a grain twice in one frame was accepted.
#[test]
fn track_folders_with_impossible_rows_are_refused() {
    let dir = scratch("bad-panic-tracks");
    let td = dir.join("tracks");
    std::fs::create_dir_all(&td).unwrap();
    std::fs::write(
        td.join("camera.toml"),
        "m_per_px = 1e-5\nframe_interval_s = 0.029\ndrive_frequency_hz = 69\nlayer_depth_m = 1e-3\nlarge_diameter_m = 5e-4\nheight_px = 100\n",
    )
    .unwrap();
    std::fs::write(
        td.join("kinks.csv"),
        "frame,kink,y,x\n0,0,0,50\n0,0,100,50\n1,0,0,50\n1,0,100,50\n2,0,0,50\n2,0,100,50\n",
    )
    .unwrap();
    let tracks = |rows: &str| {
        std::fs::write(
            td.join("tracks.csv"),
            format!("frame,particle,x,y,size\n{rows}"),
        )
        .unwrap();
        kinkseg(&dir, &["analyze", "tracks"])
    };
    let cases = [
        (
            "0,1,40,10,3\n1,1,1e300,10,3\n2,1,40,10,3\n",
            "from the kink",
        ),
        ("0,1,40,10,3\n2.5,1,40,10,3\n", "frame = 2.5"),
        ("0,1,40,10,3\n-1,1,40,10,3\n", "frame = -1"),
        (
            "0,1,40,10,3\n99999999999,1,40,10,3\n",
            "frame = 99999999999",
        ),
        (
            "0,1,40,10,3\n0,1,41,10,3\n",
            "particle 1 appears twice in frame 0",
        ),
        ("0,1.5,40,10,3\n", "particle = 1.5"),
    ];
    for (rows, wanted) in cases {
        let out = tracks(rows);
        refused(&out, &[wanted]);
    }
    // And a kink line in frame 4e9.
    std::fs::write(
        td.join("tracks.csv"),
        "frame,particle,x,y,size\n0,1,40,10,3\n",
    )
    .unwrap();
    std::fs::write(td.join("kinks.csv"), "frame,kink,y,x\n4e9,0,0,50\n").unwrap();
    refused(
        &kinkseg(&dir, &["analyze", "tracks"]),
        &["kinks.csv", "frame = 4000000000"],
    );
}

/// `kinkseg simulate --list | head -1` panicked on the broken pipe (exit 101): now it stops
/// quietly.
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_kinkseg"))
        .args(["simulate", "--list"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Read nothing: close the pipe at once, as `head -0` would.
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(!err.contains("panicked"), "{err}");
    assert_ne!(status.code(), Some(101), "{err}");
}

/// A PNG frame over the pixel limit is refused from its header, before 4 B a pixel are
/// allocated (a 20,000² PNG took 7.8 GB and 41 s); the flag raises the limit.
#[test]
fn a_frame_over_the_pixel_limit_is_refused_from_its_header() {
    let dir = scratch("bad-panic-big-frame");
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    image::GrayImage::new(300, 200)
        .save(frames.join("frame_00000.png"))
        .unwrap();
    let out = kinkseg(
        &dir,
        &[
            "track",
            "frames",
            "--out",
            "t",
            "--diameter",
            "9",
            "--max-frame-pixels",
            "50000",
        ],
    );
    let t = text(&out);
    assert!(!out.status.success(), "{t}");
    assert!(
        t.contains("300 × 200 = 60000 px") && t.contains("--max-frame-pixels"),
        "{t}"
    );
    assert!(!t.contains("panicked"), "{t}");
}

/// A TIFF page claiming 4294967295² px overflowed a capacity in `decode_tiff_page`; a .cine
/// header claiming 100000² px would be read frame by frame at 20 GB each. Both refused from
/// the header, with the size and the flag.
#[test]
fn tiff_and_cine_headers_over_the_pixel_limit_are_refused() {
    let dir = scratch("bad-panic-big-tiff-cine");
    // A minimal little-endian baseline TIFF: one 8-bit grey strip, its IFD claiming 2³²−1 px a side.
    let mut t = Vec::new();
    t.extend_from_slice(b"II*\0");
    t.extend_from_slice(&8u32.to_le_bytes());
    let entries: [(u16, u16, u32, u32); 8] = [
        (256, 4, 1, u32::MAX), // ImageWidth, LONG
        (257, 4, 1, u32::MAX), // ImageLength
        (258, 3, 1, 8),        // BitsPerSample
        (259, 3, 1, 1),        // Compression: none
        (262, 3, 1, 1),        // PhotometricInterpretation: black is zero
        (273, 4, 1, 200),      // StripOffsets
        (278, 4, 1, u32::MAX), // RowsPerStrip
        (279, 4, 1, 16),       // StripByteCounts
    ];
    t.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, kind, count, value) in entries {
        t.extend_from_slice(&tag.to_le_bytes());
        t.extend_from_slice(&kind.to_le_bytes());
        t.extend_from_slice(&count.to_le_bytes());
        if kind == 3 {
            t.extend_from_slice(&(value as u16).to_le_bytes());
            t.extend_from_slice(&[0, 0]);
        } else {
            t.extend_from_slice(&value.to_le_bytes());
        }
    }
    t.extend_from_slice(&0u32.to_le_bytes());
    t.resize(216, 7);
    std::fs::write(dir.join("huge.tif"), &t).unwrap();
    let out = kinkseg(&dir, &["track", "huge.tif", "--out", "t"]);
    refused(
        &out,
        &["huge.tif", "4294967295 × 4294967295", "--max-frame-pixels"],
    );
    assert!(!dir.join("t").exists());

    // A real 4 × 4 .cine whose BITMAPINFOHEADER then claims 100000 × 100000.
    use kinkseg_tracking::frame_cine::{CineWrite, write_cine};
    let cine = dir.join("huge.cine");
    write_cine(
        &cine,
        &CineWrite {
            width: 4,
            height: 4,
            bit_count: 8,
            real_bpp: 8,
            top_down: false,
            frames: &[vec![9u16; 16]],
            timestamps_s: &[1.7e9],
            exposures_s: &[1e-4],
        },
    )
    .unwrap();
    let mut b = std::fs::read(&cine).unwrap();
    let bi = u32::from_le_bytes(b[24..28].try_into().unwrap()) as usize;
    b[bi + 4..bi + 8].copy_from_slice(&100_000i32.to_le_bytes());
    b[bi + 8..bi + 12].copy_from_slice(&100_000i32.to_le_bytes());
    std::fs::write(&cine, &b).unwrap();
    let out = kinkseg(&dir, &["track", "huge.cine", "--out", "t"]);
    refused(
        &out,
        &["huge.cine", "100000 × 100000", "--max-frame-pixels"],
    );
    assert!(!dir.join("t").exists());
}
