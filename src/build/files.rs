//! Writing outputs: a field's files appear all together or not at all.
//!
//! [`write_set`] writes every file of a set into a staging folder beside the outputs
//! (`DIR/.stmc-tmp-PID/`, each file under its final name, so a temporary name is
//! never longer than the final one), checks that nothing is in the way, and only then
//! renames them into place in one quick final phase. If a rename fails, the ones
//! already done are rolled back (the previous files are kept in the staging folder
//! until the set is complete). The staging folder is then removed.
//!
//! An interrupt (SIGINT/SIGTERM) calls [`on_interrupt`], which waits for a final
//! rename phase in progress to finish, removes the staging folders of this process
//! and exits: no mixed set and no temporary files. What remains is a crash or
//! SIGKILL during the rename phase itself (milliseconds: a few renames), which can
//! leave part of the new set in place and the previous files in the staging folder;
//! the next build into that folder removes staging folders whose process is gone.

use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// Staging folders start with this; anything in an output folder that starts with it
/// is ours.
pub const STAGING_PREFIX: &str = ".stmc-tmp-";

/// The staging folders this process has open. Held locked through each final rename
/// phase, so an interrupt never lands in the middle of one.
static STAGING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn staging() -> MutexGuard<'static, Vec<PathBuf>> {
    STAGING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Why a file could not be written: the exact file and the reason.
#[derive(Debug)]
pub struct WriteError {
    pub path: PathBuf,
    pub reason: String,
}

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.reason)
    }
}

impl std::error::Error for WriteError {}

/// Remove outputs of another kind that a new set replaces (a field that became
/// time-varying leaves no `NAME.png` a projector could still show, nor a static
/// one a `NAME.frames/`); files or folders, each if it exists.
pub fn remove_replaced(dir: &Path, names: &[String]) -> Result<(), WriteError> {
    for n in names {
        let p = dir.join(n);
        let gone = match std::fs::symlink_metadata(&p) {
            Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(e),
            Ok(m) if m.is_dir() => std::fs::remove_dir_all(&p),
            Ok(_) => std::fs::remove_file(&p),
        };
        gone.map_err(|e| fail(&p, &e))?;
    }
    Ok(())
}

fn fail(path: &Path, e: &io::Error) -> WriteError {
    WriteError {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// For the signal handler: wait until no final rename phase is running, remove this
/// process's staging folders, then exit the process with `code`, the lock still
/// held so no new set starts.
pub fn on_interrupt(code: i32) -> ! {
    let guard = staging();
    for dir in guard.iter() {
        let _ = std::fs::remove_dir_all(dir);
    }
    std::process::exit(code)
}

/// Whether process `pid` is still running; `true` when it cannot be told.
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return true;
    }
    proc.join(pid.to_string()).exists()
}

