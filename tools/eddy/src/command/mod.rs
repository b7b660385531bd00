//! One module per verb; each holds the verb's clap struct (whose doc comment is its `--help`)
//! and its `run` function.

pub mod clean;
pub mod compare;
pub mod config;
pub mod down;
pub mod export;
pub mod latency;
pub mod maneuver;
pub mod mission;
pub mod node;
pub mod record;
pub mod replay;
pub mod status;
pub mod swap_observer;
pub mod sweep;
pub mod top;
pub mod up;
