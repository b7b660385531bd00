//! Closed-loop missions in one process: the paper's scenarios, the deterministic runner that
//! reproduces its tables and figures, and the metrics of Eqs. (17)–(19).

pub mod controller;
pub mod metrics;
pub mod navigation;
pub mod runner;
pub mod scenario;
pub mod settings;
pub mod stage;
pub mod steady;
pub mod swap;
pub mod telemetry;

pub use controller::ControllerKind;
pub use metrics::{EnergyConstants, MetricSample, Metrics, MetricsSummary};
pub use runner::{CycleRecord, Mission, MissionConfig, MissionError};
pub use scenario::{CurrentSpec, Scenario, ScenarioError};
pub use steady::SteadySummary;
pub use telemetry::TelemetryRow;
