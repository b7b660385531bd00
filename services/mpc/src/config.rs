//! The MPC's configuration: one plain struct, defaults from the paper's Table 2 where it has a
//! value, and [`MpcConfig::paper`] for the paper's exact layout.
//!
//! As settings (a scenario's `[mpc]` table) it is read with serde: every key is a field's name,
//! a missing key keeps the default, an unknown one is refused; enums are kebab-case strings
//! (`"lumped-disturbance"`), a variant with fields a table (`{ full = { max_iter = 50, tol = 1e-4 } }`),
//! `limits`, `soft` and `weights` sub-tables. [`MpcConfig::KEYS`] and the sub-structs' tables
//! give each key's unit and range, for `eddy config show` and the errors of [`MpcConfig::validate`].
//! Not settings: `ts` (the control period, the plant's) and `current` (the scenario's
//! `[estimator]` table).

use std::fmt::Debug;
use std::time::Duration;

use eddy_model::settings::{range_of, Key};
use eddy_model::ActuatorLimits;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::current::CurrentEstimation;
use crate::weights::AdaptiveWeights;

/// How many SQP iterations a cycle may take.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum SqpMode {
    /// One Gauss-Newton SQP step per cycle from the shifted previous plan (real-time iteration).
    RealTimeIteration,
    /// Iterate to convergence: stop when the accepted step's largest entry (in the normalised
    /// inputs, Δu / range) is at most `tol`, or after `max_iter` steps. Paper: 50, 1e-4.
    Full { max_iter: u32, tol: f64 },
}

impl SqpMode {
    /// The paper's SQP settings (Sec. 3.1): 50 iterations, tolerance 1e-4.
    pub const PAPER: SqpMode = SqpMode::Full { max_iter: 50, tol: 1e-4 };

    /// (iteration limit, step tolerance). The RTI step is judged converged with the paper's 1e-4.
    pub(crate) fn limits(&self) -> (u32, f64) {
        match *self {
            SqpMode::RealTimeIteration => (1, 1e-4),
            SqpMode::Full { max_iter, tol } => (max_iter, tol),
        }
    }
}

/// How the SQP linearises the predicted tracking errors with respect to the moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Jacobian {
    /// Forward sensitivities of the RK4 prediction with the plant's analytic ∂f/∂x and ∂f/∂u
    /// (default): the exact Jacobian of the discrete prediction, one pass along the plan.
    Analytic,
    /// Forward differences: each move's columns re-simulated from the move's first step (3 n_c
    /// re-simulations, dealt to `linearise_threads` threads). The reference the analytic one
    /// is tested against.
    FiniteDifferences,
}

/// Which solver takes the condensed QP of each SQP iteration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum QpSolver {
    /// clarabel: a general conic interior-point solver, one solver object updated in place;
    /// it allocates once per solve (its timers).
    Clarabel,
    /// A dense Mehrotra predictor-corrector interior-point solver on the n × n normal
    /// equations, written for this problem (default): faster than clarabel here, the 9 paper
    /// missions as clarabel flies them (docs/results.md, 2.1), and it allocates nothing per
    /// solve.
    Dense,
}

/// The frame in which the prediction holds d̂ constant over the horizon (Eq. 11).
///
/// d̂ is an earth-frame acceleration, but in a current most of it is the nominal model's reaction
/// to the drift it does not know about (its sway damping of the cross-flow seen as sway), which
/// turns with the vehicle. Held in the earth frame, a vehicle that turns to crab sees the sway
/// part reappear as a surge drag and the MPC does not crab; held in the body frame it does
/// (docs/departures.md, 1.3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DisturbanceFrame {
    /// ν̇ += J(η_now)⁻¹ d̂: constant in the body frame (default).
    Body,
    /// ν̇ += J(η)⁻¹ d̂ along the predicted η: constant in the earth frame (Eq. 11 literally).
    Earth,
}

