//! Text encoder: golden MiniLM vectors, ranking, fetch path, CLI.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] fns

mod cli;
mod fetch;
mod golden;
pub(crate) mod support;
