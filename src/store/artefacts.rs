//! [`ArtefactStore`]: where generated scenes, captures and trained maps are kept between runs
//! (by the env's map expert, the demo, `usanet train` and the eval alike), each under
//! `<root>/<kind>/<key>/`, published atomically ([`StagedDir`]: built beside its place, then
//! renamed in, so a killed run leaves no half entry where a later run would take it).

use std::path::{Path, PathBuf};

use super::{ArtefactKey, OnExisting, StagedDir, StoreError, cache_root};

/// What an entry holds; its folder name under the store's root.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ArtefactKind {
    /// A generated scene dataset (`scenes/`).
    Scene,
    /// An RGB-D capture dataset (`captures/`).
    Capture,
    /// A trained map checkpoint (`maps/`).
    Map,
}

impl ArtefactKind {
    /// The folder of this kind under the store's root.
    pub fn folder(self) -> &'static str {
        match self {
            Self::Scene => "scenes",
            Self::Capture => "captures",
            Self::Map => "maps",
        }
    }
}

/// Where an artefact came from.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ArtefactRecord {
    /// Its key.
    pub key: ArtefactKey,
    /// Its folder.
    pub dir: PathBuf,
    /// Whether it was already stored (nothing was made).
    pub reused: bool,
}

/// The artefact store: a root folder (default `$XDG_CACHE_HOME/usanet/store`, else
/// `~/.cache/usanet/store`), or a scratch folder that is never reused.
#[derive(Debug)]
pub struct ArtefactStore {
    root: PathBuf,
    reuse: bool,
    /// Holds the scratch folder of a disabled store until the store is dropped.
    _scratch: Option<tempfile::TempDir>,
}

impl ArtefactStore {
    /// The default root, [`cache_root`]`/store`, or `None` when neither `$XDG_CACHE_HOME` nor
    /// `$HOME` is set.
    pub fn default_root() -> Option<PathBuf> {
        cache_root().map(|r| r.join("store"))
    }

    /// A store at `root` (created on first write).
    pub fn at(root: impl Into<PathBuf>) -> Self {
        Self {
            root: root.into(),
            reuse: true,
            _scratch: None,
        }
    }

    /// A store that never reuses anything: entries go to a temporary folder removed when the
    /// store is dropped.
    ///
    /// # Errors
    /// [`StoreError`] naming the temporary folder when none can be made.
    pub fn disabled() -> Result<Self, StoreError> {
        let scratch = tempfile::Builder::new()
            .prefix("usanet-store-")
            .tempdir()
            .map_err(|e| StoreError::new(std::env::temp_dir(), e))?;
        Ok(Self {
            root: scratch.path().to_path_buf(),
            reuse: false,
            _scratch: Some(scratch),
        })
    }

    /// The folder entries live under.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Whether entries from earlier runs are reused.
    pub fn reuses(&self) -> bool {
        self.reuse
    }

    /// Where the entry `kind/key` lives (whether or not it exists).
    pub fn path(&self, kind: ArtefactKind, key: &ArtefactKey) -> PathBuf {
        self.root.join(kind.folder()).join(key.short())
    }

    /// The complete entry `kind/key` from an earlier run, if there is one (and reuse is on).
    pub fn lookup(&self, kind: ArtefactKind, key: &ArtefactKey) -> Option<PathBuf> {
        let p = self.path(kind, key);
        (self.reuse && p.is_dir()).then_some(p)
    }

    /// Builds the entry `kind/key` atomically: `fill` receives a temporary path beside the
    /// entry (which does not exist yet; `fill` creates it as a folder), and only when `fill`
    /// succeeds is it renamed to the entry's path. A failed `fill` leaves nothing behind. If
    /// another run published the same entry meanwhile, that one is kept (with reuse on).
    ///
    /// # Errors
    /// `fill`'s error, or a [`StoreError`] naming the folder.
    pub fn publish<E: From<StoreError>>(
        &self,
        kind: ArtefactKind,
        key: &ArtefactKey,
        fill: impl FnOnce(&Path) -> Result<(), E>,
    ) -> Result<PathBuf, E> {
        let target = self.path(kind, key);
        let staged = StagedDir::unmade(&target)?;
        fill(staged.path())?;
        let on_existing = if self.reuse {
            OnExisting::Keep
        } else {
            OnExisting::Replace
        };
        staged.publish(on_existing)?;
        Ok(target)
    }

    /// The entry `kind/key`: looked up, else made by `fill` and published.
    ///
    /// # Errors
    /// As [`ArtefactStore::publish`].
    pub fn get_or_make<E: From<StoreError>>(
        &self,
        kind: ArtefactKind,
        key: &ArtefactKey,
        fill: impl FnOnce(&Path) -> Result<(), E>,
    ) -> Result<ArtefactRecord, E> {
        if let Some(dir) = self.lookup(kind, key) {
            return Ok(ArtefactRecord {
                key: key.clone(),
                dir,
                reused: true,
            });
        }
        let dir = self.publish(kind, key, fill)?;
        Ok(ArtefactRecord {
            key: key.clone(),
            dir,
            reused: false,
        })
    }
}

