//! [`ModelFiles`]: where the MiniLM model files live.
//!
//! Lookup order: the folder named by `$USANET_MODEL_DIR` (which holds the files themselves),
//! else `$XDG_CACHE_HOME/usanet/models/all-MiniLM-L6-v2/`, else
//! `~/.cache/usanet/models/all-MiniLM-L6-v2/`.

use std::path::PathBuf;

use super::EmbedError;

/// Environment variable naming the folder that holds the model files.
pub const MODEL_DIR_ENV: &str = "USANET_MODEL_DIR";
/// Name of the model's folder inside the user cache.
pub const MODEL_NAME: &str = "all-MiniLM-L6-v2";
/// The weights file.
pub const WEIGHTS_FILE: &str = "model.safetensors";
/// The tokenizer file.
pub const TOKENIZER_FILE: &str = "tokenizer.json";
/// The architecture file.
pub const CONFIG_FILE: &str = "config.json";
/// The three files a complete model folder holds.
pub const MODEL_FILES: [&str; 3] = [WEIGHTS_FILE, TOKENIZER_FILE, CONFIG_FILE];

/// A model folder (which may not exist yet).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelFiles {
    /// The folder holding `model.safetensors`, `tokenizer.json` and `config.json`.
    pub dir: PathBuf,
}

impl ModelFiles {
    /// The model folder `dir`.
    pub fn in_dir(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// `$USANET_MODEL_DIR` if set (and not empty), else the user-cache folder.
    pub fn locate() -> Result<Self, EmbedError> {
        match std::env::var_os(MODEL_DIR_ENV) {
            Some(dir) if !dir.is_empty() => Ok(Self::in_dir(dir)),
            _ => Ok(Self::in_dir(Self::user_cache_dir()?)),
        }
    }

    /// `$XDG_CACHE_HOME/usanet/models/all-MiniLM-L6-v2`, or the same under `$HOME/.cache`.
    pub fn user_cache_dir() -> Result<PathBuf, EmbedError> {
        Self::user_cache_dir_of(MODEL_NAME)
    }

    /// `$XDG_CACHE_HOME/usanet/models/<name>`, or the same under `$HOME/.cache`.
    pub fn user_cache_dir_of(name: &str) -> Result<PathBuf, EmbedError> {
        let root = crate::store::cache_root().ok_or(EmbedError::NoModelDir)?;
        Ok(root.join("models").join(name))
    }

    /// Path of `model.safetensors`.
    pub fn weights(&self) -> PathBuf {
        self.dir.join(WEIGHTS_FILE)
    }

    /// Path of `tokenizer.json`.
    pub fn tokenizer(&self) -> PathBuf {
        self.dir.join(TOKENIZER_FILE)
    }

    /// Path of `config.json`.
    pub fn config(&self) -> PathBuf {
        self.dir.join(CONFIG_FILE)
    }

    /// The first of the three files that is missing, if any.
    pub fn first_missing(&self) -> Option<PathBuf> {
        MODEL_FILES
            .iter()
            .map(|f| self.dir.join(f))
            .find(|p| !p.is_file())
    }

    /// Whether all three files are present.
    pub fn is_complete(&self) -> bool {
        self.first_missing().is_none()
    }

    /// `Ok` when all three files are present, else the error naming the first missing one.
    pub fn check(&self) -> Result<(), EmbedError> {
        match self.first_missing() {
            None => Ok(()),
            Some(path) => Err(EmbedError::ModelFileMissing { path }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn completeness_follows_the_files() {
        let dir = tempfile::tempdir().unwrap();
        let files = ModelFiles::in_dir(dir.path());
        assert_eq!(files.first_missing(), Some(dir.path().join(WEIGHTS_FILE)));
        for f in MODEL_FILES {
            std::fs::write(dir.path().join(f), b"x").unwrap();
        }
        assert!(files.is_complete());
        std::fs::remove_file(files.tokenizer()).unwrap();
        match files.check() {
            Err(EmbedError::ModelFileMissing { path }) => assert_eq!(path, files.tokenizer()),
            other => panic!("expected ModelFileMissing, got {other:?}"),
        }
    }
}
