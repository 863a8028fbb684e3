//! `centroid` mode against trackpy 0.7 on real microscope frames
//! (`data/trackpy-image-sequence/`, trackpy's own test images): with trackpy's
//! parameters (diameter 9, minmass 140, invert) the features must match trackpy's answers
//! (count within 1 %, matched positions within 0.05 px) and linking with search range 5,
//! memory 2 must give the same trajectories.

use std::collections::BTreeMap;
use std::path::PathBuf;

use kinkseg_tracking::link::{LinkParams, Linker};
use kinkseg_tracking::locate::{LocateParams, locate};
use kinkseg_tracking::{FrameReader, InputOptions};

fn data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../data/trackpy-image-sequence")
}

/// Rows of a trackpy CSV as maps column → value.
fn read_csv(name: &str) -> Vec<BTreeMap<String, f64>> {
    let text = std::fs::read_to_string(data().join(name)).expect("trackpy answers in data/");
    let mut lines = text.lines();
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_lowercase())
        .collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            head.iter()
                .cloned()
                .zip(l.split(',').map(|v| v.trim().parse::<f64>().unwrap()))
                .collect()
        })
        .collect()
}

struct Found {
    frame: Vec<usize>,
    y: Vec<f64>,
    x: Vec<f64>,
    mass: Vec<f64>,
    size: Vec<f64>,
    raw_mass: Vec<f64>,
    ep: Vec<f64>,
}

fn run_locate() -> Found {
    let mut reader = FrameReader::open(data().to_str().unwrap(), &InputOptions::default()).unwrap();
    let p = LocateParams::trackpy(9.0, 140.0, true);
    let mut out = Found {
        frame: vec![],
        y: vec![],
        x: vec![],
        mass: vec![],
        size: vec![],
        raw_mass: vec![],
        ep: vec![],
    };
    loop {
        let batch = reader.next_batch(8);
        if batch.is_empty() {
            break;
        }
        for fr in batch {
            let f = fr.result.unwrap();
            let feats = locate(&f, &p);
            out.frame
                .extend(std::iter::repeat_n(fr.number, feats.len()));
            out.y.extend(feats.y);
            out.x.extend(feats.x);
            out.mass.extend(feats.mass);
            out.size.extend(feats.size);
            out.raw_mass.extend(feats.raw_mass);
            out.ep.extend(feats.ep);
        }
    }
    out
}

#[test]
fn centroid_matches_trackpy_locate() {
    let truth = read_csv("trackpy_locate_d9_mm140_invert.csv");
    let ours = run_locate();
    let mut worst = 0.0f64;
    let mut worst_mass = 0.0f64;
    let mut worst_ep = 0.0f64;
    for frame in 0..5 {
        let t: Vec<&BTreeMap<String, f64>> = truth
            .iter()
            .filter(|r| r["frame"] as usize == frame)
            .collect();
        let o: Vec<usize> = (0..ours.frame.len())
            .filter(|&i| ours.frame[i] == frame)
            .collect();
        let (nt, no) = (t.len() as f64, o.len() as f64);
        assert!(
            (nt - no).abs() <= 0.01 * nt,
            "frame {frame}: trackpy {nt} features, ours {no}"
        );
        let mut matched = 0;
        for r in &t {
            let best = o
                .iter()
                .map(|&i| {
                    (
                        (ours.y[i] - r["y"]).powi(2) + (ours.x[i] - r["x"]).powi(2),
                        i,
                    )
                })
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .unwrap();
            if best.0.sqrt() < 1.0 {
                matched += 1;
                worst = worst.max(best.0.sqrt());
                let i = best.1;
                worst_mass = worst_mass.max((ours.mass[i] - r["mass"]).abs() / r["mass"]);
                assert!(
                    (ours.raw_mass[i] - r["raw_mass"]).abs() < 1e-6 * r["raw_mass"].max(1.0),
                    "raw_mass"
                );
                // trackpy's static error: the same background, noise and corrected mass
                // (uncertainty.rs); 1e-3 relative leaves room for the masks moved by the
                // positions' 3e-4 px differences (measured 4.6e-4).
                worst_ep = worst_ep.max((ours.ep[i] - r["ep"]).abs() / r["ep"]);
                assert!(
                    (ours.size[i] - r["size"]).abs() < 0.05,
                    "size {} vs {}",
                    ours.size[i],
                    r["size"]
                );
            }
        }
        assert!(
            matched as f64 >= 0.99 * nt,
            "frame {frame}: matched {matched} of {nt}"
        );
    }
    eprintln!(
        "worst matched position difference {worst:.2e} px, worst relative mass difference {worst_mass:.2e}, worst relative ep difference {worst_ep:.2e}"
    );
    assert!(
        worst_ep <= 1e-3,
        "ep differs from trackpy's by up to {worst_ep:.2e} (relative)"
    );
    assert!(worst <= 0.05, "positions differ by up to {worst} px");
}

#[test]
fn linking_matches_trackpy_trajectories() {
    let truth = read_csv("trackpy_link_sr5_mem2.csv");
    // Link trackpy's own features, so that the comparison is of the linker alone.
    let mut linker = Linker::new(LinkParams {
        search_range: 5.0,
        memory: 2,
        predict: false,
        max_subnet: 300,
        period_y: None,
        gap_close: 0,
    });
    let mut ours: Vec<(usize, u64, u64, usize)> = Vec::new(); // frame, y bits, x bits, particle
    for frame in 0..5 {
        let rows: Vec<&BTreeMap<String, f64>> = truth
            .iter()
            .filter(|r| r["frame"] as usize == frame)
            .collect();
        let y: Vec<f64> = rows.iter().map(|r| r["y"]).collect();
        let x: Vec<f64> = rows.iter().map(|r| r["x"]).collect();
        let ids = linker.push(frame, &y, &x);
        for (k, id) in ids.into_iter().enumerate() {
            ours.push((frame, y[k].to_bits(), x[k].to_bits(), id));
        }
    }
    // Same partition of features into trajectories: compare the sets of member lists.
    let group = |it: Vec<(usize, u64, u64, usize)>| {
        let mut m: BTreeMap<usize, Vec<(usize, u64, u64)>> = BTreeMap::new();
        for (f, y, x, p) in it {
            m.entry(p).or_default().push((f, y, x));
        }
        let mut v: Vec<Vec<(usize, u64, u64)>> = m.into_values().collect();
        v.iter_mut().for_each(|t| t.sort());
        v.sort();
        v
    };
    let theirs: Vec<(usize, u64, u64, usize)> = truth
        .iter()
        .map(|r| {
            (
                r["frame"] as usize,
                r["y"].to_bits(),
                r["x"].to_bits(),
                r["particle"] as usize,
            )
        })
        .collect();
    let (a, b) = (group(ours), group(theirs));
    assert_eq!(b.len(), 379, "trackpy's answer has 379 trajectories");
    assert_eq!(a.len(), b.len(), "number of trajectories");
    assert!(a == b, "trajectories differ");
}
