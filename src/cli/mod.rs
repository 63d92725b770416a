//! One module per program: its clap arguments and its `main`.

pub mod agent;
pub mod monitor;
