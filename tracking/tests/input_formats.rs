//! Every input format round-trips raw counts and frame numbers: PNG and TIFF (8/16-bit, grey
//! and RGB with a channel), folders and globs in natural order, multi-page TIFF, a synthetic
//! Phantom `.cine` (12 bits in 16, bottom-up rows, time stamps), video through `ffmpeg` when
//! installed (else the clear error), `--frames` selections, and the errors that name the frame.

use std::path::{Path, PathBuf};

use kinkseg_tracking::frame_cine::{CineWrite, write_cine};
use kinkseg_tracking::{FrameReader, FrameSelection, InputOptions, TrackError};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("kinkseg-input-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A W×H pattern with distinct values per frame, `max` the full scale.
fn pattern(w: usize, h: usize, k: usize, max: u32) -> Vec<u16> {
    (0..w * h)
        .map(|i| (((i * 7 + k * 1311 + (i / w) * 3) as u32) % (max + 1)) as u16)
        .collect()
}

fn read_all(
    input: &str,
    opts: &InputOptions,
) -> Vec<(usize, Result<kinkseg_tracking::Frame, TrackError>)> {
    let mut r = FrameReader::open(input, opts).unwrap();
    let mut out = Vec::new();
    loop {
        let b = r.next_batch(3);
        if b.is_empty() {
            break;
        }
        out.extend(b.into_iter().map(|f| (f.number, f.result)));
    }
    out
}

const W: usize = 23;
const H: usize = 11;

fn save_png8(path: &Path, v: &[u16]) {
    let buf: Vec<u8> = v.iter().map(|&x| x as u8).collect();
    image::GrayImage::from_raw(W as u32, H as u32, buf)
        .unwrap()
        .save(path)
        .unwrap();
}

#[test]
fn png_folder_8_and_16_bit_natural_order() {
    let d = scratch("png");
    // Names whose natural order differs from plain order: 2 before 10.
    for (k, name) in [(0, "f_1.png"), (1, "f_2.png"), (2, "f_10.png")] {
        save_png8(&d.join(name), &pattern(W, H, k, 255));
    }
    let got = read_all(d.to_str().unwrap(), &InputOptions::default());
    assert_eq!(got.len(), 3);
    for (k, (n, f)) in got.into_iter().enumerate() {
        let f = f.unwrap();
        assert_eq!(
            (n, f.number, f.width, f.height, f.max_value),
            (k, k, W, H, 255.0)
        );
        assert_eq!(
            f.pixels,
            pattern(W, H, k, 255)
                .iter()
                .map(|&v| v as f32)
                .collect::<Vec<_>>()
        );
    }
    let d16 = scratch("png16");
    for k in 0..2 {
        let v = pattern(W, H, k, 65535);
        image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(W as u32, H as u32, v)
            .unwrap()
            .save(d16.join(format!("a{k:03}.png")))
            .unwrap();
    }
    // A glob, and a selection that keeps the original number.
    let glob = d16.join("a*.png");
    let opts = InputOptions {
        selection: FrameSelection::parse("1:").unwrap(),
        ..Default::default()
    };
    let got = read_all(glob.to_str().unwrap(), &opts);
    assert_eq!(got.len(), 1);
    let f = got.into_iter().next().unwrap().1.unwrap();
    assert_eq!((f.number, f.max_value), (1, 65535.0));
    assert_eq!(
        f.pixels,
        pattern(W, H, 1, 65535)
            .iter()
            .map(|&v| v as f32)
            .collect::<Vec<_>>()
    );
}

#[test]
fn rgb_needs_a_channel() {
    let d = scratch("rgb");
    let v = pattern(W, H, 0, 255);
    let rgb: Vec<u8> = v
        .iter()
        .flat_map(|&x| [x as u8, 255 - x as u8, (x / 2) as u8])
        .collect();
    image::RgbImage::from_raw(W as u32, H as u32, rgb)
        .unwrap()
        .save(d.join("c.png"))
        .unwrap();
    let got = read_all(d.to_str().unwrap(), &InputOptions::default());
    let err = got[0].1.as_ref().unwrap_err().to_string();
    assert!(
        err.contains("--channel") && err.contains("frame 0"),
        "{err}"
    );
    let green = read_all(
        d.to_str().unwrap(),
        &InputOptions {
            channel: Some(1),
            ..Default::default()
        },
    );
    let f = green[0].1.as_ref().unwrap();
    assert_eq!(
        f.pixels,
        v.iter().map(|&x| (255 - x) as f32).collect::<Vec<_>>()
    );
}

#[test]
fn multi_page_and_single_tiff() {
    let d = scratch("tiff");
    let path = d.join("stack.tif");
    {
        let file = std::fs::File::create(&path).unwrap();
        let mut enc = tiff::encoder::TiffEncoder::new(file).unwrap();
        for k in 0..5 {
            enc.write_image::<tiff::encoder::colortype::Gray16>(
                W as u32,
                H as u32,
                &pattern(W, H, k, 65535),
            )
            .unwrap();
        }
    }
    let opts = InputOptions {
        selection: FrameSelection::parse("1:5:2").unwrap(),
        ..Default::default()
    };
    let got = read_all(path.to_str().unwrap(), &opts);
    assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), vec![1, 3]);
    for (n, f) in got {
        assert_eq!(
            f.unwrap().pixels,
            pattern(W, H, n, 65535)
                .iter()
                .map(|&v| v as f32)
                .collect::<Vec<_>>()
        );
    }
    // 8-bit single-page TIFFs in a folder.
    let d8 = scratch("tiff8");
    for k in 0..2 {
        let v: Vec<u8> = pattern(W, H, k, 255).iter().map(|&x| x as u8).collect();
        image::GrayImage::from_raw(W as u32, H as u32, v)
            .unwrap()
            .save(d8.join(format!("t{k}.tif")))
            .unwrap();
    }
    let got = read_all(d8.to_str().unwrap(), &InputOptions::default());
    assert_eq!(got.len(), 2);
    assert_eq!(
        got[1].1.as_ref().unwrap().pixels,
        pattern(W, H, 1, 255)
            .iter()
            .map(|&v| v as f32)
            .collect::<Vec<_>>()
    );
}

