//! One writer per output folder: `.kinkseg-lock` holds the writer's host and PID, created
//! exclusively and whole (a temporary hard-linked to the lock's name: `link(2)` fails on an
//! existing name, on NFS too, unlike `flock` on some servers; `O_CREAT|O_EXCL` where there are
//! no hard links). A lock of this host whose PID is gone is stale (a killed run) and is taken
//! over; any other refuses the second writer. Also the UTC time stamps of manifests, locks and
//! stale names.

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
            match create_whole(&path, &text) {
                Ok(()) => return Ok(Self { path, pid: me.pid }),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let read = match read_settled(&path) {
                        // Released between our create and our read: try again.
                        Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                        r => r.map_err(io(&path))?,
                    };
                    match read {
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
            what: "the lock kept changing hands while this process tried to take it (another kinkseg is claiming this folder): try again".into(),
        })
    }
}

/// The lock's temporary beside it, `..kinkseg-lock.tmp-PID` (a dead writer's is stale). Named
/// by the process: one claim of a folder at a time within a process (kinkseg's commands claim
/// each folder once; a sweep's points are processes of their own).
fn lock_temporary(path: &Path) -> PathBuf {
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Creates `path` holding `text` whole or not at all: the text goes to a temporary first,
/// which is then hard-linked to `path` (`link(2)` fails atomically on an existing name, on
/// NFS too), so no second process ever reads a lock half written. Where the file system has
/// no hard links, `O_CREAT|O_EXCL` then a write ([`read_settled`] covers that window).
fn create_whole(path: &Path, text: &str) -> std::io::Result<()> {
    let tmp = lock_temporary(path);
    let written = std::fs::write(&tmp, text)
        .and_then(|()| std::fs::File::open(&tmp).and_then(|f| f.sync_all()));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    let mut linked = std::fs::hard_link(&tmp, path);
    // NFS: a link whose reply was lost and retransmitted reports EEXIST though it was made;
    // the temporary's link count tells (2: the lock is this temporary).
    #[cfg(unix)]
    if linked
        .as_ref()
        .is_err_and(|e| e.kind() == std::io::ErrorKind::AlreadyExists)
    {
        use std::os::unix::fs::MetadataExt;
        if std::fs::metadata(&tmp).is_ok_and(|m| m.nlink() == 2) {
            linked = Ok(());
        }
    }
    let _ = std::fs::remove_file(&tmp);
    match linked {
        Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists && path_has_no_links(&e) => {
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(path)?;
            f.write_all(text.as_bytes()).and_then(|()| f.sync_all())
        }
        r => r,
    }
}

/// Whether a failed `link(2)` says the file system has no hard links (FAT, some FUSE and
/// SMB mounts): `EPERM`, `ENOTSUP`/`EOPNOTSUPP` or `ENOSYS`.
fn path_has_no_links(e: &std::io::Error) -> bool {
    matches!(e.raw_os_error(), Some(1 | 38 | 95))
        || e.kind() == std::io::ErrorKind::Unsupported
        || e.kind() == std::io::ErrorKind::PermissionDenied
}

/// The lock at `path`, read again for up to a second while it does not parse (a writer on a
/// file system without hard links between its create and its write); `None` if it never
/// does (a lock cut short, or not kinkseg's).
fn read_settled(path: &Path) -> std::io::Result<Option<LockFile>> {
    for _ in 0..20 {
        let held = std::fs::read_to_string(path)?;
        if let Ok(o) = toml::from_str::<LockFile>(&held) {
            return Ok(Some(o));
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    Ok(None)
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
