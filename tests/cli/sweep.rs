//! `kinkseg sweep` end to end: a 2 × 1 sweep of a tiny kinked scene run on the local pool,
//! rerun (finished points skipped), gathered (sweep.csv, fit.json, the plot); the Slurm script
//! of a dry run; bad sweep files refused with the file, key, value and what is allowed.
//!
//! `slurm_sweep_runs_through_a_real_slurm` (ignored) submits a tiny sweep to a running Slurm
//! (`sbatch`, `squeue` on PATH) and waits for its gather job; `.ci/run` starts a single-node
//! Slurm and runs it with `cargo test --workspace -- --ignored slurm`.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::common::{kinkseg, scratch, text};

const TINY: &str = include_str!("../../data/fixtures/tiny-kink-scene.toml");

/// A sweep over a_max on the tiny kinked scene.
fn sweep_file(a_max: &str) -> String {
    format!(
        "name = \"tiny\"\nscene = \"tiny-kink.toml\"\ncycles = 4\n\
         [[grid]]\nkey = \"a_max_g\"\nvalues = [{a_max}]\n\
         [[grid]]\nkey = \"drive.frequency_hz\"\nvalues = [69]\n"
    )
}

fn setup(name: &str, a_max: &str) -> std::path::PathBuf {
    let dir = scratch(name);
    std::fs::write(dir.join("tiny-kink.toml"), TINY).unwrap();
    std::fs::write(dir.join("sweep.toml"), sweep_file(a_max)).unwrap();
    dir
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn sweep_runs_locally_resumes_and_gathers() {
    let dir = setup("sweep-local", "5.1, 5.3");
    let out = kinkseg(&dir, &["sweep", "sweep.toml", "--out", "sw", "--jobs", "2"]);
    assert!(out.status.success(), "{}", text(&out));
    let sw = dir.join("sw");
    let names = ["p000_amax5.10g_f69.0hz", "p001_amax5.30g_f69.0hz"];
    for n in names {
        assert!(
            sw.join(n).join("analysis/analysis.json").is_file(),
            "{n}: {}",
            text(&out)
        );
        assert!(sw.join("scenes").join(format!("{n}.toml")).is_file());
    }
    let points = read(&sw.join("points.csv"));
    assert!(
        points.starts_with("index,name,drive.a_max_g,drive.frequency_hz,a_max_g,f_hz,v_max_m_s\n0,p000_amax5.10g_f69.0hz,5.1,69,"),
        "{points}"
    );
    let resolved = read(&sw.join("sweep.toml"));
    assert!(
        resolved.contains("[base_scene") && resolved.contains("tiny-kink"),
        "{resolved}"
    );
    let csv = read(&sw.join("sweep.csv"));
    let head = csv.lines().next().unwrap();
    for c in [
        "a_max_g",
        "f_hz",
        "v_max_m_s",
        "zone_width_m",
        "zone_width_err_m",
        "status",
    ] {
        assert!(head.split(',').any(|h| h == c), "{c} missing: {head}");
    }
    // The tiny box (32 σ) has no quiet far field (bins > Lx/4 from the kink and ≥ 12 σ from
    // the walls): both points are analysed, marked unresolved with that reason, kept in
    // sweep.csv with their widths, drawn hollow and left out of the fit.
    assert_unresolved_for_their_box(&sw);
    assert!(sw.join("fig4.png").is_file());
    // The two points (a_max 5.1 and 5.3 g) share one settled deposit; a run of the base scene
    // (another a_max) reads it instead of settling.
    let deposits: Vec<_> = std::fs::read_dir(sw.join("deposits"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        deposits.len() == 1 && deposits[0].ends_with(".deposit"),
        "{deposits:?}"
    );
    let alone = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "tiny-kink.toml",
            "--out",
            "alone",
            "--cycles",
            "0.5",
            "--deposits",
            "sw/deposits",
        ],
    );
    assert!(alone.status.success(), "{}", text(&alone));
    assert!(
        String::from_utf8_lossy(&alone.stderr).contains("settling reused from"),
        "{}",
        text(&alone)
    );
    // A deposit file that is not one kinkseg wrote is refused, naming it, before any output
    // folder exists; it is left as it was.
    let dep = sw.join("deposits").join(&deposits[0]);
    std::fs::write(&dep, b"not a deposit").unwrap();
    let bad = kinkseg(
        &dir,
        &[
            "simulate",
            "--scene",
            "tiny-kink.toml",
            "--out",
            "alone2",
            "--cycles",
            "0.5",
            "--deposits",
            "sw/deposits",
        ],
    );
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        !bad.status.success()
            && err.contains(&deposits[0])
            && err.contains("not a deposit kinkseg wrote"),
        "{}",
        text(&bad)
    );
    assert!(!dir.join("alone2").exists());
    assert_eq!(std::fs::read(&dep).unwrap(), b"not a deposit");

    // A rerun skips both points; a third point added to a new folder, a lost analysis redone.
    let t = Instant::now();
    let again = kinkseg(&dir, &["sweep", "sweep.toml", "--out", "sw"]);
    assert!(again.status.success(), "{}", text(&again));
    assert!(
        String::from_utf8_lossy(&again.stderr).contains("2 finished, 0 to run"),
        "{}",
        text(&again)
    );
    assert!(t.elapsed() < Duration::from_secs(20));
    std::fs::remove_file(sw.join(names[1]).join("analysis/analysis.json")).unwrap();
    let redo = kinkseg(&dir, &["sweep", "sweep.toml", "--out", "sw"]);
    assert!(redo.status.success(), "{}", text(&redo));
    assert!(
        String::from_utf8_lossy(&redo.stderr).contains("1 finished, 1 to run"),
        "{}",
        text(&redo)
    );
    assert!(
        read(&sw.join("logs").join(format!("{}.log", names[1])))
            .contains("simulation finished already")
    );

    // A changed sweep is refused in the same folder.
    std::fs::write(dir.join("other.toml"), sweep_file("5.1, 5.2")).unwrap();
    let other = kinkseg(&dir, &["sweep", "other.toml", "--out", "sw"]);
    assert!(
        !other.status.success()
            && String::from_utf8_lossy(&other.stderr).contains("differs in grid"),
        "{}",
        text(&other)
    );
    // A missing point is listed by gather, not dropped.
    let earlier = read(&sw.join("sweep.csv"));
    std::fs::write(dir.join("earlier.csv"), &earlier).unwrap();
    std::fs::remove_dir_all(sw.join(names[0])).unwrap();
    let g = kinkseg(&dir, &["sweep", "gather", "sw"]);
    assert!(g.status.success(), "{}", text(&g));
    assert!(
        String::from_utf8_lossy(&g.stdout).contains("not used: p000_amax5.10g_f69.0hz (missing)"),
        "{}",
        text(&g)
    );
    let csv = read(&sw.join("sweep.csv"));
    assert!(csv.contains("p000_amax5.10g_f69.0hz,missing"), "{csv}");
    let fit = read(&sw.join("fit.json"));
    assert!(
        fit.contains("\"slope_s\": null") && fit.contains("missing"),
        "{fit}"
    );
    // An earlier gather of the same sweep (another folder or machine) fills the missing point,
    // marked so; a point that is not the sweep's is refused.
    let g = kinkseg(&dir, &["sweep", "gather", "sw", "--with", "earlier.csv"]);
    assert!(g.status.success(), "{}", text(&g));
    let csv = read(&sw.join("sweep.csv"));
    let row0 = csv.lines().find(|l| l.contains(names[0])).unwrap();
    let before = earlier.lines().find(|l| l.contains(names[0])).unwrap();
    assert!(row0.contains("(from earlier.csv)"), "{row0}");
    let status = |l: &str| l.split(',').nth(2).unwrap().to_string();
    assert_eq!(status(row0), status(before), "{row0}\n{before}");
    // The numbers are the earlier ones, column for column (all but the note).
    let nums = |l: &str| {
        l.split(',')
            .take(20)
            .map(str::to_string)
            .collect::<Vec<_>>()
    };
    assert_eq!(nums(row0), nums(before));
    // --error-scale: recorded in fit.json and under the plot; sweep.csv keeps the analysed
    // errors; a scale that is not a positive number is refused before anything is written.
    let g = kinkseg(
        &dir,
        &[
            "sweep",
            "gather",
            "sw",
            "--with",
            "earlier.csv",
            "--error-scale",
            "3.1",
        ],
    );
    assert!(g.status.success(), "{}", text(&g));
    assert!(read(&sw.join("fit.json")).contains("\"error_scale\": 3.1"));
    assert_eq!(
        nums(
            read(&sw.join("sweep.csv"))
                .lines()
                .find(|l| l.contains(names[0]))
                .unwrap()
        ),
        nums(before)
    );
    // Gathered again from its own output under the same name, a row says where it came from
    // once.
    std::fs::write(dir.join("earlier.csv"), read(&sw.join("sweep.csv"))).unwrap();
    let g = kinkseg(&dir, &["sweep", "gather", "sw", "--with", "earlier.csv"]);
    assert!(g.status.success(), "{}", text(&g));
    let again = read(&sw.join("sweep.csv"));
    let row0 = again.lines().find(|l| l.contains(names[0])).unwrap();
    assert_eq!(row0.matches("(from earlier.csv)").count(), 1, "{row0}");
    let csv_before = read(&sw.join("sweep.csv"));
    for bad in ["0", "-1", "nan"] {
        let g = kinkseg(&dir, &["sweep", "gather", "sw", "--error-scale", bad]);
        assert!(
            !g.status.success() && text(&g).contains("must be a finite number above 0"),
            "{}",
            text(&g)
        );
    }
    assert_eq!(read(&sw.join("sweep.csv")), csv_before);
    let wrong = earlier.replace(",5.1,69,5.1,69,", ",5.1,69,5.1,70,");
    std::fs::write(dir.join("wrong.csv"), wrong).unwrap();
    let g = kinkseg(&dir, &["sweep", "gather", "sw", "--with", "wrong.csv"]);
    assert!(
        !g.status.success() && text(&g).contains("this sweep's has 5.1 g, 69 Hz"),
        "{}",
        text(&g)
    );
}

