//! Constraints (15)–(16) hold on every plan the MPC returns, whatever the state, disturbance and
//! reference, and a failed cycle falls back to the shifted plan.

mod common;

use eddy_model::{Actuators, State};
use eddy_mpc::{Mpc, MpcConfig, MpcInput, MpcStatus, RefPoint, SqpMode};
use nalgebra::{Vector3, Vector6};

/// A small deterministic generator (xorshift64*), uniform in [lo, hi).
struct Rng(u64);

impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let unit = (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * unit
    }

    fn vector(&mut self, half_widths: [f64; 6]) -> Vector6<f64> {
        Vector6::from_fn(|i, _| self.uniform(-half_widths[i], half_widths[i]))
    }
}

fn random_state(rng: &mut Rng) -> State {
    let mut eta = rng.vector([500.0, 500.0, 30.0, 0.5, 0.4, std::f64::consts::PI]);
    eta[2] += 50.0;
    let mut nu = rng.vector([1.0, 1.0, 0.5, 0.5, 0.3, 0.3]);
    nu[0] += 1.5;
    State { eta, nu }
}

fn random_reference(rng: &mut Rng, x: &State, config: &MpcConfig) -> Vec<RefPoint> {
    let heading = rng.uniform(-3.2, 3.2);
    let speed = rng.uniform(0.5, 2.5);
    let offset = rng.vector([30.0, 30.0, 20.0, 0.0, 0.0, 0.0]);
    (1..=config.n_p)
        .map(|i| {
            let s = speed * config.pred_dt * i as f64;
            let mut eta_ref = x.eta + offset;
            eta_ref[0] += s * heading.cos();
            eta_ref[1] += s * heading.sin();
            eta_ref.fixed_rows_mut::<3>(3).copy_from_slice(&[0.0, 0.0, heading]);
            RefPoint { eta_ref, nu_ref: Vector6::new(speed, 0.0, 0.0, 0.0, 0.0, 0.0), path_angle: heading }
        })
        .collect()
}

/// Checks (15) on every move and (16) between consecutive moves (the first against `standing`).
fn assert_feasible(config: &MpcConfig, plan: &[Actuators], standing: Actuators, context: &str) {
    let l = &config.limits;
    let eps = 1e-9;
    let mut previous = l.clamp(standing, standing);
    for (j, u) in plan.iter().enumerate() {
        assert!(u.thrust >= -eps && u.thrust <= l.thrust_max + eps, "{context}: move {j} thrust {}", u.thrust);
        for fin in [u.delta_s, u.delta_r] {
            assert!(fin.abs() <= l.fin_max + eps, "{context}: move {j} fin {fin}");
        }
        let duration = config.move_blocks[j] as f64 * config.pred_dt;
        let fin_step = l.fin_rate_max * duration;
        assert!((u.delta_s - previous.delta_s).abs() <= fin_step + eps, "{context}: move {j} δ_s step");
        assert!((u.delta_r - previous.delta_r).abs() <= fin_step + eps, "{context}: move {j} δ_r step");
        let thrust_time = if j == 0 { duration.min(config.ts) } else { duration };
        let thrust_step = (config.thrust_rate_max * thrust_time).min(l.thrust_max);
        assert!((u.thrust - previous.thrust).abs() <= thrust_step + 1e-7, "{context}: move {j} thrust step");
        previous = *u;
    }
}

fn check_random_cycles(config: MpcConfig, seed: u64) {
    let mut rng = Rng(seed);
    for case in 0..8 {
        let mut mpc = Mpc::new(config.clone(), common::nominal()).unwrap();
        let l = &config.limits;
        let mut standing = Actuators::new(
            rng.uniform(0.0, l.thrust_max),
            rng.uniform(-l.fin_max, l.fin_max),
            rng.uniform(-l.fin_max, l.fin_max),
        );
        for cycle in 0..12 {
            let x_hat = random_state(&mut rng);
            let d_hat = rng.vector([3.0, 3.0, 1.0, 0.5, 0.5, 2.0]);
            let reference = random_reference(&mut rng, &x_hat, &config);
            let out = mpc.solve(&MpcInput {
                x_hat,
                d_hat,
                current: Vector3::zeros(),
                actuators: standing,
                reference: &reference,
            });
            let context = format!("seed {seed} case {case} cycle {cycle} ({:?})", out.status);
            assert_feasible(&config, mpc.plan(), standing, &context);
            assert_eq!(out.command, mpc.plan()[0], "{context}");
            standing = common::servo(&config, standing, out.command);
        }
    }
}