/// What the prediction model is told about the water.
///
/// In a current the vehicle moves with the water, and the nominal model without current sees
/// that drift as its own velocity: 1–2 m/s of sway, on which the quadratic sway damping
/// (Y_v|v| = −1310 kg/m) puts a stiffness of ≈ 5000 N/(m/s) that the true plant (relative sway
/// ≈ 0) does not have. d̂ cancels that force at the state now, but not its slope: the predicted
/// response to a heading change is wrong, and the prediction is stiff enough to leave RK4's
/// stability region: in the paper's currents `LumpedDisturbance` fails almost every cycle
/// (docs/departures.md, 1.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Prediction {
    /// The nominal model in the current estimate V̂_c of [`MpcInput::current`] (constant in the
    /// earth frame over the horizon), plus `residual_gain` × the rest of d̂ that it does not
    /// explain, d̂ − d_model(V̂_c) (`current::model_disturbance`), held as `disturbance_frame`
    /// says (default).
    ///
    /// [`MpcInput::current`]: crate::MpcInput::current
    CurrentEstimate,
    /// The nominal model in still water plus d̂ held over the horizon: Eq. (11), the paper's.
    LumpedDisturbance,
}

/// Soft state constraints of Table 2 with their slack penalties. Each constraint type has one
/// slack over the whole horizon, charged `slack_l1 · s + slack_l2 · s²`, s being the largest
/// violation over the horizon as a fraction of the bound (s = 0.1: 10 % past it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SoftLimits {
    /// e_y,max (m): cross-track error. Table 2: 25 m.
    pub cross_track_max: f64,
    /// φ_max (rad). Table 2: 15°.
    pub roll_max: f64,
    /// θ_max (rad). Table 2: 20°.
    pub pitch_max: f64,
    /// Δψ_max (rad): |ψ − ψ_ref|. Table 2: 45°.
    pub yaw_deviation_max: f64,
    /// L1 penalty per unit of normalised slack (exact-penalty part).
    pub slack_l1: f64,
    /// L2 penalty per unit² of normalised slack.
    pub slack_l2: f64,
}

impl Default for SoftLimits {
    fn default() -> Self {
        Self {
            cross_track_max: 25.0,
            roll_max: 15f64.to_radians(),
            pitch_max: 20f64.to_radians(),
            yaw_deviation_max: 45f64.to_radians(),
            slack_l1: 1e5,
            slack_l2: 1e6,
        }
    }
}

impl SoftLimits {
    /// The keys of `[mpc.soft]`, in order (see [`eddy_model::settings`]).
    pub const KEYS: &'static [Key] = &[
        Key::new("cross_track_max", "m", "finite and > 0"),
        Key::new("roll_max", "rad", "finite and > 0"),
        Key::new("pitch_max", "rad", "finite and > 0"),
        Key::new("yaw_deviation_max", "rad", "finite and > 0"),
        Key::new("slack_l1", "per unit of slack", "finite and >= 0"),
        Key::new("slack_l2", "per unit² of slack", "finite and > 0"),
    ];

    /// The bounds in the order of the tracking-error components they limit (cross, φ, θ, ψ).
    pub(crate) fn bounds(&self) -> [f64; 4] {
        [self.cross_track_max, self.roll_max, self.pitch_max, self.yaw_deviation_max]
    }
}

