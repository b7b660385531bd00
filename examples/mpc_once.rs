//! One MPC solve: the vehicle at 50 m depth, 5 m east of a path that runs north, in still water
//! at 2 m/s. The MPC iterates its SQP to convergence (the default real-time iteration takes one
//! step per cycle and relies on the cycles before it) and prints the plan it found.
//!
//! `cargo run --release -p eddy-examples --example mpc_once`

use eddy_guidance::{Guidance, Path, RefPoint};
use eddy_model::{Actuators, Remus100, Remus100Params, State};
use eddy_mpc::{Mpc, MpcConfig, MpcInput, SqpMode};
use nalgebra::{Vector2, Vector3, Vector6};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let params = Remus100Params::default();
    // Table 2 with eddy's departures (docs/departures.md), and the paper's full SQP.
    let config = MpcConfig { mode: SqpMode::PAPER, ..MpcConfig::default() };
    let mut mpc = Mpc::new(config.clone(), Remus100::new(params.clone()))?;

    // The path from (East, North) = (0, 0) to (0, 1000) m, flown at 2 m/s through the water.
    let mut guidance = Guidance::new(Path::from_east_north(&[(0.0, 0.0), (0.0, 1000.0)], 50.0)?, 2.0, &params);
    let x_hat = State {
        eta: Vector6::new(100.0, 5.0, 50.0, 0.0, 0.0, 0.0), // NED (m), then roll, pitch, heading (rad)
        nu: Vector6::new(2.0, 0.0, 0.0, 0.0, 0.0, 0.0),     // surge 2 m/s
    };
    let here = guidance.update(&Vector2::new(x_hat.eta[0], x_hat.eta[1]));
    let mut reference = vec![RefPoint::default(); config.n_p];
    guidance.fill_reference(&here, x_hat.eta[2], x_hat.eta[5], &Vector3::zeros(), config.pred_dt, &mut reference);

    let out = mpc.solve(&MpcInput {
        x_hat,
        d_hat: Vector6::zeros(), // no disturbance estimate: the observer-less MPC
        current: Vector3::zeros(),
        actuators: Actuators::new(10.0, 0.0, 0.0),
        reference: &reference,
    });
    let t = out.times;
    println!("cross-track error: {:.2} m (east of the path)", here.cross_track);
    println!("status:            {:?} after {} SQP iteration(s), cost {:.1}", out.status, out.sqp_iterations, out.cost);
    println!("solve time:        {:.3} ms", (t.simulate + t.linearise + t.condense + t.qp).as_secs_f64() * 1e3);
    let (thrust, stern, rudder) =
        (out.command.thrust, out.command.delta_s.to_degrees(), out.command.delta_r.to_degrees());
    println!("first move:        thrust {thrust:.2} N, stern plane {stern:.2}°, rudder {rudder:.2}°");
    let rudder: Vec<String> = mpc.plan().iter().map(|u| format!("{:.1}", u.delta_r.to_degrees())).collect();
    println!(
        "rudder plan:       {}° (moves of {:?} steps of {} s)",
        rudder.join(", "),
        config.move_blocks,
        config.pred_dt
    );
    Ok(())
}
