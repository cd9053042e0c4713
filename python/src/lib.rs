//! `usanet._native`: the Rust side of the Python package (envs and the vector env). The
//! gymnasium classes live in the pure-Python package `usanet` on top.
//!
//! One concept per file: `env` (`NativeEnv`), `vec_env` (`NativeVecEnv`), `scenes`
//! (generated houses, house splits), `spec` (spec and episode files, the spec lookup),
//! `convert` (Python values to Rust and back), `errors` (exception families, the call guard),
//! `mapping` (the mapping agent's rollout).

mod convert;
mod env;
mod errors;
mod mapping;
mod scenes;
mod spec;
mod vec_env;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<env::NativeEnv>()?;
    m.add_class::<vec_env::NativeVecEnv>()?;
    m.add_function(wrap_pyfunction!(errors::_panic_for_tests, m)?)?;
    m.add_function(wrap_pyfunction!(spec::read_episodes, m)?)?;
    m.add_function(wrap_pyfunction!(spec::read_spec_header, m)?)?;
    m.add_function(wrap_pyfunction!(spec::spec_search_dirs, m)?)?;
    m.add_function(wrap_pyfunction!(spec::locate_spec, m)?)?;
    m.add_function(wrap_pyfunction!(scenes::generate_scene, m)?)?;
    m.add_function(wrap_pyfunction!(scenes::split_houses, m)?)?;
    m.add_function(wrap_pyfunction!(env::action_to_physical, m)?)?;
    m.add_function(wrap_pyfunction!(env::action_from_physical, m)?)?;
    m.add_function(wrap_pyfunction!(mapping::rollout_mapping, m)?)?;
    m.add("POSE_LIMIT_M", usanet::env::POSE_LIMIT_M)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