/// Everything the MPC needs to know besides the nominal model.
///
/// Times: the reference and the prediction run on the grid `pred_dt`; the solver is called every
/// `ts`. Moves: move j holds its command for `move_blocks[j]` prediction steps, the last move
/// is held to the end of the horizon.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MpcConfig {
    /// N_p: prediction steps. Table 2: 60. Default 20 (4 s at `pred_dt`): on a longer horizon
    /// the held last moves predict the open-loop unstable yaw for seconds, the Gauss-Newton
    /// model of that tail fails, the RTI step is cut by the line search and the fins dither
    /// (docs/fteso-weave.md, "fin dither").
    pub n_p: usize,
    /// N_c: moves (3 decision variables each: thrust, δ_s, δ_r). Table 2: 5.
    pub n_c: usize,
    /// T_s (s): the control period, by which the previous plan is shifted. Paper: 0.05 s. Not
    /// a setting: the plant's control period.
    #[serde(skip)]
    pub ts: f64,
    /// Prediction step (s); the reference points are this far apart. Default 0.2 s: the moves
    /// then cover the whole horizon (the paper's 5 single steps at T_s plan 0.25 s and hold
    /// the rest). Paper: T_s.
    pub pred_dt: f64,
    /// The fewest RK4 sub-steps per prediction step. Each cycle takes more when the state now is
    /// stiffer: RK4 needs h ρ ≲ 2.8, ρ the spectral radius of ∂ν̇/∂ν, which the quadratic sway
    /// damping makes ≈ 40 |v_r| s⁻¹ (the lumped prediction sees a 2 m/s drift as v_r: 80 s⁻¹).
    /// Default 2 (h = 0.1 s): with the current the water-relative sway is small and 2 are
    /// within a fraction of a millimetre of 50 over the horizon; the lumped prediction is kept
    /// stable by the adaptive count (docs/departures.md, 1.4). Paper layout 2 (h = 25 ms).
    pub pred_substeps: u32,
    /// The fewest RK4 sub-steps per prediction step of the linearisation's simulation of the
    /// plan (and, with finite differences, of its perturbed copies); more when the state now
    /// needs them for RK4's stability, as for the prediction, and `pred_substeps` in a cycle
    /// where the coarser trajectory strays from the cost's. At most `pred_substeps`, which
    /// gives the exact Jacobian of the cost's prediction. Default 2, exact: one sub-step is
    /// faster at the median but slower at p99, where cycles that fall back to the fine grid
    /// linearise twice (docs/departures.md, 1.8). Paper layout: 2.
    pub linearise_substeps: u32,
    /// How the tracking errors are linearised. Default `Analytic`, several times faster than
    /// the finite differences (docs/departures.md, 1.8); the paper does not say.
    pub jacobian: Jacobian,
    /// The QP solver. Default `Dense`, which allocates nothing per cycle; `Clarabel` the
    /// general solver (docs/results.md, 2.1, for their times and results).
    pub qp_solver: QpSolver,
    /// Length of each move in prediction steps, `n_c` entries. Default [3, 3, 4, 4, 5]: the
    /// moves start at 0, 0.6, 1.2, 2.0 and 2.8 s and cover the 4 s horizon, so the open-loop
    /// unstable yaw (≈ +1 s⁻¹) is never predicted for more than 1 s on a held input.
    /// Paper: [1; 5].
    pub move_blocks: Vec<usize>,
    /// Threads of the line search's trials and of the finite-difference linearisation (its
    /// 3 n_c columns, each a re-simulation of the horizon from the move's first step, are dealt
    /// round-robin to this many threads, this one included). Any count gives bit-identical
    /// plans. Default 1 (see `bench/`'s `mpc_cycle`).
    pub linearise_threads: usize,
    /// What the prediction knows about the water. Paper (Eq. 11): `LumpedDisturbance`.
    pub prediction: Prediction,
    /// With `CurrentEstimate`: the fraction of the residual d̂ − d_model(V̂_c) held over the
    /// horizon, in [0, 1]. Default 0. The residual is what the current does not explain: here
    /// (nominal model = plant) only the observer's error, large while it converges or when d
    /// changes fast, and surge has almost no damping to absorb a constant acceleration error:
    /// gain 1 fails most cycles in the paper's currents (docs/departures.md, 1.2).
    pub residual_gain: f64,
    /// The estimator of V̂_c from d̂ that the controller runs before each cycle (the current
    /// for `Prediction::CurrentEstimate` and for the guidance's crab angle). Not in `[mpc]`:
    /// a scenario's `[estimator]` table.
    #[serde(skip)]
    pub current: CurrentEstimation,
    /// How d̂ (or its residual, with `CurrentEstimate`) is held over the horizon. Paper (Eq. 11
    /// literally): `Earth`.
    pub disturbance_frame: DisturbanceFrame,
    /// Q_η diagonal on [e_along, e_cross, e_z, e_φ, e_θ, e_ψ] (m, rad), Eq. (12). Default
    /// [1, 10, 100, 1000, 100, 100]: along-track weak (the speed is Q_v's), cross-track 10 per m²
    /// summed over the horizon (strong against the other terms), depth 100 (0.3 m matters),
    /// roll 1000 (roll is almost undamped and driven by the propeller torque: it stops the MPC
    /// from using thrust bursts to gain fin authority), pitch 100, yaw 100 (a modest pull toward
    /// ψ_ref = path heading that still lets it crab). Measured effects: docs/departures.md, 5.
    pub q_eta: [f64; 6],
    /// Q_v(d̂) and R(d̂), Eqs. (13)–(14).
    pub weights: AdaptiveWeights,
    /// Soft state limits of Table 2.
    pub soft: SoftLimits,
    /// Actuator ranges and fin slew rate, Table 1 (constraints (15)–(16) and the prediction).
    pub limits: ActuatorLimits,
    /// Thrust rate limit (N/s) of constraint (16): |Δthrust| ≤ rate × the move's duration, the
    /// first move's duration counted as one control period T_s (it is re-planned after T_s, and
    /// the plant's thrust has no slew of its own). Default 5 N/s: without it the MPC uses thrust
    /// bursts (the cheapest input: R weighs Δthrust / 200 N) that roll the vehicle over through
    /// the propeller torque in currents of 1 m/s and more. Paper: none (`f64::INFINITY`).
    pub thrust_rate_max: f64,
    /// SQP iterations per cycle. Default real-time iteration: a small, bounded cost per cycle;
    /// the paper's full SQP costs several times more, and far more on a bad cycle
    /// (docs/departures.md, 1.5).
    pub mode: SqpMode,
    /// Optional wall-clock budget per cycle: no SQP iteration, Levenberg-Marquardt level,
    /// line-search batch or cold start starts after it has elapsed, and a QP under way stops at
    /// the first of its iterations that ends after it; the cycle then sends the best plan so far
    /// (status `TimeBudget`), counted by `Mpc::cuts` (and `Mpc::overruns` when the cycle took
    /// longer all the same). `None` (default) keeps results
    /// reproducible: only iteration counts limit the work. The MPC service sets 30 ms in
    /// realtime mode. In a settings file: seconds, `0` for `None`.
    #[serde(with = "seconds_zero_is_none")]
    pub time_budget: Option<Duration>,
}

