//! Output folders that never lose a user's file.
//!
//! Every command that writes a folder claims it through [`OutputDir::claim`] after it has
//! validated all of its arguments, and names each file before writing it
//! ([`OutputDir::file`]). The rules, the same for every command (docs/output-folders.md):
//!
//! - **The manifest.** A folder the tool writes holds `.kinkseg-output` (TOML): the command,
//!   the version and every file and sub-folder it wrote. It is written *before* the file it
//!   names, so a crash leaves nothing unlisted. Only what a manifest lists is ever removed.
//! - **A folder that is not the tool's own** (non-empty, no manifest) is refused; with
//!   `--force` the command writes into it but never over a file it did not write.
//! - **A folder of the same command's output** is refused unless `--force` (or the command
//!   replaces its own output by design: `demo`, `analyze`, `compare`); replacing removes the
//!   listed files only. A folder holding *another* command's output is refused even with
//!   `--force` (a simulation is never replaced by a track run).
//! - **Derived folders** that a new run makes stale (an `analysis/` inside a simulation folder)
//!   are renamed `NAME.stale-YYYYMMDDTHHMMSSZ`, never deleted.
//! - **One writer per folder.** `.kinkseg-lock` holds the host and PID of the writer, created
//!   exclusively (not `flock`, which NFS does not honour everywhere). A lock whose host is this
//!   one and whose PID is gone is stale and taken over; any other is refused.
//! - **Leftover temporaries** `.NAME.tmp-PID` of a process that is gone are removed.

use std::collections::BTreeSet;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

mod lock;

use lock::LockFile;
pub use lock::{Lock, host_name, pid_alive, utc_now, utc_string};

/// The manifest's file name.
pub const MANIFEST: &str = ".kinkseg-output";
/// The lock's file name.
pub const LOCK: &str = ".kinkseg-lock";

/// Names of folders derived from a run by a later command (renamed when the run is replaced).
pub const DERIVED: [&str; 2] = ["analysis", "compare"];

/// What to do with a folder that already holds this command's output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Existing {
    /// Refuse it unless `--force`, which replaces it (simulate, render, track).
    RefuseUnlessForced,
    /// Replace it: the command's output is meant to be rewritten on a rerun (demo, analyze,
    /// compare, bench decks).
    Replace,
    /// Keep it and go on (resume, sweeps, kink-speed): the caller checks it is the same job.
    Continue,
}

/// Why a folder cannot be claimed or a file cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    /// An I/O error on a path.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// `--out` is a file, not a folder.
    #[error("{0}: exists and is not a folder")]
    NotAFolder(PathBuf),
    /// `--out` lies under a file: no folder can be made there.
    #[error("{}: cannot be made, {} is a file, not a folder", dir.display(), file.display())]
    InsideAFile {
        /// The folder asked for.
        dir: PathBuf,
        /// The file on its path.
        file: PathBuf,
    },
    /// A non-empty folder without a manifest, without `--force`.
    #[error(
        "{dir} is not empty and was not written by kinkseg (no {MANIFEST}; it holds {example}): choose another folder, or give --force to write beside those files (kinkseg never replaces a file it did not write)"
    )]
    Foreign {
        /// The folder.
        dir: PathBuf,
        /// One of its entries, to show.
        example: String,
    },
    /// The folder holds another command's output.
    #[error(
        "{dir} holds the output of `kinkseg {found}`, not of `kinkseg {wanted}`: choose another folder (--force replaces only a folder of the same command's output)"
    )]
    OtherCommand {
        /// The folder.
        dir: PathBuf,
        /// The command in its manifest.
        found: String,
        /// This command.
        wanted: String,
    },
    /// The folder holds this command's output, without `--force`.
    #[error("{dir} already holds the output of `kinkseg {command}`{hint}")]
    Own {
        /// The folder.
        dir: PathBuf,
        /// The command.
        command: String,
        /// What to do.
        hint: String,
    },
    /// A file that the tool did not write is in the way.
    #[error(
        "{0}: exists and was not written by kinkseg (not in the folder's {MANIFEST}); refusing to replace it: move it away or choose another folder"
    )]
    NotOurs(PathBuf),
    /// Another writer holds the folder.
    #[error(
        "{dir} is being written by another kinkseg (pid {pid} on {host}, `kinkseg {command}`, since {started}): wait for it, or, if no kinkseg runs there, remove {lock}"
    )]
    Locked {
        /// The folder.
        dir: PathBuf,
        /// The lock's host.
        host: String,
        /// The lock's PID.
        pid: u32,
        /// The lock's command.
        command: String,
        /// When it was taken.
        started: String,
        /// The lock file.
        lock: PathBuf,
    },
    /// A manifest or lock that cannot be read.
    #[error("{path}: {what}")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// An input of the command lies inside the folder it would replace.
    #[error(
        "{input} is inside {dir}, which this run replaces: copy it elsewhere and give that path"
    )]
    InputInside {
        /// The input.
        input: PathBuf,
        /// The folder.
        dir: PathBuf,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutDirError + '_ {
    move |source| OutDirError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// The manifest of a folder (`.kinkseg-output`).
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The subcommand that wrote the folder (`simulate`, `track`, …).
    pub command: String,
    /// kinkseg's version.
    pub version: String,
    /// When the folder was first claimed (UTC, ISO 8601).
    pub created: String,
    /// Every file the command wrote, relative to the folder.
    pub files: BTreeSet<String>,
    /// Sub-folders the command made (each with a manifest of its own when another command
    /// wrote it).
    #[serde(default)]
    pub dirs: BTreeSet<String>,
}

