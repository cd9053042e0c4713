//! Low-level storage helpers shared by every stage that writes to disk; imports nothing else
//! from the crate.
//!
//! Entry points: [`write_file`] / [`write_file_with`] (a file replaced atomically),
//! [`StagedDir`] and [`publish_dir`] (a folder built beside its target and renamed into place),
//! [`cache_root`] (`$XDG_CACHE_HOME/usanet`, else `$HOME/.cache/usanet`), [`ArtefactKey`]
//! (versioned sha256 names) and [`ArtefactStore`] (scenes, captures and maps kept between
//! runs under `<root>/<kind>/<key>/`).

mod artefacts;
mod atomic;
mod cache_root;
mod error;
mod key;

pub use self::artefacts::{ArtefactKind, ArtefactRecord, ArtefactStore};
pub use self::atomic::{
    OnExisting, Published, StagedDir, publish_dir, write_file, write_file_with,
};
pub use self::cache_root::{cache_root, cache_root_from};
pub use self::error::StoreError;
pub use self::key::{ArtefactKey, KeyHasher, STORE_FORMAT_VERSION, hex};
