//! The output-folder rules on constructed folders.
use super::lock::{Lock, host_name};
use super::*;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("kinkseg-outdir-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn utc_string_matches_known_dates() {
    assert_eq!(utc_string(0), "1970-01-01T00:00:00Z");
    assert_eq!(utc_string(951_782_400), "2000-02-29T00:00:00Z");
    assert_eq!(utc_string(1_797_637_693), "2026-12-18T23:48:13Z");
}

#[test]
fn a_foreign_folder_is_refused_and_force_never_replaces_its_files() {
    let d = scratch("foreign");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("notes.txt"), "mine").unwrap();
    let e = OutputDir::claim(&d, "track", Existing::RefuseUnlessForced, false).unwrap_err();
    assert!(matches!(e, OutDirError::Foreign { .. }), "{e}");
    assert!(!d.join(MANIFEST).exists() && !d.join(LOCK).exists());
    let mut o = OutputDir::claim(&d, "track", Existing::RefuseUnlessForced, true).unwrap();
    assert!(matches!(o.file("notes.txt"), Err(OutDirError::NotOurs(_))));
    let p = o.file("tracks.csv").unwrap();
    std::fs::write(&p, "x").unwrap();
    drop(o);
    // A forced rerun removes its own file only.
    let o = OutputDir::claim(&d, "track", Existing::RefuseUnlessForced, true).unwrap();
    assert!(!d.join("tracks.csv").exists());
    assert_eq!(
        std::fs::read_to_string(d.join("notes.txt")).unwrap(),
        "mine"
    );
    drop(o);
    assert!(!d.join(LOCK).exists(), "the lock is released on drop");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn another_commands_output_is_refused_even_with_force() {
    let d = scratch("other");
    let mut o = OutputDir::claim(&d, "simulate", Existing::RefuseUnlessForced, false).unwrap();
    std::fs::write(o.file("kinks.csv").unwrap(), "sim").unwrap();
    drop(o);
    let e = OutputDir::claim(&d, "track", Existing::RefuseUnlessForced, true).unwrap_err();
    assert!(matches!(e, OutDirError::OtherCommand { .. }), "{e}");
    assert_eq!(std::fs::read_to_string(d.join("kinks.csv")).unwrap(), "sim");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_live_lock_refuses_and_a_stale_one_is_taken_over() {
    let d = scratch("lock");
    std::fs::create_dir_all(&d).unwrap();
    let live = format!(
        "host = \"{}\"\npid = {}\ncommand = \"track\"\nstarted = \"x\"\n",
        host_name(),
        std::process::id()
    );
    std::fs::write(d.join(LOCK), &live).unwrap();
    let e = Lock::acquire(&d, "track").unwrap_err();
    assert!(matches!(e, OutDirError::Locked { .. }), "{e}");
    // A lock of another host is never taken over.
    std::fs::write(d.join(LOCK), live.replace(&host_name(), "elsewhere")).unwrap();
    assert!(Lock::acquire(&d, "track").is_err());
    // u32::MAX is above any Linux pid_max.
    std::fs::write(
        d.join(LOCK),
        format!(
            "host = \"{}\"\npid = {}\ncommand = \"track\"\nstarted = \"x\"\n",
            host_name(),
            u32::MAX
        ),
    )
    .unwrap();
    let l = Lock::acquire(&d, "track").unwrap();
    drop(l);
    assert!(!d.join(LOCK).exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_manifest_entry_that_escapes_the_folder_is_refused() {
    let d = scratch("escape");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(
        d.join(MANIFEST),
        "command = \"track\"\nversion = \"0\"\ncreated = \"x\"\nfiles = [\"../victim\"]\n",
    )
    .unwrap();
    let e = OutputDir::claim(&d, "track", Existing::RefuseUnlessForced, true).unwrap_err();
    assert!(matches!(e, OutDirError::Corrupt { .. }), "{e}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn replacing_a_tree_keeps_a_users_file_in_a_renamed_folder_and_stops_at_a_live_writer() {
    let d = scratch("tree");
    // A demo-like tree: the parent lists sim/ as its own, sim/ is another command's output.
    let mut top = OutputDir::claim(&d, "demo", Existing::Replace, false).unwrap();
    std::fs::write(top.file("report.html").unwrap(), "r").unwrap();
    let sim = top.subdir("sim").unwrap();
    drop(top);
    let mut s = OutputDir::claim(&sim, "simulate", Existing::RefuseUnlessForced, false).unwrap();
    std::fs::write(s.file("series.csv").unwrap(), "s").unwrap();
    drop(s);
    std::fs::write(sim.join("notes.txt"), "mine").unwrap();
    // A live writer in sim/: the rerun is refused and nothing is removed.
    std::fs::write(
        sim.join(LOCK),
        format!(
            "host = \"{}\"\npid = {}\ncommand = \"simulate\"\nstarted = \"x\"\n",
            host_name(),
            std::process::id()
        ),
    )
    .unwrap();
    let e = OutputDir::claim(&d, "demo", Existing::Replace, false).unwrap_err();
    assert!(matches!(e, OutDirError::Locked { .. }), "{e}");
    assert!(sim.join("series.csv").exists() && d.join("report.html").exists());
    std::fs::remove_file(sim.join(LOCK)).unwrap();
    // The rerun: its own files go, sim/'s listed files go, the user's note survives aside.
    let top = OutputDir::claim(&d, "demo", Existing::Replace, false).unwrap();
    assert!(!d.join("report.html").exists() && !sim.exists());
    let aside: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("sim.stale-")
        })
        .collect();
    assert_eq!(aside.len(), 1, "{aside:?}");
    assert_eq!(
        std::fs::read_to_string(aside[0].join("notes.txt")).unwrap(),
        "mine"
    );
    assert!(!aside[0].join("series.csv").exists());
    drop(top);
    let _ = std::fs::remove_dir_all(&d);
}

/// A folder that holds only the manifest's temporary of a live process (another process is
/// claiming it this instant) is not foreign: the second claimant looks, finds nothing of
/// another's, and meets the lock instead (the race that `kink-speed --only` runs hit).
#[test]
fn a_manifest_being_written_is_not_a_foreign_file() {
    let d = scratch("manifest-tmp");
    std::fs::create_dir_all(&d).unwrap();
    let tmp = d.join(format!(".{MANIFEST}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, "partial").unwrap();
    assert!(is_own_temporary(
        &tmp.file_name().unwrap().to_string_lossy()
    ));
    assert!(!is_own_temporary(".notes.txt.tmp-12"));
    assert!(!is_own_temporary("..kinkseg-output.tmp-"));
    assert_eq!(foreign_entries(&d).unwrap(), Vec::<String>::new());
    OutputDir::preflight(&d, "kink-speed", Existing::Continue, false).unwrap();
    let _ = std::fs::remove_dir_all(&d);
}

/// A lock is never seen half written: `acquire` links a whole temporary into place and leaves
/// no temporary behind; a lock that another writer fills a moment after creating it (a file
/// system without hard links) is read as held, not as a corrupt lock; the lock's temporary
/// of a live process is not a foreign file.
#[test]
fn a_lock_is_never_read_half_written() {
    let d = scratch("lock-whole");
    std::fs::create_dir_all(&d).unwrap();
    let lock = Lock::acquire(&d, "simulate").unwrap();
    let names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec![LOCK.to_string()], "no temporary is left");
    drop(lock);

    // PID 1 is alive on this host: a held lock, once it reads whole.
    let other = super::lock::LockFile {
        host: host_name(),
        pid: 1,
        command: "simulate".into(),
        started: "2026-12-25T00:00:00Z".into(),
    };
    let (path, body) = (d.join(LOCK), toml::to_string(&other).unwrap());
    std::fs::write(&path, "").unwrap();
    let filler = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(200));
        std::fs::write(path, body).unwrap();
    });
    let err = Lock::acquire(&d, "simulate").unwrap_err();
    filler.join().unwrap();
    assert!(matches!(err, OutDirError::Locked { pid: 1, .. }), "{err}");

    let tmp = format!(".{LOCK}.tmp-{}", std::process::id());
    assert!(is_own_temporary(&tmp));
    assert!(!is_own_temporary(&format!(".{LOCK}.tmp-")));
    let _ = std::fs::remove_dir_all(&d);
}
