//! The LAMMPS bridge end to end: a small kinked scene exported, run by LAMMPS on two MPI
//! ranks, imported, analysed and rendered; the imported folder holds the files and columns of
//! a `simulate` folder of the same scene, on the same clock. Needs `lmp` and `mpirun`
//! (Debian's `lammps` and `openmpi-bin`, which `.ci/run` installs).

use std::path::Path;
use std::process::Command;

use polars::prelude::*;

use crate::common::{kinkseg, scratch, text};

const TINY_KINK: &str = include_str!("../../data/fixtures/tiny-kink-scene.toml");

/// Runs the deck in `deck` with `mpirun -np ranks` (as root: the flags Open MPI needs).
pub fn run_lammps(deck: &Path, ranks: usize) {
    let status = Command::new("mpirun")
        .args(["--allow-run-as-root", "--oversubscribe", "-np"])
        .arg(ranks.to_string())
        .args(["lmp", "-in", "in.kinkseg", "-screen", "none", "-nocite"])
        .current_dir(deck)
        .status()
        .expect("mpirun and lmp on PATH: install Debian's lammps and openmpi-bin (.ci/run does)");
    let log = std::fs::read_to_string(deck.join("log.lammps")).unwrap_or_default();
    assert!(status.success(), "LAMMPS failed:\n{log}");
}

fn strobe(dir: &Path) -> DataFrame {
    let f = std::fs::File::open(dir.join("strobe.parquet")).unwrap();
    ParquetReader::new(f).finish().unwrap()
}

fn header(path: &Path) -> String {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string()
}

fn column(df: &DataFrame, name: &str) -> Vec<f64> {
    df.column(name)
        .unwrap()
        .cast(&DataType::Float64)
        .unwrap()
        .f64()
        .unwrap()
        .into_no_null_iter()
        .collect()
}

/// Mean kink x (m) of each frame of kinks.csv.
fn kink_x(dir: &Path) -> Vec<(u64, f64)> {
    let text = std::fs::read_to_string(dir.join("kinks.csv")).unwrap();
    let mut out: Vec<(u64, f64, usize)> = Vec::new();
    for l in text.lines().skip(1) {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let frame = v[0] as u64;
        match out.last_mut() {
            Some(last) if last.0 == frame => {
                last.1 += v[4];
                last.2 += 1;
            }
            _ => out.push((frame, v[4], 1)),
        }
    }
    out.into_iter().map(|(f, s, n)| (f, s / n as f64)).collect()
}