impl Default for MpcConfig {
    fn default() -> Self {
        Self {
            n_p: 20,
            n_c: 5,
            ts: 0.05,
            pred_dt: 0.2,
            pred_substeps: 2,
            linearise_substeps: 2,
            jacobian: Jacobian::Analytic,
            qp_solver: QpSolver::Dense,
            move_blocks: vec![3, 3, 4, 4, 5],
            linearise_threads: 1,
            prediction: Prediction::CurrentEstimate,
            residual_gain: 0.0,
            current: CurrentEstimation::default(),
            disturbance_frame: DisturbanceFrame::Body,
            q_eta: [1.0, 10.0, 100.0, 1000.0, 100.0, 100.0],
            weights: AdaptiveWeights::default(),
            soft: SoftLimits::default(),
            limits: ActuatorLimits { thrust_max: 15.0, ..ActuatorLimits::default() },
            thrust_rate_max: 5.0,
            mode: SqpMode::RealTimeIteration,
            time_budget: None,
        }
    }
}

/// A settings field out of its range: the dotted key (`mpc.n_c`, `estimator.d_noise`), the
/// value and the valid range.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{key} = {value}: must be {range}")]
pub struct MpcConfigError {
    pub key: String,
    pub value: String,
    pub range: &'static str,
}

/// Checks the fields of one table: `prefix` is its dotted path, `keys` its key table.
pub(crate) struct Checker {
    pub prefix: &'static str,
    pub keys: &'static [Key],
}

impl Checker {
    pub fn check(&self, name: &str, ok: bool, value: impl Debug) -> Result<(), MpcConfigError> {
        if ok {
            Ok(())
        } else {
            let range = range_of(self.keys, name);
            Err(MpcConfigError { key: format!("{}.{name}", self.prefix), value: format!("{value:?}"), range })
        }
    }
}

pub(crate) fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

pub(crate) fn non_negative(x: f64) -> bool {
    x.is_finite() && x >= 0.0
}

/// `time_budget` in a settings file: seconds, `0` for none (TOML has no null).
mod seconds_zero_is_none {
    use std::time::Duration;

