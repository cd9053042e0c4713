//! Scene loading, ground truth and bad input.

mod bad_input;
mod gltf_files;
pub mod ground_truth;
mod real_scenes;
