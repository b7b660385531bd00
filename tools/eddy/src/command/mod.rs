//! One module per verb; each holds the verb's clap struct (whose doc comment is its `--help`)
//! and its `run` function.

pub mod maneuver;