    use serde::{de::Error, Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(value: &Option<Duration>, s: S) -> Result<S::Ok, S::Error> {
        value.map_or(0.0, |d| d.as_secs_f64()).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Duration>, D::Error> {
        let v = f64::deserialize(d)?;
        if v == 0.0 {
            return Ok(None);
        }
        match Duration::try_from_secs_f64(v) {
            Ok(budget) => Ok(Some(budget)),
            Err(_) => Err(D::Error::custom("must be 0 (none) or a finite number of s > 0")),
        }
    }
}

impl MpcConfig {
    /// The keys of `[mpc]`, in order; `limits`, `soft` and `weights` are sub-tables with the
    /// keys of [`ActuatorLimits::KEYS`], [`SoftLimits::KEYS`] and [`AdaptiveWeights::KEYS`].
    pub const KEYS: &'static [Key] = &[
        Key::new("n_p", "prediction steps N_p", "1 to 1000"),
        Key::new("n_c", "moves N_c", "1 to 50"),
        Key::new("pred_dt", "s", "finite and > 0"),
        Key::new("pred_substeps", "RK4 sub-steps per prediction step", ">= 1"),
        Key::new("linearise_substeps", "RK4 sub-steps of the linearisation", "1 to pred_substeps"),
        Key::new("jacobian", "\"analytic\" | \"finite-differences\"", "one of those"),
        Key::new("qp_solver", "\"clarabel\" | \"dense\"", "one of those"),
        Key::new(
            "move_blocks",
            "prediction steps per move",
            "n_c entries >= 1, every move starting inside the horizon (n_p)",
        ),
        Key::new("linearise_threads", "threads (same plans for any count)", "1 to 3 n_c"),
        Key::new("prediction", "\"current-estimate\" | \"lumped-disturbance\"", "one of those"),
        Key::new("residual_gain", "fraction of d̂'s residual held", "in [0, 1]"),
        Key::new("disturbance_frame", "\"body\" | \"earth\"", "one of those"),
        Key::new("q_eta", "Q_η on [e_along, e_cross, e_z, e_φ, e_θ, e_ψ]", "finite and >= 0"),
        Key::new("thrust_rate_max", "N/s, inf = none", "> 0"),
        Key::new("mode", "\"real-time-iteration\" | { full = { max_iter, tol } }", "max_iter >= 1, tol finite and > 0"),
        Key::new("time_budget", "s per cycle, 0 = none", "0 or > 0"),
    ];

    /// The sub-tables of `[mpc]` and their keys.
    pub const SUBTABLES: [(&'static str, &'static [Key]); 3] =
        [("weights", AdaptiveWeights::KEYS), ("soft", SoftLimits::KEYS), ("limits", ActuatorLimits::KEYS)];

    /// The names [`MpcConfig::preset`] knows.
    pub const PRESETS: [&'static str; 2] = ["default", "paper"];

    /// A configuration by name: `"default"` ([`MpcConfig::default`]) or `"paper"`
    /// ([`MpcConfig::paper`]).
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "default" => Some(Self::default()),
            "paper" => Some(Self::paper()),
            _ => None,
        }
    }

    /// The paper's layout: prediction on T_s with d̂ lumped (Eq. 11 literally), N_c single-step
    /// moves, full SQP (50 iterations, tolerance 1e-4).
    pub fn paper() -> Self {
        Self {
            n_p: 60,
            pred_dt: 0.05,
            pred_substeps: 2,
            linearise_substeps: 2,
            move_blocks: vec![1; 5],
            prediction: Prediction::LumpedDisturbance,
            disturbance_frame: DisturbanceFrame::Earth,
            limits: ActuatorLimits::default(),
            thrust_rate_max: f64::INFINITY,
            mode: SqpMode::PAPER,
            ..Self::default()
        }
    }