#[test]
fn export_run_on_two_ranks_import_analyse_render() {
    let dir = scratch("lammps-bridge");
    std::fs::write(dir.join("tiny.toml"), TINY_KINK).unwrap();
    let out = kinkseg(
        &dir,
        &[
            "export",
            "lammps",
            "--scene",
            "tiny.toml",
            "--out",
            "deck",
            "--cycles",
            "3",
            "--threads",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    for f in [
        "data.lmp",
        "in.kinkseg",
        "deck.toml",
        "scene.toml",
        "README.md",
        "run.sbatch",
    ] {
        assert!(dir.join("deck").join(f).is_file(), "deck/{f}");
    }
    let readme = std::fs::read_to_string(dir.join("deck/README.md")).unwrap();
    assert!(readme.contains("e = 0.7"), "{readme}");
    assert!(readme.contains("mpirun -np"), "{readme}");
    // Importing before LAMMPS ran says what to do.
    let early = kinkseg(&dir, &["import", "lammps", "deck", "--out", "early"]);
    assert!(!early.status.success());
    assert!(text(&early).contains("run LAMMPS in"), "{}", text(&early));
    assert!(
        !dir.join("early").exists(),
        "a refused import makes no folder"
    );

    run_lammps(&dir.join("deck"), 2);
    let out = kinkseg(&dir, &["import", "lammps", "deck", "--out", "imported"]);
    assert!(out.status.success(), "{}", text(&out));

    // The same scene by kinkseg's own engine, for the file contract and the clock.
    let out = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "tiny.toml",
            "--out",
            "native",
            "--cycles",
            "3",
            "--threads",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let (imp, nat) = (dir.join("imported"), dir.join("native"));
    for f in ["series.csv", "kinks.csv"] {
        assert_eq!(header(&imp.join(f)), header(&nat.join(f)), "{f}");
    }
    let (si, sn) = (strobe(&imp), strobe(&nat));
    assert_eq!(
        si.schema(),
        sn.schema(),
        "strobe.parquet's columns and types"
    );
    assert_eq!(
        si.height(),
        sn.height(),
        "strobe rows: same grains, same strobes"
    );
    // The strobe instants agree to a step of either engine (the deck's step is ≤ kinkseg's).
    let (ti, tn) = (column(&si, "t_s"), column(&sn, "t_s"));
    let dt_s = 4.1e-5 / 20.0;
    for (a, b) in ti.iter().zip(&tn) {
        assert!((a - b).abs() <= dt_s, "strobe t {a} vs {b}");
    }
    // The first sample is the prepared state itself: the same plate and centre of mass.
    let first = |d: &Path| -> Vec<f64> {
        std::fs::read_to_string(d.join("series.csv"))
            .unwrap()
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect()
    };
    let (fi, fn_) = (first(&imp), first(&nat));
    for k in 0..4 {
        assert!(
            (fi[k] - fn_[k]).abs() <= 1e-12 * fn_[k].abs().max(1e-9),
            "series column {k}: {} vs {}",
            fi[k],
            fn_[k]
        );
    }
    // The kink is found by the same detector in both, within a grain diameter at its first frame.
    let (ki, kn) = (kink_x(&imp), kink_x(&nat));
    assert!(!ki.is_empty() && !kn.is_empty(), "kinks: {ki:?} / {kn:?}");
    assert_eq!(ki[0].0, kn[0].0, "the first frame with a kink line");
    assert!(
        (ki[0].1 - kn[0].1).abs() < 165e-6,
        "kink x {} vs {} m",
        ki[0].1,
        kn[0].1
    );
    let run = std::fs::read_to_string(imp.join("run.toml")).unwrap();
    assert!(
        run.contains("source = \"lammps\"") && run.contains("threads = 2"),
        "{run}"
    );

    // analyze and render take it as any simulation folder.
    let out = kinkseg(&dir, &["analyze", "imported"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(imp.join("analysis/analysis.json").is_file());
    let out = kinkseg(&dir, &["render", "imported", "--out", "frames"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(dir.join("frames/camera.toml").is_file());

    // The deck's strobe.dump read as a plain dump of someone's own run: the same grains.
    let deck: toml::Table =
        toml::from_str(&std::fs::read_to_string(dir.join("deck/deck.toml")).unwrap()).unwrap();
    let num = |k: &str| deck[k].as_float().unwrap();
    let origin = format!("{:e}", num("t0_tau") * num("tau_s"));
    let step = format!("{:e}", num("dt_tau"));
    let plain = |scene: &str, out: &str| {
        kinkseg(
            &dir,
            &[
                "import",
                "lammps",
                "--dump",
                "deck/strobe.dump",
                "--scene",
                scene,
                "--units",
                "lj",
                "--timestep",
                &step,
                "--time-origin-s",
                &origin,
                "--out",
                out,
            ],
        )
    };
    let out = plain("tiny.toml", "plain");
    assert!(out.status.success(), "{}", text(&out));
    let sp = strobe(&dir.join("plain"));
    assert_eq!(sp.height(), si.height());
    for c in ["x_m", "y_m", "z_m", "vz_m_s", "t_s"] {
        assert_eq!(column(&sp, c), column(&si, c), "{c}");
    }
    let out = kinkseg(&dir, &["analyze", "plain"]);
    assert!(out.status.success(), "{}", text(&out));
    // The drive from a `kinkseg drive` sidecar instead of the scene's: the same drive here.
    let out = kinkseg(
        &dir,
        &[
            "drive",
            "--freq",
            "69",
            "--a-max-g",
            "5.2",
            "--sub-ratio",
            "0",
            "--duration",
            "0.1",
            "--out",
            "drive.wav",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let out = kinkseg(
        &dir,
        &[
            "import",
            "lammps",
            "--dump",
            "deck/strobe.dump",
            "--scene",
            "tiny.toml",
            "--drive",
            "drive.toml",
            "--units",
            "lj",
            "--timestep",
            &step,
            "--time-origin-s",
            &origin,
            "--out",
            "plain-drive",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(
        std::fs::read(dir.join("plain-drive/series.csv")).unwrap(),
        std::fs::read(dir.join("plain/series.csv")).unwrap()
    );
    // The wrong scene for the dump: its box is refused, named.
    let out = plain("bench-layer", "plain-wrong");
    assert!(!out.status.success());
    assert!(text(&out).contains("box x [0"), "{}", text(&out));
    assert!(!dir.join("plain-wrong").exists());

    // Outputs of another deck are refused by their title, naming the file.
    let out = kinkseg(
        &dir,
        &[
            "export",
            "lammps",
            "--scene",
            "tiny.toml",
            "--out",
            "other",
            "--cycles",
            "2",
            "--threads",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    for f in ["series.txt", "height.txt", "strobe.dump", "log.lammps"] {
        std::fs::copy(dir.join("deck").join(f), dir.join("other").join(f)).unwrap();
    }
    let out = kinkseg(&dir, &["import", "lammps", "other", "--out", "wrong"]);
    assert!(!out.status.success());
    let t = text(&out);
    assert!(
        t.contains("series.txt") && t.contains("another deck"),
        "{t}"
    );
    assert!(!dir.join("wrong").exists());
}

#[test]
fn a_lattice_deck_settles_drives_and_seeds_its_own_kink() {
    // `--start lattice`: data.lmp holds kinkseg's packed grains at rest; LAMMPS settles them,
    // drives them into the f/2 state and seeds the kink (for scenes too large to prepare here).
    let dir = scratch("lammps-lattice");
    std::fs::write(dir.join("tiny.toml"), TINY_KINK).unwrap();
    let out = kinkseg(
        &dir,
        &[
            "export",
            "lammps",
            "--scene",
            "tiny.toml",
            "--out",
            "deck",
            "--start",
            "lattice",
            "--cycles",
            "3",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let script = std::fs::read_to_string(dir.join("deck/in.kinkseg")).unwrap();
    assert!(
        script.contains("fix             settled all halt"),
        "{script}"
    );
    assert!(script.contains("delete_atoms    overlap"), "{script}");
    run_lammps(&dir.join("deck"), 2);
    let out = kinkseg(&dir, &["import", "lammps", "deck", "--out", "imported"]);
    assert!(out.status.success(), "{}", text(&out));
    // The tiny scene's kink is seeded at the centre, x = 16 σ = 2.64 mm: the detector finds it
    // there within Lx/8 (kinkseg's own preparation check).
    let k = kink_x(&dir.join("imported"));
    assert!(!k.is_empty(), "no kink line in the lattice deck's run");
    for (frame, x) in &k {
        assert!(
            (x - 2.64e-3).abs() <= 5.28e-3 / 8.0,
            "frame {frame}: kink at {x} m"
        );
    }
}

/// The drive as the deck writes it, evaluated by LAMMPS itself at instants t, for a scene with
/// `dphi` (and r = 0.1, so that Δφ shows in z).
fn lammps_plate(dphi: &str, times: &[f64]) -> (kinkseg_sim::drive::PlateDrive, Vec<(f64, f64)>) {
    let text = TINY_KINK.replace(
        "a_max_g = 5.2",
        &format!("a_max_g = 5.2\nsub_ratio = 0.1\ndphi = \"{dphi}\""),
    );
    let scene = kinkseg_sim::scene::SceneFile::from_toml(&text)
        .unwrap()
        .resolve()
        .unwrap();
    let mut script = String::from("units lj\n");
    script.push_str(&kinkseg::io::lammps::deck::physics(&scene, 1e-3, 0.0).unwrap());
    // Keep the variables; t becomes a loop over the instants (in τ).
    let script: String = script
        .lines()
        .filter(|l| !l.starts_with("pair_coeff") && !l.starts_with("timestep"))
        .filter(|l| !l.starts_with("variable        t equal"))
        .map(|l| format!("{l}\n"))
        .collect();
    let tau = scene.scales.tau_s();
    let list: Vec<String> = times.iter().map(|t| format!("{:e}", t / tau)).collect();
    let script = format!(
        "variable t index {}\n{script}label loop\nprint \"PLATE ${{t}} ${{dphi}} ${{zp}}\"\nnext t\njump SELF loop\n",
        list.join(" ")
    );
    let dir = scratch(&format!(
        "lammps-drive-{}",
        dphi.replace([':', ',', '/', '.'], "_")
    ));
    std::fs::write(dir.join("in.drive"), script).unwrap();
    let out = Command::new("lmp")
        .args(["-in", "in.drive", "-log", "none", "-nocite"])
        .current_dir(&dir)
        .output()
        .expect("lmp on PATH");
    let so = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{so}");
    let sigma = scene.scales.sigma_m;
    let got = so
        .lines()
        .filter_map(|l| l.strip_prefix("PLATE "))
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            (v[1], v[2] * sigma)
        })
        .collect();
    (scene.drive, got)
}

#[test]
fn the_decks_drive_is_kinksegs_drive() {
    // Δφ(t) and z(t) evaluated by LAMMPS from the deck's variables against kinkseg's own
    // PlateDrive, for each program kind (a table tabulated as clamped linear pieces).
    let dir = scratch("lammps-drive-table");
    let table = dir.join("dphi.csv");
    std::fs::write(
        &table,
        "t_s,dphi_rad\n0.01,0\n0.02,1.5\n0.035,-0.5\n0.05,2\n",
    )
    .unwrap();
    let programs = [
        "const:1.2".to_string(),
        "step:0.02,3.14159,0.01".to_string(),
        "sine:2,3".to_string(),
        format!("table:{}", table.display()),
    ];
    let times: Vec<f64> = (0..61).map(|k| k as f64 * 1e-3).collect();
    for p in &programs {
        // kinkseg's side: the scene's own PlateDrive, the one the engine moves the plate by.
        let (drive, got) = lammps_plate(p, &times);
        assert_eq!(got.len(), times.len(), "{p}: {got:?}");
        for (t, (dphi, z)) in times.iter().zip(&got) {
            // LAMMPS prints 15 significant digits; the amplitude is ~0.27 mm.
            assert!(
                (dphi - drive.dphi.phi(*t)).abs() < 1e-9,
                "{p} at {t}: Δφ {dphi}"
            );
            assert!(
                (z - drive.z(*t)).abs() < 1e-12,
                "{p} at {t}: z {z} vs {}",
                drive.z(*t)
            );
        }
    }
}

/// The deck's own batch script through the Slurm that `.ci/run` starts: `sbatch --wait
/// run.sbatch` (2 ranks by `mpirun` inside the allocation), then the import.
#[test]
#[ignore = "needs a running Slurm (sbatch): .ci/run starts one"]
fn slurm_runs_an_exported_deck() {
    let dir = scratch("lammps-slurm");
    std::fs::write(dir.join("tiny.toml"), TINY_KINK).unwrap();
    let out = kinkseg(
        &dir,
        &[
            "export",
            "lammps",
            "--scene",
            "tiny.toml",
            "--out",
            "deck",
            "--cycles",
            "2",
            "--ranks",
            "2",
            "--threads",
            "1",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let out = Command::new("sbatch")
        .args(["--wait", "run.sbatch"])
        .current_dir(dir.join("deck"))
        // As root, Open MPI asks for both (the job inherits this environment).
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("sbatch on PATH");
    let logs: String = std::fs::read_dir(dir.join("deck"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with("slurm-"))
        .map(|e| std::fs::read_to_string(e.path()).unwrap_or_default())
        .collect();
    assert!(out.status.success(), "sbatch: {}\n{logs}", text(&out));
    let out = kinkseg(&dir, &["import", "lammps", "deck", "--out", "imported"]);
    assert!(out.status.success(), "{}\n{logs}", text(&out));
    let run = std::fs::read_to_string(dir.join("imported/run.toml")).unwrap();
    assert!(run.contains("threads = 2"), "{run}");
}
