//! One module per verb; each holds the verb's clap struct (whose doc comment is its `--help`)
//! and its `run` function.

pub mod maneuver;
pub mod mission;
pub mod compare;
pub mod node;
pub mod up;
pub mod status;
pub mod down;
pub mod swap_observer;
pub mod latency;