impl Manifest {
    /// Reads `dir`'s manifest, if it has one.
    pub fn read(dir: &Path) -> Result<Option<Self>, OutDirError> {
        let path = dir.join(MANIFEST);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io(&path)(e)),
        };
        let m: Self = toml::from_str(&text).map_err(|e| OutDirError::Corrupt {
            path: path.clone(),
            what: format!("not a kinkseg manifest: {e}"),
        })?;
        for name in m.files.iter().chain(&m.dirs) {
            if !is_plain_name(name) {
                return Err(OutDirError::Corrupt {
                    path,
                    what: format!("entry `{name}` is not a plain relative path"),
                });
            }
        }
        Ok(Some(m))
    }

    fn write(&self, dir: &Path) -> Result<(), OutDirError> {
        let path = dir.join(MANIFEST);
        let text = format!(
            "# written by kinkseg: what this folder's command wrote. kinkseg removes only files listed here.\n{}",
            toml::to_string(self).expect("a manifest serialises")
        );
        crate::io::atomic::write_atomic(&path, |w| Ok(w.write_all(text.as_bytes())?)).map_err(|e| {
            OutDirError::Corrupt {
                path,
                what: format!("{e:#}"),
            }
        })
    }
}

/// A relative path of plain components (no `..`, no root): what a manifest may list.
fn is_plain_name(name: &str) -> bool {
    let p = Path::new(name);
    !name.is_empty()
        && p.components()
            .all(|c| matches!(c, std::path::Component::Normal(_)))
}

/// A claimed output folder: locked, with its manifest. Dropped with none of the files it named
/// written (a run that failed before writing anything), it leaves no trace: its manifest is
/// removed, and the folder too when the claim made it and it is empty.
#[derive(Debug)]
pub struct OutputDir {
    dir: PathBuf,
    manifest: Manifest,
    created: bool,
    lock: Option<Lock>,
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        let wrote = self
            .manifest
            .files
            .iter()
            .chain(&self.manifest.dirs)
            .any(|n| std::fs::symlink_metadata(self.dir.join(n)).is_ok());
        if !wrote {
            let _ = std::fs::remove_file(self.dir.join(MANIFEST));
        }
        drop(self.lock.take());
        if !wrote && self.created {
            let _ = std::fs::remove_dir(&self.dir);
        }
    }
}

/// The `.NAME.tmp-PID` temporaries in `dir` whose process is gone.
fn stale_temporaries(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    entries
        .filter_map(|e| e.ok())
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()))
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let pid = name.strip_prefix('.')?.rsplit_once(".tmp-")?.1;
            let pid: u32 = pid.parse().ok()?;
            (!pid_alive(pid)).then(|| e.path())
        })
        .collect()
}

