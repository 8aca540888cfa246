//! Waiting for a program's inputs to change. Editors often save by writing a new file
//! and renaming it over the old one, which a watch on the file itself would miss
//! (the watched inode is gone): so we watch the *folders* of the inputs, without
//! recursion, and keep only the events that name one of the inputs. A debouncer
//! folds the bursts of one save (truncate, write, rename) into one change. Reading
//! a file raises events too (our own builds read the inputs), so a file counts as
//! changed only when its contents differ from when [`Watcher::watch`] was called.

use std::collections::{BTreeMap, BTreeSet};
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, channel};
use std::time::Duration;

use notify_debouncer_mini::notify::{self, RecommendedWatcher, RecursiveMode};
use notify_debouncer_mini::{DebounceEventResult, Debouncer, new_debouncer};

/// Watches the folders of a set of files.
pub struct Watcher {
    debouncer: Debouncer<RecommendedWatcher>,
    events: Receiver<DebounceEventResult>,
    /// Folders watched now (canonical).
    folders: BTreeSet<PathBuf>,
    /// The files that matter (canonical folder joined with the file name), each
    /// with a fingerprint of its contents when watched (`None`: unreadable).
    files: BTreeMap<PathBuf, Option<u64>>,
}

/// A fingerprint of a file's bytes; `None` if it cannot be read (e.g. missing).
fn fingerprint(file: &Path) -> Option<u64> {
    let bytes = std::fs::read(file).ok()?;
    let mut h = std::hash::DefaultHasher::new();
    bytes.hash(&mut h);
    Some(h.finish())
}

/// A folder that could not be watched, and why.
#[derive(Debug)]
pub struct WatchError {
    pub folder: PathBuf,
    pub reason: String,
}

impl std::fmt::Display for WatchError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot watch {}: {}", self.folder.display(), self.reason)
    }
}

/// `file` as the watcher names it: its folder canonical (symlinks and `..` gone,
/// as in event paths), its name as given. `None` without a file name.
fn key(file: &Path) -> Option<PathBuf> {
    let name = file.file_name()?;
    let folder = match file.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let folder = std::fs::canonicalize(folder).ok()?;
    Some(folder.join(name))
}

impl Watcher {
    /// A watcher that folds changes closer together than `debounce` into one.
    pub fn new(debounce: Duration) -> Result<Watcher, String> {
        let (tx, events) = channel();
        let debouncer = new_debouncer(debounce, tx).map_err(|e| e.to_string())?;
        Ok(Watcher {
            debouncer,
            events,
            folders: BTreeSet::new(),
            files: BTreeMap::new(),
        })
    }

    /// Watch exactly these files from now on (their folders: see the module
    /// comment), as their contents are now. Folders no longer needed are let go. Returns the folders that
    /// could not be watched; the others are watched regardless.
    pub fn watch(&mut self, files: &[PathBuf]) -> Vec<WatchError> {
        let keys: BTreeSet<PathBuf> = files.iter().filter_map(|f| key(f)).collect();
        let folders: BTreeSet<PathBuf> = keys
            .iter()
            .filter_map(|k| k.parent().map(Path::to_path_buf))
            .collect();
        let mut errors = Vec::new();
        for gone in self.folders.difference(&folders) {
            let _ = self.debouncer.watcher().unwatch(gone);
        }
        let mut watched = BTreeSet::new();
        for f in &folders {
            if self.folders.contains(f) {
                watched.insert(f.clone());
                continue;
            }
            match self
                .debouncer
                .watcher()
                .watch(f, RecursiveMode::NonRecursive)
            {
                Ok(()) => {
                    watched.insert(f.clone());
                }
                Err(e) => errors.push(WatchError {
                    folder: f.clone(),
                    reason: e.to_string(),
                }),
            }
        }
        self.folders = watched;
        self.files = keys
            .into_iter()
            .map(|k| (k.clone(), fingerprint(&k)))
            .collect();
        errors
    }

    /// The files watched (canonical folder and name).
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        self.files.keys().map(PathBuf::as_path)
    }

    /// Block until the contents of a watched file change (it is written, created,
    /// renamed onto or removed); returns those that changed, sorted. `Err` when the
    /// watcher has stopped or reports an error.
    pub fn wait(&self) -> Result<Vec<PathBuf>, String> {
        loop {
            let batch = self
                .events
                .recv()
                .map_err(|_| "the file watcher stopped".to_string())?;
            let events = batch.map_err(|e: notify::Error| e.to_string())?;
            let changed: BTreeSet<PathBuf> = events
                .into_iter()
                .map(|e| e.path)
                .filter(|p| {
                    self.files
                        .get(p)
                        .is_some_and(|before| fingerprint(p) != *before)
                })
                .collect();
            if !changed.is_empty() {
                return Ok(changed.into_iter().collect());
            }
        }
    }
}
