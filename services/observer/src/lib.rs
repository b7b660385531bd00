//! Extended state observers for the REMUS 100 (paper Sec. 2.2): the linear ESO (LESO) and the
//! finite-time ESO (FTESO, Eq. 9), which estimate the earth-frame velocity and the lumped
//! disturbance d of Eq. (7) from pose measurements and the nominal model of Eqs. (4)–(6).
//!
//! Pure library code: no I/O, no allocation per update. One [`Observer::update`] per control
//! period takes the measurement of that instant and returns the estimate ([`ObserverOutput`]).
//! Its `d_hat` (low-passed by default) is meant for the MPC's adaptive weights; the raw z3 is
//! in `state` for the prediction model.
//!
//! Two departures from the paper's Eq. (9), both measured in `tests/` and documented where
//! they are implemented: the nominal model is evaluated at the measured velocity by default
//! ([`ModelVelocity`]), and the angle error is not wrapped per sub-step ([`eso`]).

pub mod config;
pub mod eso;
pub mod fal;
pub mod nominal;

pub use config::{ConfigError, Exponents, ModelVelocity, ObserverConfig, ObserverKind, ParseKindError};
pub use eso::{EsoState, Observer, ObserverError, ObserverInput, ObserverOutput};
pub use nominal::NominalModel;
