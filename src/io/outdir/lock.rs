//! One writer per output folder: `.kinkseg-lock` holds the writer's host and PID, created
//! exclusively (`O_CREAT|O_EXCL`, which NFS honours, unlike `flock` on some servers). A lock of
//! this host whose PID is gone is stale (a killed run) and is taken over; any other refuses the
//! second writer. Also the UTC time stamps of manifests, locks and stale names.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{LOCK, OutDirError, io};

/// This machine's host name (for the lock).
pub fn host_name() -> String {
    for f in ["/proc/sys/kernel/hostname", "/etc/hostname"] {
        if let Ok(s) = std::fs::read_to_string(f) {
            let s = s.trim();
            if !s.is_empty() {
                return s.to_string();
            }
        }
    }
    std::env::var("HOSTNAME").unwrap_or_else(|_| "unknown-host".into())
}

/// Whether process `pid` runs on this machine. Where that cannot be told (no `/proc`), the
/// answer is yes: a lock is then never taken over.
pub fn pid_alive(pid: u32) -> bool {
    if pid == std::process::id() {
        return true;
    }
    if !Path::new("/proc/self").exists() {
        return true;
    }
    Path::new("/proc").join(pid.to_string()).exists()
}

/// The current UTC time as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0);
    utc_string(secs)
}

/// `secs` since the Unix epoch as `YYYY-MM-DDTHH:MM:SSZ` (the civil calendar from days, after
/// H. Hinnant's `civil_from_days`).
pub fn utc_string(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// The lock of one folder, released on drop.
#[derive(Debug)]
pub struct Lock {
    path: PathBuf,
    pid: u32,
}

#[derive(Debug, Serialize, Deserialize)]
pub(super) struct LockFile {
    pub(super) host: String,
    pub(super) pid: u32,
    pub(super) command: String,
    pub(super) started: String,
}

impl LockFile {
    /// The refusal of a second writer while this lock holds `dir`.
    pub(super) fn held(self, dir: &Path, lock: PathBuf) -> OutDirError {
        OutDirError::Locked {
            dir: dir.to_path_buf(),
            host: self.host,
            pid: self.pid,
            command: self.command,
            started: self.started,
            lock,
        }
    }
}

impl Lock {
    /// Takes `dir`'s lock for `command`, taking over a stale one.
    pub fn acquire(dir: &Path, command: &str) -> Result<Self, OutDirError> {
        let path = dir.join(LOCK);
        let me = LockFile {
            host: host_name(),
            pid: std::process::id(),
            command: command.into(),
            started: utc_now(),
        };
        let text = toml::to_string(&me).expect("a lock serialises");
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    f.write_all(text.as_bytes())
                        .and_then(|()| f.sync_all())
                        .map_err(io(&path))?;
                    return Ok(Self { path, pid: me.pid });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let held = std::fs::read_to_string(&path).map_err(io(&path))?;
                    let other: Option<LockFile> = toml::from_str(&held).ok();
                    match other {
                        Some(o) if o.host == me.host && !pid_alive(o.pid) => {
                            eprintln!(
                                "note: {}: taking over a stale lock (pid {} of `kinkseg {}` is gone)",
                                dir.display(),
                                o.pid,
                                o.command
                            );
                            std::fs::remove_file(&path).map_err(io(&path))?;
                        }
                        Some(o) => return Err(o.held(dir, path)),
                        // A lock being written this instant reads empty: not stale.
                        None => {
                            return Err(OutDirError::Corrupt {
                                path,
                                what: "a lock that cannot be read: if no kinkseg writes this folder, remove it".into(),
                            });
                        }
                    }
                }
                Err(e) => return Err(io(&path)(e)),
            }
        }
        Err(OutDirError::Corrupt {
            path,
            what: "the lock was retaken by another process while taking over a stale one".into(),
        })
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        // Only our own lock: never one another process took over.
        let ours = std::fs::read_to_string(&self.path)
            .ok()
            .and_then(|t| toml::from_str::<LockFile>(&t).ok())
            .is_some_and(|l| l.pid == self.pid);
        if ours {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}