#[test]
fn every_plan_is_feasible_default_config() {
    check_random_cycles(MpcConfig::default(), 0x5eed_0001);
}

#[test]
fn every_plan_is_feasible_paper_layout() {
    let config = MpcConfig { mode: SqpMode::Full { max_iter: 5, tol: 1e-4 }, ..MpcConfig::paper() };
    check_random_cycles(config, 0x5eed_0002);
}

#[test]
fn invalid_input_falls_back_to_the_shifted_plan() {
    let config = MpcConfig::default();
    let mut mpc = Mpc::new(config.clone(), common::nominal()).unwrap();
    let plant = common::plant_on_line();
    let reference = common::line_reference(plant.state(), &config);
    let good = MpcInput {
        x_hat: *plant.state(),
        d_hat: Vector6::zeros(),
        current: Vector3::zeros(),
        actuators: plant.actuators(),
        reference: &reference,
    };
    let first = mpc.solve(&good);
    assert_ne!(first.status, MpcStatus::Failed);
    assert_eq!(mpc.failures(), 0);
    let before: Vec<Actuators> = mpc.plan().to_vec();

    let mut nan_state = good;
    nan_state.x_hat.nu[1] = f64::NAN;
    let short = MpcInput { reference: &reference[1..], ..good };
    for (k, bad) in [nan_state, short].iter().enumerate() {
        let out = mpc.solve(bad);
        assert_eq!(out.status, MpcStatus::Failed);
        assert_eq!(mpc.failures(), k as u64 + 1);
        assert!(out.command.is_finite() && out.cost.is_nan());
        assert_feasible(&config, mpc.plan(), good.actuators, "fallback");
    }
    // With single-step shifts inside 3-step moves, the shifted plan keeps its first command.
    assert_eq!(mpc.plan()[0], before[0]);
}

/// A cycle over its time budget stops at the next phase boundary and sends the best plan so
/// far: status TimeBudget, within the constraints, never a failure. A budget of 1 ns is over
/// before the first QP.
#[test]
fn an_exhausted_time_budget_ends_the_cycle_with_a_feasible_plan() {
    let full = SqpMode::Full { max_iter: 50, tol: 1e-12 };
    for mode in [SqpMode::RealTimeIteration, full] {
        let config = MpcConfig { mode, time_budget: Some(std::time::Duration::from_nanos(1)), ..MpcConfig::default() };
        let mut mpc = Mpc::new(config.clone(), common::nominal()).unwrap();
        let plant = common::plant_on_line();
        let reference = common::line_reference(plant.state(), &config);
        let input = MpcInput {
            x_hat: *plant.state(),
            d_hat: Vector6::zeros(),
            current: Vector3::zeros(),
            actuators: plant.actuators(),
            reference: &reference,
        };
        for cycle in 0..3 {
            let out = mpc.solve(&input);
            assert_eq!(out.status, MpcStatus::TimeBudget, "{mode:?} cycle {cycle}");
            assert!(out.sqp_iterations <= 1, "{mode:?}: {} iterations after the budget", out.sqp_iterations);
            assert_feasible(&config, mpc.plan(), input.actuators, "over budget");
        }
        assert_eq!(mpc.failures(), 0);
    }
}

/// Constraint (16) bounds the change of the command, u(k) − u(k−1): with a propeller that has
/// not answered yet (the measured thrust held at 0) the commanded thrust still rises at
/// `thrust_rate_max`, not by one step over the measured thrust (`docs/departures.md`, 1.7).
#[test]
fn the_thrust_rate_counts_from_the_last_command_not_a_lagging_propeller() {
    let config = MpcConfig::default();
    let mut mpc = Mpc::new(config.clone(), common::nominal()).unwrap();
    let mut x_hat = *common::plant_on_line().state();
    x_hat.nu[0] = 0.0;
    let reference = common::line_reference(&x_hat, &config);
    let standing = Actuators::new(0.0, 0.0, 0.0);
    let step = config.thrust_rate_max * config.ts;
    let mut last = 0.0;
    for cycle in 0..20 {
        let input = MpcInput {
            x_hat,
            d_hat: Vector6::zeros(),
            current: Vector3::zeros(),
            actuators: standing,
            reference: &reference,
        };
        let thrust = mpc.solve(&input).command.thrust;
        assert!(thrust - last <= step + 1e-9, "cycle {cycle}: thrust {last} -> {thrust} N, more than {step} N");
        last = thrust;
    }
    assert!(last > 8.0 * step, "after 1 s the command is {last} N: held within {step} N of the measured thrust");
}
