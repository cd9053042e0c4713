//! Atomic writes: a reader sees either the old complete file or folder or the new complete one,
//! never a half-written one, and a failed write leaves the old one and no temporary behind.
//!
//! - [`write_file_with`] / [`write_file`]: the bytes go to a temporary file beside the target
//!   (`.NAME.PID-N.partial`), which is flushed, synced and renamed over the target.
//! - [`StagedDir`]: a folder built under a hidden sibling (`.NAME.stage-XXXXXX/NAME`) and
//!   renamed into place by [`StagedDir::publish`]; [`OnExisting`] says what happens to a
//!   folder already at the target. Dropping an unpublished [`StagedDir`] removes what was
//!   staged. [`publish_dir`] does both steps around a closure.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::StoreError;

/// The folder `path` lives in (`.` for a bare name).
fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or_else(|| Path::new("."))
}

/// The last component of `path` as text (`out` when it has none).
fn name_of(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into())
}

/// A temporary file removed on drop unless it was renamed into place.
struct PartialFile {
    path: PathBuf,
    file: File,
    placed: bool,
}

impl PartialFile {
    /// Creates `.NAME.PID-N.partial` beside `target` (permissions as for any new file).
    fn beside(target: &Path) -> Result<Self, StoreError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let (parent, name) = (parent_of(target), name_of(target));
        loop {
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let path = parent.join(format!(".{name}.{}-{n}.partial", std::process::id()));
            match File::options().write(true).create_new(true).open(&path) {
                Ok(file) => {
                    return Ok(Self {
                        path,
                        file,
                        placed: false,
                    });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(StoreError::new(&path, e)),
            }
        }
    }
}

impl Drop for PartialFile {
    fn drop(&mut self) {
        if !self.placed {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Writes the file `path` atomically: `write` fills a temporary file beside it, which is then
/// flushed, synced and renamed over `path` (replacing an existing file). The folder `path` is
/// in must exist.
///
/// # Errors
/// `write`'s error, or a [`StoreError`] naming the temporary file (create, sync) or `path`
/// (rename). On any error `path` is untouched and the temporary file is removed.
pub fn write_file_with<E: From<StoreError>>(
    path: &Path,
    write: impl FnOnce(&mut File) -> Result<(), E>,
) -> Result<(), E> {
    let mut partial = PartialFile::beside(path)?;
    write(&mut partial.file)?;
    partial
        .file
        .flush()
        .and_then(|()| partial.file.sync_all())
        .map_err(StoreError::at(&partial.path))?;
    std::fs::rename(&partial.path, path).map_err(StoreError::at(path))?;
    partial.placed = true;
    Ok(())
}

/// Writes `bytes` to `path` atomically (see [`write_file_with`]).
///
/// # Errors
/// A [`StoreError`] naming the file that failed; `path` is then untouched.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
    write_file_with(path, |file| {
        file.write_all(bytes).map_err(StoreError::at(path))
    })
}

/// What [`StagedDir::publish`] does when something already exists at the target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnExisting {
    /// Move the old folder aside, rename the new one into place, then remove the old one (if
    /// the second rename fails the old one is moved back).
    Replace,
    /// Keep the existing folder and discard the staged one (also when another process
    /// published the target between the check and the rename).
    Keep,
    /// Discard the staged folder and fail with [`std::io::ErrorKind::AlreadyExists`].
    Fail,
}

/// What [`StagedDir::publish`] did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Published {
    /// The staged folder is now at the target.
    Placed,
    /// A folder already at the target was kept ([`OnExisting::Keep`]).
    Kept,
}

/// A folder built under a hidden sibling of its target and renamed into place by
/// [`StagedDir::publish`]; dropped unpublished, everything staged is removed.
#[derive(Debug)]
pub struct StagedDir {
    /// `.NAME.stage-XXXXXX` beside the target: holds the staged folder and, while replacing,
    /// the old one.
    holder: tempfile::TempDir,
    /// `holder/NAME`: what becomes the target.
    staged: PathBuf,
    /// The final path.
    target: PathBuf,
}