    /// First prediction step of each move, and n_p after the last.
    pub(crate) fn move_starts(&self) -> impl Iterator<Item = usize> + '_ {
        std::iter::once(0).chain(self.move_blocks.iter().scan(0, |s, &b| {
            *s += b;
            Some(*s)
        }))
    }

    /// Checks every field (and the estimator's, `current`); the error names the first field
    /// out of range by its dotted key (`mpc.n_c`).
    pub fn validate(&self) -> Result<(), MpcConfigError> {
        let c = Checker { prefix: "mpc", keys: Self::KEYS };
        check_finite_positive("ts", self.ts)?;
        c.check("n_p", (1..=1000).contains(&self.n_p), self.n_p)?;
        c.check("n_c", (1..=50).contains(&self.n_c), self.n_c)?;
        c.check("pred_dt", positive(self.pred_dt), self.pred_dt)?;
        c.check("pred_substeps", self.pred_substeps >= 1, self.pred_substeps)?;
        let lin = self.linearise_substeps;
        c.check("linearise_substeps", (1..=self.pred_substeps).contains(&lin), lin)?;
        self.validate_moves(&c)?;
        let columns = 3 * self.n_c;
        c.check("linearise_threads", (1..=columns).contains(&self.linearise_threads), self.linearise_threads)?;
        c.check("q_eta", self.q_eta.iter().all(|&q| non_negative(q)), self.q_eta)?;
        self.validate_weights()?;
        self.validate_soft()?;
        c.check("residual_gain", (0.0..=1.0).contains(&self.residual_gain), self.residual_gain)?;
        self.current.validate()?;
        let l = &self.limits;
        let lc = Checker { prefix: "mpc.limits", keys: ActuatorLimits::KEYS };
        lc.check("thrust_max", positive(l.thrust_max), l.thrust_max)?;
        lc.check("fin_max", positive(l.fin_max), l.fin_max)?;
        lc.check("fin_rate_max", positive(l.fin_rate_max), l.fin_rate_max)?;
        lc.check("thrust_tau_s", l.thrust_tau_s.is_none_or(non_negative), l.thrust_tau_s)?;
        c.check("thrust_rate_max", self.thrust_rate_max > 0.0, self.thrust_rate_max)?;
        if let SqpMode::Full { max_iter, tol } = self.mode {
            c.check("mode", max_iter >= 1 && positive(tol), self.mode)?;
        }
        c.check("time_budget", self.time_budget != Some(Duration::ZERO), self.time_budget)
    }

    fn validate_moves(&self, c: &Checker) -> Result<(), MpcConfigError> {
        let b = &self.move_blocks;
        c.check("move_blocks", b.len() == self.n_c, b)?;
        c.check("move_blocks", b.iter().all(|&n| n >= 1), b)?;
        let last_start = self.move_starts().nth(self.n_c - 1).unwrap_or(0);
        c.check("move_blocks", last_start < self.n_p, b)
    }

    fn validate_weights(&self) -> Result<(), MpcConfigError> {
        let w = &self.weights;
        let c = Checker { prefix: "mpc.weights", keys: AdaptiveWeights::KEYS };
        c.check("q_min", w.q_min.iter().all(|&q| non_negative(q)), w.q_min)?;
        let ordered = w.q0.iter().zip(&w.q_min).all(|(&q0, &qm)| q0.is_finite() && q0 >= qm);
        c.check("q0", ordered, w.q0)?;
        c.check("lambda", w.lambda.iter().all(|&l| non_negative(l)), w.lambda)?;
        c.check("r0", w.r0.iter().all(|&r| positive(r)), w.r0)?;
        c.check("rho", w.rho.iter().all(|&r| non_negative(r)), w.rho)?;
        c.check("gamma", w.gamma.iter().all(|&g| non_negative(g)), w.gamma)
    }

    fn validate_soft(&self) -> Result<(), MpcConfigError> {
        let s = &self.soft;
        let c = Checker { prefix: "mpc.soft", keys: SoftLimits::KEYS };
        c.check("cross_track_max", positive(s.cross_track_max), s.cross_track_max)?;
        c.check("roll_max", positive(s.roll_max), s.roll_max)?;
        c.check("pitch_max", positive(s.pitch_max), s.pitch_max)?;
        c.check("yaw_deviation_max", positive(s.yaw_deviation_max), s.yaw_deviation_max)?;
        c.check("slack_l1", non_negative(s.slack_l1), s.slack_l1)?;
        c.check("slack_l2", positive(s.slack_l2), s.slack_l2)
    }
}

/// `ts` is not a setting (no key): set in code only, checked here.
fn check_finite_positive(name: &'static str, v: f64) -> Result<(), MpcConfigError> {
    if positive(v) {
        Ok(())
    } else {
        Err(MpcConfigError { key: format!("mpc.{name}"), value: format!("{v:?}"), range: "finite and > 0" })
    }
}
