//! `usanet._native.rollout_mapping`: the agent that maps as it goes
//! ([`usanet::agent::rollout_mapping`]) from Python, its report as JSON.

use std::path::PathBuf;

use pyo3::prelude::*;

use usanet::agent::{AgentError, MappingAgentConfig, rollout_mapping as rollout};
use usanet::env::{EnvError, NavEnv, encoder_for};

use crate::errors::{ErrorKind, guarded};
use crate::spec::apply_split;

/// Runs the mapping agent for `episodes` episodes (episode i reset with `seed + i`) in the env
/// of the spec file `spec_path` (its class sensor switched on: the agent's detector), houses
/// of `split` for a `[scene.houses]` spec; `config_json` is a `MappingAgentConfig` as JSON
/// (fields not given keep their defaults; default: every default, seeded by `seed`). Returns
/// the report (`rollout`, per-episode map quality, timing and trace) as JSON text.
#[pyfunction]
#[pyo3(signature = (spec_path, episodes=1, seed=0, split=None, config_json=None))]
pub(crate) fn rollout_mapping(
    py: Python<'_>,
    spec_path: PathBuf,
    episodes: usize,
    seed: u64,
    split: Option<String>,
    config_json: Option<String>,
) -> PyResult<String> {
    let config: MappingAgentConfig = match &config_json {
        Some(text) => serde_json::from_str(text).map_err(|e| {
            ErrorKind::Spec.err(py, format!("config_json: not a MappingAgentConfig: {e}"))
        })?,
        None => MappingAgentConfig::default().with_seed(seed),
    };
    // The agent's own errors (config, map) travel as text beside the env's.
    let result = guarded(py, move || -> Result<Result<String, String>, EnvError> {
        let mut spec = usanet::env::EnvSpec::from_file(&spec_path)?;
        apply_split(&mut spec, split)?;
        spec.sensor.class = true;
        let encoder = encoder_for(&spec.id, &spec.encoder)?;
        let mut env = NavEnv::new(spec)?;
        match rollout(
            &mut env,
            &config,
            encoder,
            episodes,
            seed,
            &usanet::progress::Silent,
        ) {
            Ok(report) => Ok(serde_json::to_string(&report).map_err(|e| e.to_string())),
            Err(AgentError::Env(e)) => Err(e),
            Err(e) => Ok(Err(e.to_string())),
        }
    })?;
    result.map_err(|message| ErrorKind::Usanet.err(py, message))
}