#[test]
fn slurm_dry_run_writes_the_array_script() {
    let dir = setup("sweep-dry", "5.0, 5.1, 5.2");
    let out = kinkseg(
        &dir,
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "sw",
            "--slurm-dry-run",
            "--slurm-partition",
            "long",
            "--slurm-time",
            "2-00:00:00",
            "--slurm-mem",
            "4G",
            "--slurm-cpus-per-task",
            "4",
            "--slurm-max-running",
            "2",
            "--slurm-extra=--qos=big",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let sw = std::fs::canonicalize(dir.join("sw")).unwrap();
    let script = read(&sw.join("slurm/points.sbatch"));
    for line in [
        "#!/bin/bash\n",
        "#SBATCH --job-name=kinkseg-tiny\n",
        "#SBATCH --array=0-2%2\n",
        "#SBATCH --cpus-per-task=4\n",
        "#SBATCH --partition=long\n",
        "#SBATCH --time=2-00:00:00\n",
        "#SBATCH --mem=4G\n",
        "#SBATCH --qos=big\n",
        &format!("#SBATCH --output={}/logs/slurm-%A_%a.out\n", sw.display()),
        &format!(
            "sweep run-point '{}' \"$SLURM_ARRAY_TASK_ID\" --threads \"${{SLURM_CPUS_PER_TASK:-4}}\"\n",
            sw.display()
        ),
    ] {
        assert!(script.contains(line), "{line:?} not in\n{script}");
    }
    let gather = read(&sw.join("slurm/gather.sbatch"));
    assert!(
        gather.contains(&format!("sweep gather '{}'", sw.display())),
        "{gather}"
    );
    assert!(
        !sw.join("p000_amax5.00g_f69.0hz").exists(),
        "a dry run runs nothing"
    );
    // run-point runs exactly the point a task is given.
    let one = kinkseg(&dir, &["sweep", "run-point", "sw", "2", "--threads", "1"]);
    assert!(one.status.success(), "{}", text(&one));
    assert!(
        sw.join("p002_amax5.20g_f69.0hz/analysis/analysis.json")
            .is_file()
    );
    let again = kinkseg(
        &dir,
        &["sweep", "sweep.toml", "--out", "sw", "--slurm-dry-run"],
    );
    assert!(again.status.success(), "{}", text(&again));
    assert!(read(&sw.join("slurm/points.sbatch")).contains("#SBATCH --array=0-1\n"));
    let bad = kinkseg(&dir, &["sweep", "run-point", "sw", "7"]);
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("point 7 does not exist"),
        "{}",
        text(&bad)
    );
    let bad = kinkseg(
        &dir,
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "sw",
            "--slurm-dry-run",
            "--slurm-time",
            "2 days",
        ],
    );
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("--slurm-time \"2 days\""),
        "{}",
        text(&bad)
    );
}

