//! [`DemoCache`]: where captures and maps are kept between runs, keyed by [`CacheKey`], and
//! published atomically (built under a temporary name, then renamed into place).

use std::path::{Path, PathBuf};

use super::{CacheKey, DemoError};
use crate::store::{OnExisting, StagedDir, cache_root};

/// The demo's cache folder (default `$XDG_CACHE_HOME/usanet/demo`, else
/// `~/.cache/usanet/demo`), or a scratch folder that is never reused (`--no-cache`).
#[derive(Debug)]
pub struct DemoCache {
    root: PathBuf,
    reuse: bool,
    /// Holds the scratch folder of a disabled cache until the cache is dropped.
    _scratch: Option<tempfile::TempDir>,
}

impl DemoCache {
    /// The default cache folder.
    ///
    /// # Errors
    /// [`DemoError::NoCacheDir`] when neither `$XDG_CACHE_HOME` nor `$HOME` is set.
    pub fn default_dir() -> Result<PathBuf, DemoError> {
        Ok(cache_root().ok_or(DemoError::NoCacheDir)?.join("demo"))
    }

    /// A cache at `root` (created on first write).
    pub fn at(root: impl Into<PathBuf>) -> Self {
        Self {
            root: root.into(),
            reuse: true,
            _scratch: None,
        }
    }

    /// A cache that never reuses anything: entries go to a temporary folder removed when the
    /// cache is dropped.
    ///
    /// # Errors
    /// [`DemoError::Io`] when no temporary folder can be made.
    pub fn disabled() -> Result<Self, DemoError> {
        let scratch = tempfile::Builder::new()
            .prefix("usanet-demo-")
            .tempdir()
            .map_err(DemoError::io(std::env::temp_dir()))?;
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
    pub fn path(&self, kind: &str, key: &CacheKey) -> PathBuf {
        self.root.join(kind).join(key.short())
    }

    /// The complete entry `kind/key` from an earlier run, if there is one (and reuse is on).
    pub fn lookup(&self, kind: &str, key: &CacheKey) -> Option<PathBuf> {
        let p = self.path(kind, key);
        (self.reuse && p.is_dir()).then_some(p)
    }

    /// Builds the entry `kind/key` atomically: `fill` receives a temporary path beside the
    /// entry (which does not exist yet; `fill` creates it as a folder), and only when `fill`
    /// succeeds is it renamed to the entry's path. A failed `fill` leaves nothing behind. If
    /// another run published the same entry meanwhile, that one is kept.
    ///
    /// # Errors
    /// `fill`'s error, or an I/O error (as text) naming the folder.
    pub fn publish(
        &self,
        kind: &str,
        key: &CacheKey,
        fill: impl FnOnce(&Path) -> Result<(), String>,
    ) -> Result<PathBuf, String> {
        let target = self.path(kind, key);
        let staged = StagedDir::unmade(&target).map_err(|e| e.to_string())?;
        fill(staged.path())?;
        // With reuse on, an entry published by a concurrent run with the same inputs is kept.
        let on_existing = if self.reuse {
            OnExisting::Keep
        } else {
            OnExisting::Replace
        };
        staged.publish(on_existing).map_err(|e| e.to_string())?;
        Ok(target)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(s: &str) -> CacheKey {
        CacheKey::of_scene(&crate::scene::Scene::from_objects(vec![]))
            .derive("test", &s)
            .unwrap()
    }

    #[test]
    fn publish_then_lookup_and_failures_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let cache = DemoCache::at(dir.path());
        let k = key("a");
        assert!(cache.lookup("maps", &k).is_none());
        let err = cache.publish("maps", &k, |tmp| {
            std::fs::create_dir_all(tmp).unwrap();
            std::fs::write(tmp.join("half"), b"x").unwrap();
            Err("boom".into())
        });
        assert_eq!(err.unwrap_err(), "boom");
        assert!(cache.lookup("maps", &k).is_none());
        assert_eq!(
            std::fs::read_dir(dir.path().join("maps")).unwrap().count(),
            0
        );
        let p = cache
            .publish("maps", &k, |tmp| {
                std::fs::create_dir_all(tmp).map_err(|e| e.to_string())?;
                std::fs::write(tmp.join("w"), b"1").map_err(|e| e.to_string())
            })
            .unwrap();
        assert_eq!(cache.lookup("maps", &k), Some(p.clone()));
        assert_eq!(std::fs::read(p.join("w")).unwrap(), b"1");
        assert!(cache.lookup("maps", &key("b")).is_none());
    }

    #[test]
    fn disabled_cache_never_reuses() {
        let cache = DemoCache::disabled().unwrap();
        let k = key("a");
        let p = cache
            .publish("captures", &k, |tmp| {
                std::fs::create_dir_all(tmp).map_err(|e| e.to_string())
            })
            .unwrap();
        assert!(p.is_dir());
        assert!(cache.lookup("captures", &k).is_none());
        let root = cache.root().to_path_buf();
        drop(cache);
        assert!(!root.exists());
    }
}