/// Copies the files of `from` (and its sub-folders) into `to`, which must not exist.
fn copy_tree(from: &Path, to: &Path) -> Result<(), StoreError> {
    std::fs::create_dir(to).map_err(|e| StoreError::new(to, e))?;
    for entry in std::fs::read_dir(from).map_err(|e| StoreError::new(from, e))? {
        let entry = entry.map_err(|e| StoreError::new(from, e))?;
        let (src, dst) = (entry.path(), to.join(entry.file_name()));
        let kind = entry.file_type().map_err(|e| StoreError::new(&src, e))?;
        if kind.is_dir() {
            copy_tree(&src, &dst)?;
        } else {
            std::fs::copy(&src, &dst).map_err(|e| StoreError::new(&src, e))?;
        }
    }
    Ok(())
}

impl ArtefactStore {
    /// Stores a copy of the folder `from` as the entry `kind/key` (atomically, as
    /// [`ArtefactStore::publish`]); an entry already there is kept.
    ///
    /// # Errors
    /// A [`StoreError`] naming the file that could not be read or written.
    pub fn import(
        &self,
        kind: ArtefactKind,
        key: &ArtefactKey,
        from: &Path,
    ) -> Result<ArtefactRecord, StoreError> {
        self.get_or_make(kind, key, |tmp| copy_tree(from, tmp))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::KeyHasher;

    fn key(s: &str) -> ArtefactKey {
        let mut h = KeyHasher::new("test");
        h.put_str(s);
        h.finish()
    }

    fn write(tmp: &Path, text: &str) -> Result<(), StoreError> {
        std::fs::create_dir_all(tmp).map_err(|e| StoreError::new(tmp, e))?;
        std::fs::write(tmp.join("w"), text).map_err(|e| StoreError::new(tmp, e))
    }

    #[test]
    fn publish_then_lookup_and_failures_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let store = ArtefactStore::at(dir.path());
        let k = key("a");
        assert!(store.lookup(ArtefactKind::Map, &k).is_none());
        let err = store.publish(ArtefactKind::Map, &k, |tmp| {
            write(tmp, "half")?;
            Err(StoreError::new(tmp, std::io::Error::other("boom")))
        });
        assert!(err.unwrap_err().to_string().contains("boom"));
        assert!(store.lookup(ArtefactKind::Map, &k).is_none());
        assert_eq!(
            std::fs::read_dir(dir.path().join("maps")).unwrap().count(),
            0
        );
        let made = store
            .get_or_make(ArtefactKind::Map, &k, |tmp| write(tmp, "1"))
            .unwrap();
        assert!(!made.reused);
        assert_eq!(made.dir, dir.path().join("maps").join(k.short()));
        assert_eq!(std::fs::read(made.dir.join("w")).unwrap(), b"1");
        let again = store
            .get_or_make(ArtefactKind::Map, &k, |_| -> Result<(), StoreError> {
                panic!("a stored entry is not made again")
            })
            .unwrap();
        assert!(again.reused);
        assert_eq!(again.dir, made.dir);
        assert!(
            store.lookup(ArtefactKind::Capture, &k).is_none(),
            "kinds apart"
        );
        assert!(store.lookup(ArtefactKind::Map, &key("b")).is_none());
    }

    #[test]
    fn import_copies_a_folder_tree_once() {
        let dir = tempfile::tempdir().unwrap();
        let src = dir.path().join("src");
        std::fs::create_dir_all(src.join("sub")).unwrap();
        std::fs::write(src.join("a"), "1").unwrap();
        std::fs::write(src.join("sub/b"), "2").unwrap();
        let store = ArtefactStore::at(dir.path().join("store"));
        let k = key("m");
        let r = store.import(ArtefactKind::Map, &k, &src).unwrap();
        assert!(!r.reused);
        assert_eq!(std::fs::read(r.dir.join("a")).unwrap(), b"1");
        assert_eq!(std::fs::read(r.dir.join("sub/b")).unwrap(), b"2");
        std::fs::write(src.join("a"), "changed").unwrap();
        let again = store.import(ArtefactKind::Map, &k, &src).unwrap();
        assert!(again.reused);
        assert_eq!(std::fs::read(again.dir.join("a")).unwrap(), b"1");
        let missing = store.import(ArtefactKind::Map, &key("n"), &dir.path().join("nope"));
        assert!(missing.unwrap_err().to_string().contains("nope"));
        assert!(store.lookup(ArtefactKind::Map, &key("n")).is_none());
    }

    #[test]
    fn disabled_store_never_reuses() {
        let store = ArtefactStore::disabled().unwrap();
        let k = key("a");
        let p = store
            .publish(ArtefactKind::Capture, &k, |tmp| write(tmp, "x"))
            .unwrap();
        assert!(p.is_dir());
        assert!(store.lookup(ArtefactKind::Capture, &k).is_none());
        let root = store.root().to_path_buf();
        drop(store);
        assert!(!root.exists());
    }
}