impl StagedDir {
    /// Stages an empty folder for `target` (creating `target`'s parent folders).
    ///
    /// # Errors
    /// A [`StoreError`] naming the folder that could not be created.
    pub fn new(target: &Path) -> Result<Self, StoreError> {
        let staged = Self::unmade(target)?;
        std::fs::create_dir(&staged.staged).map_err(StoreError::at(&staged.staged))?;
        Ok(staged)
    }

    /// Like [`StagedDir::new`], but [`StagedDir::path`] does not exist yet: for writers that
    /// create their folder themselves (and refuse an existing one).
    ///
    /// # Errors
    /// A [`StoreError`] naming the folder that could not be created.
    pub fn unmade(target: &Path) -> Result<Self, StoreError> {
        let (parent, name) = (parent_of(target), name_of(target));
        std::fs::create_dir_all(parent).map_err(StoreError::at(parent))?;
        let holder = tempfile::Builder::new()
            .prefix(&format!(".{name}.stage-"))
            .tempdir_in(parent)
            .map_err(StoreError::at(parent))?;
        Ok(Self {
            staged: holder.path().join(&name),
            holder,
            target: target.to_path_buf(),
        })
    }

    /// Where to build the folder.
    pub fn path(&self) -> &Path {
        &self.staged
    }

    /// Where [`StagedDir::publish`] puts it.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Renames the staged folder to the target; `on_existing` says what happens to something
    /// already there.
    ///
    /// # Errors
    /// A [`StoreError`] naming the target when a rename fails or, with [`OnExisting::Fail`],
    /// when the target exists; naming the staging folder when it cannot be removed after the
    /// swap. The staged folder is removed on error.
    pub fn publish(self, on_existing: OnExisting) -> Result<Published, StoreError> {
        let target = &self.target;
        if target.symlink_metadata().is_ok() {
            match on_existing {
                OnExisting::Keep => return Ok(Published::Kept),
                OnExisting::Fail => {
                    return Err(StoreError::new(
                        target,
                        std::io::ErrorKind::AlreadyExists.into(),
                    ));
                }
                OnExisting::Replace => {
                    let aside = self.holder.path().join(format!(".{}.old", name_of(target)));
                    std::fs::rename(target, &aside).map_err(StoreError::at(target))?;
                    if let Err(e) = std::fs::rename(&self.staged, target) {
                        let _ = std::fs::rename(&aside, target);
                        return Err(StoreError::new(target, e));
                    }
                    let holder_path = self.holder.path().to_path_buf();
                    self.holder.close().map_err(StoreError::at(&holder_path))?;
                    return Ok(Published::Placed);
                }
            }
        }
        match std::fs::rename(&self.staged, target) {
            Ok(()) => Ok(Published::Placed),
            Err(_) if on_existing == OnExisting::Keep && target.is_dir() => Ok(Published::Kept),
            Err(e) => Err(StoreError::new(target, e)),
        }
    }
}

