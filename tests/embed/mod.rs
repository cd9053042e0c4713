//! Text encoders: golden MiniLM and MPNet vectors, ranking, fetch path, CLI.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] fns

mod cli;
mod fetch;
mod golden;
mod mpnet;
pub(crate) mod support;
