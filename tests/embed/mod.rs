//! Text encoder: golden MiniLM vectors, ranking, fetch path, CLI.

mod cli;
mod fetch;
mod golden;
mod support;