/// Builds the folder `target` atomically: `fill` writes into an empty staged folder, which is
/// published with `on_existing` only when `fill` succeeds.
///
/// # Errors
/// `fill`'s error or a [`StoreError`] (see [`StagedDir::publish`]); the staged folder is
/// removed and `target` left as it was.
pub fn publish_dir<E: From<StoreError>>(
    target: &Path,
    on_existing: OnExisting,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<Published, E> {
    let staged = StagedDir::new(target)?;
    fill(staged.path())?;
    Ok(staged.publish(on_existing)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[derive(Debug)]
    enum TestError {
        Store,
        Boom,
    }

    impl From<StoreError> for TestError {
        fn from(_: StoreError) -> Self {
            Self::Store
        }
    }

    #[test]
    fn file_is_created_and_an_existing_one_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_file(&p, b"old").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        write_file(&p, b"new").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(names(dir.path()), ["a.txt"]);
    }

    #[test]
    fn failed_file_write_keeps_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_file(&p, b"old").unwrap();
        let err = write_file_with(&p, |file| {
            file.write_all(b"half").unwrap();
            Err(TestError::Boom)
        })
        .unwrap_err();
        assert!(matches!(err, TestError::Boom));
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert_eq!(names(dir.path()), ["a.txt"]);
        // A failed first write leaves nothing at all.
        let q = dir.path().join("b.txt");
        assert!(write_file_with(&q, |_| Err::<(), _>(TestError::Boom)).is_err());
        assert_eq!(names(dir.path()), ["a.txt"]);
    }

    #[test]
    fn file_in_a_missing_folder_names_it() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("missing").join("a.txt");
        let err = write_file(&p, b"x").unwrap_err();
        assert!(err.path.starts_with(dir.path().join("missing")), "{err}");
    }

    fn fill_with(text: &'static str) -> impl FnOnce(&Path) -> Result<(), TestError> {
        move |d| {
            std::fs::write(d.join("f"), text).unwrap();
            Ok(())
        }
    }

    #[test]
    fn folder_is_published_and_replaced() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("sub").join("ds");
        let done = publish_dir(&target, OnExisting::Replace, fill_with("1")).unwrap();
        assert_eq!(done, Published::Placed);
        assert_eq!(std::fs::read(target.join("f")).unwrap(), b"1");
        std::fs::write(target.join("stale"), b"x").unwrap();
        publish_dir(&target, OnExisting::Replace, fill_with("2")).unwrap();
        assert_eq!(names(&target), ["f"]);
        assert_eq!(std::fs::read(target.join("f")).unwrap(), b"2");
        assert_eq!(names(&dir.path().join("sub")), ["ds"]);
    }

    #[test]
    fn failed_fill_keeps_the_old_folder_and_no_staging() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("ds");
        publish_dir(&target, OnExisting::Replace, fill_with("old")).unwrap();
        let err = publish_dir(&target, OnExisting::Replace, |d| {
            std::fs::write(d.join("f"), b"half").unwrap();
            Err(TestError::Boom)
        })
        .unwrap_err();
        assert!(matches!(err, TestError::Boom));
        assert_eq!(std::fs::read(target.join("f")).unwrap(), b"old");
        assert_eq!(names(dir.path()), ["ds"]);
        // Dropping an unpublished staged folder removes it.
        let staged = StagedDir::new(&dir.path().join("other")).unwrap();
        std::fs::write(staged.path().join("f"), b"x").unwrap();
        drop(staged);
        assert_eq!(names(dir.path()), ["ds"]);
    }

    #[test]
    fn keep_and_fail_leave_an_existing_folder_alone() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("ds");
        publish_dir(&target, OnExisting::Fail, fill_with("first")).unwrap();
        let kept = publish_dir(&target, OnExisting::Keep, fill_with("second")).unwrap();
        assert_eq!(kept, Published::Kept);
        let err = publish_dir(&target, OnExisting::Fail, fill_with("third")).unwrap_err();
        assert!(matches!(err, TestError::Store));
        assert_eq!(std::fs::read(target.join("f")).unwrap(), b"first");
        assert_eq!(names(dir.path()), ["ds"]);
    }

    #[test]
    fn unmade_staging_is_created_by_the_writer() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("ds");
        let staged = StagedDir::unmade(&target).unwrap();
        assert!(!staged.path().exists());
        assert_eq!(staged.target(), target);
        std::fs::create_dir(staged.path()).unwrap();
        std::fs::write(staged.path().join("f"), b"x").unwrap();
        assert_eq!(staged.publish(OnExisting::Keep).unwrap(), Published::Placed);
        assert_eq!(names(dir.path()), ["ds"]);
        assert_eq!(std::fs::read(target.join("f")).unwrap(), b"x");
    }
}
