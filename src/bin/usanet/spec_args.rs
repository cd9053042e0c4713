//! The env spec options that `usanet rollout` and `usanet episodes generate` share.

use std::path::PathBuf;

use clap::Args;
use usanet::env::EnvSpec;

/// Where an env's spec is found, and the scene of an env without one.
#[derive(Args, Debug)]
pub struct SpecArgs {
    /// Directory of the env specs [default: the folders of $USANET_ENVS_DIR, then the shipped
    /// specs].
    #[arg(long)]
    envs_dir: Option<PathBuf>,
    /// Scene path for envs without one (e.g. LangNavCustom-v0).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Scene name inside a dataset (with --scene).
    #[arg(long)]
    scene_name: Option<String>,
}

impl SpecArgs {
    /// The spec of env `env` (`LangNav-v0`, `usanet/LangNav-v0` or a `.toml` path) in
    /// `--envs-dir`, else by [`EnvSpec::locate`]'s rule (the Python package's), on `--scene`
    /// when given.
    pub fn find(&self, env: &str) -> anyhow::Result<EnvSpec> {
        let dirs = match &self.envs_dir {
            Some(dir) => vec![dir.clone()],
            None => EnvSpec::search_dirs(&EnvSpec::shipped_dir()),
        };
        let mut spec = EnvSpec::from_file(&EnvSpec::locate(env, &dirs)?)?;
        if let Some(scene) = &self.scene {
            spec = spec.with_scene(scene.clone(), self.scene_name.clone());
        }
        Ok(spec)
    }
}