#[test]
fn cine_round_trip_with_timestamps() {
    let d = scratch("cine");
    for (bits, real, top_down) in [(16u16, 12u32, false), (8, 8, true)] {
        let max = (1u32 << real) - 1;
        let frames: Vec<Vec<u16>> = (0..4).map(|k| pattern(W, H, k, max)).collect();
        let ts: Vec<f64> = (0..4)
            .map(|k| 1_700_000_000.0 + 0.25 + k as f64 * 1e-3)
            .collect();
        let ex: Vec<f64> = vec![20e-6; 4];
        let path = d.join(format!("m{bits}.cine"));
        write_cine(
            &path,
            &CineWrite {
                width: W,
                height: H,
                bit_count: bits,
                real_bpp: real,
                top_down,
                frames: &frames,
                timestamps_s: &ts,
                exposures_s: &ex,
            },
        )
        .unwrap();
        let got = read_all(path.to_str().unwrap(), &InputOptions::default());
        assert_eq!(got.len(), 4);
        for (n, f) in got {
            let f = f.unwrap();
            assert_eq!(f.max_value, max as f32);
            assert_eq!(
                f.pixels,
                frames[n].iter().map(|&v| v as f32).collect::<Vec<_>>(),
                "cine {bits}-bit frame {n}"
            );
            assert!((f.time_s.unwrap() - ts[n]).abs() < 1e-6, "time stamp");
            assert!((f.exposure_s.unwrap() - 20e-6).abs() < 1e-9, "exposure");
        }
    }
    // A truncated file: the error names the frame.
    let full = std::fs::read(d.join("m16.cine")).unwrap();
    let cut = d.join("cut.cine");
    std::fs::write(&cut, &full[..full.len() - 10]).unwrap();
    let got = read_all(cut.to_str().unwrap(), &InputOptions::default());
    assert!(got[..3].iter().all(|g| g.1.is_ok()));
    let err = got[3].1.as_ref().unwrap_err().to_string();
    assert!(
        err.contains("frame 3") && err.contains("truncated"),
        "{err}"
    );
}

#[test]
fn size_mismatch_and_unreadable_frames_are_named() {
    let d = scratch("bad");
    save_png8(&d.join("a0.png"), &pattern(W, H, 0, 255));
    image::GrayImage::new(W as u32 + 1, H as u32)
        .save(d.join("a1.png"))
        .unwrap();
    std::fs::write(d.join("a2.png"), b"not a png").unwrap();
    let got = read_all(d.to_str().unwrap(), &InputOptions::default());
    let e1 = got[1].1.as_ref().unwrap_err().to_string();
    assert!(e1.contains("frame 1") && e1.contains("24×11"), "{e1}");
    let e2 = got[2].1.as_ref().unwrap_err().to_string();
    assert!(e2.contains("frame 2") && e2.contains("a2.png"), "{e2}");
}

#[test]
fn video_through_ffmpeg_or_a_clear_error() {
    let d = scratch("video");
    if kinkseg_tracking::frame_video::have_program("ffmpeg") {
        // Write 3 PNG frames and encode them losslessly, then read them back.
        for k in 0..3 {
            save_png8(
                &d.join(format!("v{k}.png")),
                &pattern(W + 1, H + 1, k, 255)[..W * H],
            );
        }
        let out = d.join("v.mkv");
        let ok = std::process::Command::new("ffmpeg")
            .args(["-v", "error", "-y", "-i"])
            .arg(d.join("v%d.png"))
            .args(["-c:v", "ffv1", "-pix_fmt", "gray"])
            .arg(&out)
            .status()
            .unwrap()
            .success();
        assert!(ok);
        let got = read_all(out.to_str().unwrap(), &InputOptions::default());
        assert_eq!(got.len(), 3);
        for (n, f) in got {
            let v: Vec<f32> = pattern(W + 1, H + 1, n, 255)[..W * H]
                .iter()
                .map(|&x| x as u8 as f32)
                .collect();
            assert_eq!(f.unwrap().pixels, v);
        }
    } else {
        let path = d.join("clip.mp4");
        std::fs::write(&path, b"x").unwrap();
        let err = FrameReader::open(path.to_str().unwrap(), &InputOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("ffmpeg") && err.contains("apt-get install ffmpeg"),
            "{err}"
        );
    }
}

#[test]
fn frame_selection_grammar() {
    let s = FrameSelection::parse("10:20:5").unwrap();
    assert_eq!(s.numbers(100), vec![10, 15]);
    assert_eq!(
        FrameSelection::parse(":3").unwrap().numbers(10),
        vec![0, 1, 2]
    );
    assert_eq!(FrameSelection::parse("7").unwrap().numbers(10), vec![7]);
    for bad in ["a:b", "5:2", "1:2:0", "1:2:3:4"] {
        let e = FrameSelection::parse(bad).unwrap_err().to_string();
        assert!(e.contains("--frames"), "{bad}: {e}");
    }
}