/// The entries of `dir` other than the manifest and the lock.
fn entries(dir: &Path) -> Result<Vec<String>, OutDirError> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).map_err(io(dir))? {
        let e = e.map_err(io(dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name != MANIFEST && name != LOCK {
            out.push(name);
        }
    }
    out.sort();
    Ok(out)
}

/// The entries of `dir` that make it someone else's: all but the manifest, the lock, other
/// kinkseg output folders inside it (an analysis/trapping written before its parent, or a
/// study's sub-runs) and a dead writer's temporaries.
fn foreign_entries(dir: &Path) -> Result<Vec<String>, OutDirError> {
    let stale = stale_temporaries(dir);
    Ok(entries(dir)?
        .into_iter()
        .filter(|n| !is_own_temporary(n))
        .filter(|n| {
            let p = dir.join(n);
            !(p.is_dir() && !p.is_symlink() && (p.join(MANIFEST).is_file() || only_outputs(&p)))
        })
        .filter(|n| !stale.contains(&dir.join(n)))
        .collect())
}

/// Whether `name` is the manifest's or the lock's own temporary (`..kinkseg-output.tmp-PID`,
/// `..kinkseg-lock.tmp-PID`): a process that holds the folder is writing its manifest, or one
/// is taking the lock (a second process looking then must not take the folder for a foreign
/// one; it finds the lock next).
fn is_own_temporary(name: &str) -> bool {
    [MANIFEST, LOCK].iter().any(|own| {
        name.strip_prefix('.')
            .and_then(|r| r.strip_prefix(own))
            .and_then(|r| r.strip_prefix(".tmp-"))
            .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// Whether `dir` holds nothing but kinkseg output folders (a study's `dem/` that only groups
/// `dem/frames/` and `dem/tracks/`).
fn only_outputs(dir: &Path) -> bool {
    Manifest::read(dir).ok().flatten().is_none()
        && foreign_entries(dir).is_ok_and(|e| e.is_empty())
        && entries(dir).is_ok_and(|e| !e.is_empty())
}

/// A free name `NAME.stale-STAMP[-K]` beside `path`.
fn stale_name(path: &Path) -> PathBuf {
    let stamp: String = utc_now()
        .chars()
        .filter(|c| *c != '-' && *c != ':')
        .collect();
    let base = path.file_name().unwrap_or_default().to_string_lossy();
    let mut k = 1;
    loop {
        let name = if k == 1 {
            format!("{base}.stale-{stamp}")
        } else {
            format!("{base}.stale-{stamp}-{k}")
        };
        let p = path.with_file_name(name);
        if !p.exists() {
            return p;
        }
        k += 1;
    }
}

/// Renames a stale derived folder aside; returns the new name.
pub fn set_aside(path: &Path) -> Result<PathBuf, OutDirError> {
    let to = stale_name(path);
    std::fs::rename(path, &to).map_err(io(path))?;
    eprintln!(
        "note: {} is stale after this run: renamed to {}",
        path.display(),
        to.display()
    );
    Ok(to)
}

/// Removes what `dir`'s manifest lists (files, then its listed sub-folders the same way), then
/// the manifest; sub-folders that other kinkseg commands wrote inside it (with a manifest of
/// their own) are removed the same way. Whatever else is left, the user's, stays; a folder
/// that still holds something is then renamed aside when `rename_if_left` (so that a new run
/// gets an empty folder and nothing is lost), else kept. Nothing outside a manifest is removed.
fn remove_listed(dir: &Path, rename_if_left: bool) -> Result<(), OutDirError> {
    let Some(m) = Manifest::read(dir)? else {
        return Ok(());
    };
    // Never under a live writer's feet (another run writing a sub-folder of this one); a
    // stale lock (its writer gone) goes with the folder's other listed files.
    live_lock(dir)?;
    let lock = dir.join(LOCK);
    if std::fs::read_to_string(&lock)
        .ok()
        .and_then(|t| toml::from_str::<LockFile>(&t).ok())
        .is_some()
    {
        std::fs::remove_file(&lock).map_err(io(&lock))?;
    }
    for f in &m.files {
        let p = dir.join(f);
        match std::fs::symlink_metadata(&p) {
            Ok(meta) if meta.is_file() || meta.file_type().is_symlink() => {
                std::fs::remove_file(&p).map_err(io(&p))?;
            }
            _ => {}
        }
    }
    let mut subs: BTreeSet<String> = m.dirs.clone();
    for name in entries(dir)? {
        if dir.join(&name).join(MANIFEST).is_file() {
            subs.insert(name);
        }
    }
    for d in &subs {
        let p = dir.join(d);
        if p.is_dir() && !p.is_symlink() {
            remove_listed(&p, true)?;
        }
    }
    for p in stale_temporaries(dir) {
        let _ = std::fs::remove_file(p);
    }
    let mp = dir.join(MANIFEST);
    std::fs::remove_file(&mp).map_err(io(&mp))?;
    if entries(dir)?.is_empty() && !dir.join(LOCK).exists() {
        std::fs::remove_dir(dir).map_err(io(dir))?;
    } else if rename_if_left && !dir.join(LOCK).exists() {
        set_aside(dir)?;
    }
    Ok(())
}

/// Refuses when any kinkseg output folder below `dir` has a live writer.
fn unlocked_below(dir: &Path) -> Result<(), OutDirError> {
    for name in entries(dir)? {
        let p = dir.join(&name);
        if p.is_dir() && !p.is_symlink() && p.join(MANIFEST).is_file() {
            live_lock(&p)?;
            unlocked_below(&p)?;
        }
    }
    Ok(())
}

/// Refuses a folder that a live writer holds (a lock of another host counts as live).
fn live_lock(dir: &Path) -> Result<(), OutDirError> {
    let lock = dir.join(LOCK);
    if let Ok(text) = std::fs::read_to_string(&lock)
        && let Ok(o) = toml::from_str::<LockFile>(&text)
        && (o.host != host_name() || pid_alive(o.pid))
    {
        return Err(o.held(dir, lock));
    }
    Ok(())
}

/// Refuses an input that lies inside `dir` (which a run is about to replace).
pub fn refuse_input_inside(input: &Path, dir: &Path) -> Result<(), OutDirError> {
    let (Ok(i), Ok(d)) = (input.canonicalize(), dir.canonicalize()) else {
        return Ok(());
    };
    if i.starts_with(&d) {
        return Err(OutDirError::InputInside {
            input: input.to_path_buf(),
            dir: dir.to_path_buf(),
        });
    }
    Ok(())
}

impl OutputDir {
    /// Claims `dir` for `command` by the rules of this module. Call it only after every
    /// argument has been validated: this is the first thing that touches the disk.
    pub fn claim(
        dir: &Path,
        command: &str,
        existing: Existing,
        force: bool,
    ) -> Result<Self, OutDirError> {
        if dir.exists() && !dir.is_dir() {
            return Err(OutDirError::NotAFolder(dir.to_path_buf()));
        }
        if let Some(file) = dir.ancestors().skip(1).find(|a| a.exists() && !a.is_dir()) {
            return Err(OutDirError::InsideAFile {
                dir: dir.to_path_buf(),
                file: file.to_path_buf(),
            });
        }
        let fresh = !dir.exists();
        // Look before making anything: a refusal must leave no folder behind.
        if !fresh {
            Self::check(dir, command, existing, force)?;
        }
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let lock = match Lock::acquire(dir, command) {
            Ok(l) => l,
            Err(e) => {
                if fresh {
                    let _ = std::fs::remove_dir(dir);
                }
                return Err(e);
            }
        };
        // Again under the lock: the folder may have changed since the first look.
        let old = Self::check(dir, command, existing, force)?;
        for p in stale_temporaries(dir) {
            std::fs::remove_file(&p).map_err(io(&p))?;
        }
        let manifest = match (old, existing) {
            (Some(m), Existing::Continue) => m,
            (Some(m), _) => {
                eprintln!(
                    "replacing the earlier `kinkseg {}` output in {} ({} files it wrote)",
                    m.command,
                    dir.display(),
                    m.files.len()
                );
                Self::replace(dir, &m)?;
                Self::new_manifest(command)
            }
            (None, _) => Self::new_manifest(command),
        };
        let out = Self {
            dir: dir.to_path_buf(),
            manifest,
            created: fresh,
            lock: Some(lock),
        };
        out.manifest.write(&out.dir)?;
        Ok(out)
    }

    /// The refusals of [`OutputDir::claim`] without touching the disk, for a command to call
    /// as soon as its arguments are known (before a long computation, or before writing
    /// anything else such as a drive file's sibling).
    pub fn preflight(
        dir: &Path,
        command: &str,
        existing: Existing,
        force: bool,
    ) -> Result<(), OutDirError> {
        if !dir.exists() {
            return Ok(());
        }
        if !dir.is_dir() {
            return Err(OutDirError::NotAFolder(dir.to_path_buf()));
        }
        Self::check(dir, command, existing, force)?;
        live_lock(dir)
    }

    fn new_manifest(command: &str) -> Manifest {
        Manifest {
            command: command.into(),
            version: env!("CARGO_PKG_VERSION").into(),
            created: utc_now(),
            files: BTreeSet::new(),
            dirs: BTreeSet::new(),
        }
    }

    /// The refusals, and the manifest of the output already there.
    fn check(
        dir: &Path,
        command: &str,
        existing: Existing,
        force: bool,
    ) -> Result<Option<Manifest>, OutDirError> {
        let manifest = Manifest::read(dir)?;
        let listed = foreign_entries(dir)?;
        match &manifest {
            None if listed.is_empty() => Ok(None),
            None if force => Ok(None),
            None => Err(OutDirError::Foreign {
                dir: dir.to_path_buf(),
                example: listed[0].clone(),
            }),
            Some(m) if m.command != command => Err(OutDirError::OtherCommand {
                dir: dir.to_path_buf(),
                found: m.command.clone(),
                wanted: command.into(),
            }),
            Some(m) => match existing {
                Existing::RefuseUnlessForced if !force => Err(OutDirError::Own {
                    dir: dir.to_path_buf(),
                    command: command.into(),
                    hint: ": give --force to replace it (only the files it wrote are removed)"
                        .into(),
                }),
                _ => Ok(Some(m.clone())),
            },
        }
    }

    /// Removes an earlier output's files; its derived folders are set aside.
    fn replace(dir: &Path, m: &Manifest) -> Result<(), OutDirError> {
        // Every live writer below first, before a single file goes.
        unlocked_below(dir)?;
        for f in &m.files {
            let p = dir.join(f);
            if let Ok(meta) = std::fs::symlink_metadata(&p)
                && (meta.is_file() || meta.file_type().is_symlink())
            {
                std::fs::remove_file(&p).map_err(io(&p))?;
            }
        }
        for d in &m.dirs {
            let p = dir.join(d);
            if p.is_dir() && !p.is_symlink() {
                remove_listed(&p, true)?;
            }
        }
        for name in entries(dir)? {
            let p = dir.join(&name);
            if !p.is_dir() || p.is_symlink() {
                continue;
            }
            let inner = Manifest::read(&p)?;
            if inner.as_ref().is_some_and(|i| i.command == m.command) {
                // The same command's own nested output (analysis/trapping): replaced with it.
                remove_listed(&p, true)?;
            } else if DERIVED.contains(&name.as_str()) || inner.is_some() {
                set_aside(&p)?;
            }
        }
        Ok(())
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.dir
    }

    /// The manifest as it stands.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// Names `name` (relative) as this command's output and returns its path; refuses a file
    /// in the way that the tool did not write.
    pub fn file(&mut self, name: &str) -> Result<PathBuf, OutDirError> {
        self.files([name])?;
        Ok(self.dir.join(name))
    }

    /// Names several files at once (one manifest write: for thousands of frames).
    pub fn files<I, S>(&mut self, names: I) -> Result<(), OutDirError>
    where
        I: IntoIterator<Item = S>,
        S: AsRef<str>,
    {
        let mut added = false;
        for name in names {
            let name = name.as_ref();
            debug_assert!(is_plain_name(name), "{name}");
            if self.manifest.files.contains(name) {
                continue;
            }
            let p = self.dir.join(name);
            if std::fs::symlink_metadata(&p).is_ok() {
                return Err(OutDirError::NotOurs(p));
            }
            self.manifest.files.insert(name.to_string());
            added = true;
        }
        if added {
            self.manifest.write(&self.dir)?;
        }
        Ok(())
    }

    /// Takes files already there as this command's own, after the caller has verified that the
    /// tool wrote them (a resume whose checkpoint checksum holds adopts a folder written before
    /// manifests existed).
    pub fn adopt(&mut self, names: &[&str]) -> Result<(), OutDirError> {
        for n in names {
            if self.dir.join(n).exists() {
                self.manifest.files.insert((*n).to_string());
            }
        }
        self.manifest.write(&self.dir)
    }

    /// Forgets a file the command removed itself (a spool converted at the end).
    pub fn forget(&mut self, name: &str) -> Result<(), OutDirError> {
        if self.manifest.files.remove(name) {
            self.manifest.write(&self.dir)?;
        }
        Ok(())
    }

    /// Names a sub-folder that this command makes and another command writes (the demo's
    /// `sim/`); returns its path. A sub-folder in the way that the tool did not make is refused.
    pub fn subdir(&mut self, name: &str) -> Result<PathBuf, OutDirError> {
        let p = self.dir.join(name);
        if !self.manifest.dirs.contains(name) {
            if std::fs::symlink_metadata(&p).is_ok()
                && !(p.is_dir()
                    && !p.is_symlink()
                    && (p.join(MANIFEST).is_file() || foreign_entries(&p)?.is_empty()))
            {
                return Err(OutDirError::NotOurs(p));
            }
            self.manifest.dirs.insert(name.to_string());
            self.manifest.write(&self.dir)?;
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests;