#[test]
fn bad_sweep_files_are_refused() {
    let dir = setup("sweep-bad", "5.1");
    let cases: [(&str, String, &[&str]); 6] = [
        (
            "typo.toml",
            sweep_file("5.1").replace("cycles", "cycels"),
            &["typo.toml", "cycels", "skip_strobes"],
        ),
        (
            "key.toml",
            sweep_file("5.1").replace("a_max_g", "a_maks"),
            &["key.toml", "grid[0].key", "a_maks", "drive.a_max_g"],
        ),
        (
            "range.toml",
            sweep_file("5.1, -2"),
            &["range.toml", "p001", "drive.a_max_g = -2", "a_max"],
        ),
        (
            "empty.toml",
            sweep_file(""),
            &["empty.toml", "grid[0].values", "at least one value"],
        ),
        (
            "scene.toml",
            sweep_file("5.1").replace("tiny-kink.toml", "nowhere.toml"),
            &["scene.toml", "nowhere.toml", "demo"],
        ),
        (
            "cycles.toml",
            sweep_file("5.1").replace("cycles = 4", "cycles = -1"),
            &["cycles.toml", "`cycles` = -1", "> 0"],
        ),
    ];
    for (name, body, needles) in cases {
        std::fs::write(dir.join(name), body).unwrap();
        let out = kinkseg(&dir, &["sweep", name, "--out", "never"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{name}: {}", text(&out));
        for n in needles {
            assert!(err.contains(n), "{name}: {n:?} not in {err}");
        }
        assert!(!dir.join("never").exists(), "{name}: nothing written");
    }
}

/// Submits a tiny sweep to the Slurm on this machine and waits for its gather job.
#[test]
#[ignore = "needs a running Slurm (sbatch, squeue): .ci/run starts one"]
fn slurm_sweep_runs_through_a_real_slurm() {
    let dir = setup("sweep-slurm", "5.1, 5.3");
    let out = kinkseg(
        &dir,
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "sw",
            "--slurm",
            "--slurm-time",
            "00:10:00",
            "--slurm-max-running",
            "2",
        ],
    );
    assert!(out.status.success(), "{}", text(&out));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let jid = stdout
        .lines()
        .find_map(|l| l.strip_prefix("job id: "))
        .unwrap_or_else(|| panic!("no job id: {}", text(&out)))
        .trim()
        .to_string();
    assert!(jid.chars().all(|c| c.is_ascii_digit()), "{jid}");
    let sw = dir.join("sw");
    let t = Instant::now();
    while !sw.join("fit.json").is_file() || !sw.join("fig4.png").is_file() {
        assert!(
            t.elapsed() < Duration::from_secs(600),
            "no fit.json after 10 min; squeue: {}",
            String::from_utf8_lossy(
                &std::process::Command::new("squeue")
                    .output()
                    .map(|o| o.stdout)
                    .unwrap_or_default()
            )
        );
        std::thread::sleep(Duration::from_secs(2));
    }
    // The gather job wrote fit.json last but one; give it a moment to finish the plot.
    std::thread::sleep(Duration::from_secs(2));
    assert_unresolved_for_their_box(&sw);
    let logs: Vec<String> = std::fs::read_dir(sw.join("logs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        logs.iter().any(|l| l.starts_with(&format!("slurm-{jid}_"))),
        "{logs:?}"
    );
    assert!(
        logs.iter().any(|l| l.starts_with("slurm-gather-")),
        "{logs:?}"
    );
}

/// Both points of a tiny sweep gathered as `unresolved` (no quiet far field in a 32 σ box),
/// with their widths in sweep.csv, the reason in sweep.csv and fit.json, and no fit.
fn assert_unresolved_for_their_box(sw: &Path) {
    let csv = read(&sw.join("sweep.csv"));
    let rows: Vec<&str> = csv.lines().filter(|l| l.contains(",unresolved,")).collect();
    assert_eq!(rows.len(), 2, "{csv}");
    for r in rows {
        assert!(r.contains("no quiet far field"), "{r}");
        let width: f64 = r.split(',').nth(8).unwrap().parse().unwrap();
        assert!(width > 0.0, "{r}");
    }
    let fit: serde_json::Value = serde_json::from_str(&read(&sw.join("fit.json"))).unwrap();
    assert!(fit["slope_s"].is_null(), "{fit}");
    assert_eq!(fit["points_used"].as_array().unwrap().len(), 0, "{fit}");
    let not_used = fit["points_not_used"].as_array().unwrap();
    assert_eq!(not_used.len(), 2, "{fit}");
    for n in not_used {
        assert_eq!(n["status"], "unresolved", "{fit}");
        assert!(
            n["why"].as_str().unwrap().contains("no quiet far field"),
            "{fit}"
        );
    }
}
