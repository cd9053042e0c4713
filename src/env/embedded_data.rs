//! The data the binary carries: the shipped env specs (`envs/`) and the scenes, lexicon and
//! phrasing sets they name (`assets/`), written out once where no data folder exists, so that an
//! installed `usanet` runs `--env LangNav-v0` without its build checkout.

use std::path::Path;

use include_dir::{Dir, include_dir};

use super::error::EnvError;

/// The repository's `envs/` at build time.
static ENVS: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/envs");

/// The repository's `assets/` at build time.
static ASSETS: Dir<'static> = include_dir!("$CARGO_MANIFEST_DIR/assets");

/// Writes the embedded `envs/` and `assets/` as the data folder `dir`, atomically: into a
/// temporary folder beside it, renamed into place (a concurrent writer that wins the rename
/// leaves its copy, which is the same).
///
/// # Errors
/// [`EnvError::SpecIo`] naming the folder that could not be written.
pub fn install_embedded_data(dir: &Path) -> Result<(), EnvError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| EnvError::SpecIo { path, source }
    };
    let parent = dir.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(io(parent))?;
    let tmp = tempfile::Builder::new()
        .prefix(".usanet-data-")
        .tempdir_in(parent)
        .map_err(io(parent))?;
    for (name, tree) in [("envs", &ENVS), ("assets", &ASSETS)] {
        let target = tmp.path().join(name);
        std::fs::create_dir_all(&target).map_err(io(&target))?;
        tree.extract(&target).map_err(io(&target))?;
    }
    let staged = tmp.keep();
    match std::fs::rename(&staged, dir) {
        Ok(()) => Ok(()),
        // Another process installed it first.
        Err(_) if dir.join("envs").is_dir() => {
            let _ = std::fs::remove_dir_all(&staged);
            Ok(())
        }
        Err(source) => {
            let _ = std::fs::remove_dir_all(&staged);
            Err(EnvError::SpecIo {
                path: dir.to_path_buf(),
                source,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::EnvSpec;

    #[test]
    fn the_embedded_data_holds_every_spec_and_the_scene_it_names() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("data");
        install_embedded_data(&dir).unwrap();
        let specs = EnvSpec::all_in(&dir.join("envs")).unwrap();
        assert!(specs.len() >= 4, "{} specs", specs.len());
        for spec in &specs {
            if let Some(scene) = &spec.scene.path {
                assert!(
                    scene.is_file(),
                    "{}: {} is missing",
                    spec.id,
                    scene.display()
                );
            }
        }
        // The same bytes as the checkout's.
        let shipped =
            std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("envs/LangNav-v0.toml"))
                .unwrap();
        assert_eq!(
            std::fs::read(dir.join("envs/LangNav-v0.toml")).unwrap(),
            shipped
        );
        // Installing again over a finished copy leaves it.
        install_embedded_data(&dir).unwrap();
        assert!(dir.join("envs/LangNav-v0.toml").is_file());
    }
}