/// Remove what earlier runs of ours left in `dir`: staging folders of processes that
/// are gone, and the `.NAME.tmpPID` files of earlier versions.
pub fn remove_stale(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let me = std::process::id();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if let Some(pid) = name.strip_prefix(STAGING_PREFIX) {
            // `PID`, or `PID-spool-N` for a spool (`Spool`).
            let pid: Option<u32> = pid.split('-').next().and_then(|p| p.parse().ok());
            if pid.is_some_and(|p| p != me && !alive(p)) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        } else if let Some(pid) = old_style_temporary(&name)
            && pid != me
            && !alive(pid)
            && e.file_type().is_ok_and(|t| t.is_file())
        {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// `.NAME.EXT.tmpPID` with one of our extensions: the temporaries of earlier versions.
fn old_style_temporary(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let (stem, pid) = rest.rsplit_once(".tmp")?;
    let ours = [".png", ".report.json", ".report.md", ".map.f32"];
    if !ours.iter().any(|x| stem.ends_with(x)) || pid.is_empty() {
        return None;
    }
    pid.parse().ok()
}

/// Write the files `(name, bytes)` into `dir` (created if missing) as one set: all
/// of them, or (on any failure) none, with the previous files left as they were.
pub fn write_set(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<Vec<PathBuf>, WriteError> {
    write_set_with_folders(dir, files, &[])
}

/// Files `(name, bytes)`, as a set or a folder holds them.
pub type Files = Vec<(String, Vec<u8>)>;

/// [`write_set`], with folders of files (a volume's slices, `NAME.z/0000.png …`) in
/// the same set: each folder is staged whole and renamed into place as one entry,
/// replacing the previous folder of that name.
pub fn write_set_with_folders(
    dir: &Path,
    files: &[(String, Vec<u8>)],
    folders: &[(String, Files)],
) -> Result<Vec<PathBuf>, WriteError> {
    let refs: Vec<(String, FileRefs)> = folders
        .iter()
        .map(|(n, f)| {
            (
                n.clone(),
                f.iter()
                    .map(|(m, b)| (m.clone(), Content::Bytes(b.as_slice())))
                    .collect(),
            )
        })
        .collect();
    write_set_with_folder_refs(dir, files, &refs)
}

/// What a file of a folder holds: bytes in memory, or a file already written in
/// a [`Spool`] (staged by a hard link where it can be, else a copy).
#[derive(Clone, Copy)]
pub enum Content<'a> {
    Bytes(&'a [u8]),
    /// The file of this name in the spool.
    Spooled(&'a Spool, &'a str),
}

/// Files `(name, content)` borrowed: a frame sequence names one image under many
/// frames' names without copying it in memory.
pub type FileRefs<'a> = Vec<(String, Content<'a>)>;

/// [`write_set_with_folders`], the folders' files borrowed or spooled.
pub fn write_set_with_folder_refs(
    dir: &Path,
    files: &[(String, Vec<u8>)],
    folders: &[(String, FileRefs)],
) -> Result<Vec<PathBuf>, WriteError> {
    let entries: Vec<(&str, Entry)> = files
        .iter()
        .map(|(n, b)| (n.as_str(), Entry::File(b)))
        .chain(folders.iter().map(|(n, f)| (n.as_str(), Entry::Folder(f))))
        .collect();
    std::fs::create_dir_all(dir).map_err(|e| fail(dir, &e))?;
    remove_stale(dir);
    let stage = dir.join(format!("{STAGING_PREFIX}{}", std::process::id()));
    {
        let mut open = staging();
        let _ = std::fs::remove_dir_all(&stage);
        std::fs::create_dir(&stage).map_err(|e| fail(&stage, &e))?;
        open.push(stage.clone());
    }
    let result = stage_and_commit(dir, &stage, &entries);
    let mut open = staging();
    let _ = std::fs::remove_dir_all(&stage);
    open.retain(|d| d != &stage);
    result
}

/// A folder of files written one by one while a build runs (a sequence's
/// encoded frames, so they are never all held in memory), beside the outputs
/// they will join: `DIR/.stmc-tmp-PID-spool-N/`. It is no output: a set staged
/// later takes its files ([`Content::Spooled`]), and the folder is removed when
/// the spool is dropped, by an interrupt ([`on_interrupt`]) or, after a crash,
/// by the next build into `DIR` ([`remove_stale`]). A write that fails is kept
/// and returned by [`Spool::check`], so the set is then refused whole.
pub struct Spool {
    dir: PathBuf,
    /// The output folder, when the spool had to create it: removed again on drop
    /// if nothing else was written into it.
    created: Option<PathBuf>,
    error: Mutex<Option<WriteError>>,
    /// Files already hard-linked into a staged set: any further name is a copy.
    lent: Mutex<std::collections::HashSet<String>>,
}

impl Spool {
    /// A new spool in `near` (created if missing). On failure the spool holds the
    /// error and takes no files.
    pub fn new(near: &Path) -> Spool {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let dir = near.join(format!("{STAGING_PREFIX}{}-spool-{n}", std::process::id()));
        let created = (!near.exists()).then(|| near.to_path_buf());
        let made = std::fs::create_dir_all(near).and_then(|()| {
            remove_stale(near);
            let mut open = staging();
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir(&dir)?;
            open.push(dir.clone());
            Ok(())
        });
        Spool {
            error: Mutex::new(made.err().map(|e| fail(&dir, &e))),
            dir,
            created,
            lent: Mutex::default(),
        }
    }

    /// A spool that takes no files and fails its [`Spool::check`] with `why`
    /// (a sequence built to be verified, never written).
    pub fn refused(why: &str) -> Spool {
        Spool {
            dir: PathBuf::new(),
            created: None,
            error: Mutex::new(Some(WriteError {
                path: PathBuf::new(),
                reason: why.to_string(),
            })),
            lent: Mutex::default(),
        }
    }

    /// Stage the spooled file `name` at `path`: a hard link the first time (no
    /// bytes move), a copy for each further name of it (so no two outputs share
    /// an inode) or where links do not work (another file system).
    fn stage(&self, name: &str, path: &Path) -> io::Result<()> {
        let from = self.path(name);
        let mut lent = self.lent.lock().unwrap_or_else(|e| e.into_inner());
        if !lent.contains(name) && std::fs::hard_link(&from, path).is_ok() {
            lent.insert(name.to_string());
            return Ok(());
        }
        drop(lent);
        std::fs::copy(&from, path)?;
        std::fs::File::open(path)?.sync_all()
    }

    /// Where the file `name` is (or would be) spooled.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Write the file `name`; after a failure (this one or an earlier one)
    /// nothing more is written.
    pub fn put(&self, name: &str, bytes: &[u8]) {
        if self.lock().is_some() {
            return;
        }
        if let Err(e) = write_file(&self.path(name), bytes) {
            self.lock().get_or_insert(fail(&self.path(name), &e));
        }
    }

    /// The first write that failed, if any.
    pub fn check(&self) -> Result<(), WriteError> {
        match &*self.lock() {
            Some(e) => Err(WriteError {
                path: e.path.clone(),
                reason: e.reason.clone(),
            }),
            None => Ok(()),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Option<WriteError>> {
        self.error.lock().unwrap_or_else(|e| e.into_inner())
    }
}

impl Drop for Spool {
    fn drop(&mut self) {
        if self.dir.as_os_str().is_empty() {
            return; // refused: nothing was made
        }
        let mut open = staging();
        let _ = std::fs::remove_dir_all(&self.dir);
        open.retain(|d| d != &self.dir);
        if let Some(d) = &self.created {
            // Only if empty: the outputs may have been written there since.
            let _ = std::fs::remove_dir(d);
        }
    }
}

/// One entry of a set: a file's bytes, or a folder of files.
enum Entry<'a> {
    File(&'a [u8]),
    Folder(&'a [(String, Content<'a>)]),
}

fn write_file(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

fn stage_and_commit(
    dir: &Path,
    stage: &Path,
    files: &[(&str, Entry)],
) -> Result<Vec<PathBuf>, WriteError> {
    let finals: Vec<PathBuf> = files.iter().map(|(n, _)| dir.join(n)).collect();
    // 1. Everything into the staging folder, under the final names.
    for ((name, entry), path) in files.iter().zip(&finals) {
        let tmp = stage.join(name);
        match entry {
            Entry::File(bytes) => write_file(&tmp, bytes).map_err(|e| fail(path, &e))?,
            Entry::Folder(inner) => {
                std::fs::create_dir(&tmp).map_err(|e| fail(path, &e))?;
                for (n, content) in inner.iter() {
                    match content {
                        Content::Bytes(bytes) => write_file(&tmp.join(n), bytes),
                        Content::Spooled(spool, name) => spool.stage(name, &tmp.join(n)),
                    }
                    .map_err(|e| fail(&path.join(n), &e))?;
                }
            }
        }
    }
    // 2. Nothing in the way: a folder where a file goes, a file where a folder goes.
    for ((_, entry), path) in files.iter().zip(&finals) {
        if let Ok(m) = std::fs::symlink_metadata(path) {
            let folder = matches!(entry, Entry::Folder(_));
            if m.is_dir() != folder {
                return Err(WriteError {
                    path: path.clone(),
                    reason: if folder {
                        "is a file, in the way of the output folder".into()
                    } else {
                        "is a directory, in the way of the output file".into()
                    },
                });
            }
        }
    }
    // 3. The quick final phase: renames only, rolled back on failure.
    let _phase = staging();
    let old = stage.join("old");
    std::fs::create_dir(&old).map_err(|e| fail(&old, &e))?;
    let mut done: Vec<(usize, bool)> = Vec::new();
    for (k, ((name, _), path)) in files.iter().zip(&finals).enumerate() {
        let had_old = std::fs::symlink_metadata(path).is_ok();
        let step = (|| {
            if had_old {
                std::fs::rename(path, old.join(name))?;
            }
            if let Err(e) = std::fs::rename(stage.join(name), path) {
                if had_old {
                    let _ = std::fs::rename(old.join(name), path);
                }
                return Err(e);
            }
            Ok(())
        })();
        if let Err(e) = step {
            for &(j, had) in done.iter().rev() {
                let (name, path) = (files[j].0, &finals[j]);
                if had {
                    let _ = std::fs::remove_dir_all(path);
                    let _ = std::fs::remove_file(path);
                    let _ = std::fs::rename(old.join(name), path);
                } else {
                    let _ = std::fs::remove_dir_all(path);
                    let _ = std::fs::remove_file(path);
                }
            }
            return Err(fail(path, &e));
        }
        done.push((k, had_old));
    }
    Ok(finals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_style_temporaries_are_recognised() {
        assert_eq!(old_style_temporary(".turn90.paths.png.tmp123"), Some(123));
        assert_eq!(old_style_temporary(".f.g.map.f32.tmp7"), Some(7));
        assert_eq!(old_style_temporary(".notes.txt.tmp123"), None);
        assert_eq!(old_style_temporary("turn90.png"), None);
        assert_eq!(old_style_temporary(".turn90.png.tmp"), None);
    }

    #[test]
    fn a_folder_is_replaced_whole_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("stmc-folders-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let slices = |v: &str, n: usize| {
            vec![(
                "v.z".to_string(),
                (0..n)
                    .map(|i| (format!("{i:04}.png"), v.as_bytes().to_vec()))
                    .collect::<Vec<_>>(),
            )]
        };
        let side = |v: &str| vec![("v.z.json".to_string(), v.as_bytes().to_vec())];
        write_set_with_folders(&dir, &side("one"), &slices("one", 3)).unwrap();
        // A smaller set replaces the folder: no slice of the old one stays.
        write_set_with_folders(&dir, &side("two"), &slices("two", 2)).unwrap();
        let mut names: Vec<_> = std::fs::read_dir(dir.join("v.z"))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["0000.png", "0001.png"]);
        assert_eq!(std::fs::read(dir.join("v.z/0001.png")).unwrap(), b"two");
        // A slice that cannot be staged: nothing of the new set appears.
        let mut bad = slices("three", 2);
        bad[0].1.push(("x/y.png".to_string(), b"x".to_vec()));
        assert!(write_set_with_folders(&dir, &side("three"), &bad).is_err());
        assert_eq!(std::fs::read(dir.join("v.z.json")).unwrap(), b"two");
        assert_eq!(std::fs::read(dir.join("v.z/0000.png")).unwrap(), b"two");
        let left = std::fs::read_dir(&dir).unwrap().count();
        assert_eq!(left, 2);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_failed_write_leaves_the_previous_set() {
        let dir = std::env::temp_dir().join(format!("stmc-files-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let set = |v: &str| {
            vec![
                ("a.png".to_string(), v.as_bytes().to_vec()),
                ("b.png".to_string(), v.as_bytes().to_vec()),
            ]
        };
        write_set(&dir, &set("one")).unwrap();
        // A file that cannot be staged: nothing of the new set appears.
        let mut bad = set("two");
        bad.push(("c/d.png".to_string(), b"x".to_vec()));
        assert!(write_set(&dir, &bad).is_err());
        assert_eq!(std::fs::read(dir.join("a.png")).unwrap(), b"one");
        assert_eq!(std::fs::read(dir.join("b.png")).unwrap(), b"one");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(left.len(), 2, "{left:?}");
        std::fs::remove_dir_all(&dir).ok();
    }
    /// Spooled files join a set as its folder's files (one of them under two
    /// names: the second a copy, not a link); a spool whose write failed refuses
    /// the set whole; a dropped spool leaves nothing, not even the output folder
    /// it had to create.
    #[test]
    fn spooled_files_join_a_set_whole_or_not_at_all() {
        let dir = std::env::temp_dir().join(format!("stmc-spool-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let spool = Spool::new(&dir);
        spool.put("a", b"one");
        spool.put("b", b"two");
        spool.check().unwrap();
        let folder = |s: &'static str| {
            vec![(
                "f".to_string(),
                vec![
                    ("0.png".to_string(), Content::Spooled(&spool, s)),
                    ("1.png".to_string(), Content::Spooled(&spool, s)),
                    ("2.png".to_string(), Content::Spooled(&spool, "b")),
                ],
            )]
        };
        let side = vec![("f.json".to_string(), b"{}".to_vec())];
        write_set_with_folder_refs(&dir, &side, &folder("a")).unwrap();
        let read = |n: &str| std::fs::read(dir.join("f").join(n)).unwrap();
        assert_eq!(
            (read("0.png"), read("1.png")),
            (b"one".to_vec(), b"one".to_vec())
        );
        assert_eq!(read("2.png"), b"two");
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let links = |n: &str| std::fs::metadata(dir.join("f").join(n)).unwrap().nlink();
            // `0.png` shares the spooled file's inode (until the spool goes); the
            // second name is a copy of its own.
            assert_eq!((links("0.png"), links("1.png")), (2, 1));
        }
        // A write that failed: the set is refused, the previous one stays.
        let bad = Spool::new(&dir);
        bad.put("x/y.png", b"z");
        bad.put("c", b"three");
        assert!(bad.check().is_err());
        assert!(!bad.path("c").exists(), "nothing after a failure");
        drop(bad);
        drop(spool);
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, ["f", "f.json"]);
        std::fs::remove_dir_all(&dir).ok();
        // A spool that created its folder removes it when nothing else came.
        let fresh = dir.join("new");
        let _ = std::fs::remove_dir_all(&dir);
        drop(Spool::new(&fresh));
        assert!(!fresh.exists());
        std::fs::remove_dir_all(&dir).ok();
    }
}
