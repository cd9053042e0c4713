//! The env spec options that `usanet rollout` and `usanet episodes generate` share.

use std::path::PathBuf;

use clap::Args;
use usanet::env::EnvSpec;

/// Where an env's spec is found, and the scene of an env without one.
#[derive(Args, Debug)]
pub struct SpecArgs {
    /// Directory of the env specs.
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
    /// The spec of env `env` (`LangNav-v0` or `usanet/LangNav-v0`) in `--envs-dir`, else
    /// among the shipped specs, on `--scene` when given.
    pub fn find(&self, env: &str) -> anyhow::Result<EnvSpec> {
        let dir = self.envs_dir.clone().unwrap_or_else(EnvSpec::shipped_dir);
        let mut spec = EnvSpec::find(env, &dir)?;
        if let Some(scene) = &self.scene {
            spec = spec.with_scene(scene.clone(), self.scene_name.clone());
        }
        Ok(spec)
    }
}
