use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::ensure;
use eddy_model::{ActuatorLimits, Actuators, Remus100Params, State};
use eddy_simulator::{ConstantCurrent, CurrentField, NoCurrent, Plant, PlantConfig, Vortex};
use serde_json::json;

use crate::exit::{self, Failure};
use crate::output;
use crate::parse::{finite, positive, within};
use crate::plot::{self, Line, Panel};

/// Fly the REMUS 100 plant open loop, holding one actuator command.
///
/// The vehicle starts at η = [x0, y0, 0, 0, 0, 0] (NED position, Euler angles zero) with
/// ν = [u0, 0, 0, 0, 0, 0], the fins at 0 and the propeller already at the commanded thrust
/// (the plant's thrust has no lag). The command is held for the whole run; the fins slew
/// toward it at 5°/s, and the plant (RK4, 10 sub-steps) advances one control period of
/// 0.05 s at a time. The duration is rounded to a whole number of periods.
///
/// Signs: +stern pitches the nose down (dive), +rudder turns to port. The default buoyancy
/// is 306 N against a weight of 299 N (7 N light; the model has no sea surface). The
/// open-loop vehicle is unstable in both planes, and starting at zero roll rather than at
/// the propeller's trim roll seeds a spiral within seconds: compare runs over short
/// horizons only.
///
/// Writes into --out:
///   timeseries.csv  one row per control period from t = 0 through the duration, SI units,
///                   angles in rad, columns
///                   t,x,y,z,phi,theta,psi,u,v,w,p,q,r,delta_s,delta_r,thrust
///                   (the actuator columns are the values standing at time t)
///   maneuver.png    the track (North against East) and panels of depth, attitude,
///                   velocities, rates and fins
///   summary.json    the final state and the wall time of the simulation loop
/// A directory that already holds a timeseries.csv is refused unless --force is given.
#[derive(Debug, clap::Args)]
#[command(verbatim_doc_comment, allow_negative_numbers = true, after_long_help = exit::help())]
pub struct Maneuver {
    /// Propeller thrust (N), 0 … 200
    #[arg(long, value_name = "N", default_value_t = Remus100Params::default().t_cruise,
          value_parser = within(0.0, ActuatorLimits::default().thrust_max, "N"))]
    thrust: f64,
    /// Stern-plane angle δ_s (deg), -20 … 20; + pitches the nose down
    #[arg(long, value_name = "DEG", default_value_t = 0.0, value_parser = fin_angle())]
    stern: f64,
    /// Rudder angle δ_r (deg), -20 … 20; + turns to port
    #[arg(long, value_name = "DEG", default_value_t = 0.0, value_parser = fin_angle())]
    rudder: f64,
    /// Simulated time (s), 0 … 3600
    #[arg(long, value_name = "S", default_value_t = 60.0, value_parser = within(0.0, 3600.0, "s"))]
    duration: f64,
    /// Initial surge speed u0 (m/s)
    #[arg(long, value_name = "M_PER_S", default_value_t = CRUISE_SPEED, value_parser = finite)]
    u0: f64,
    /// Initial North position x0 (m)
    #[arg(long, value_name = "N", default_value_t = 0.0, value_parser = finite)]
    x0: f64,
    /// Initial East position y0 (m)
    #[arg(long, value_name = "E", default_value_t = 0.0, value_parser = finite)]
    y0: f64,
    /// Buoyancy B (N), > 0; the weight is 299 N
    #[arg(long, value_name = "NEWTON", default_value_t = Remus100Params::default().buoyancy,
          value_parser = positive("N"))]
    buoyancy: f64,
    /// Constant current speed (m/s), 0 … 5; needs --current-dir
    #[arg(long, value_name = "M_PER_S", requires = "current_dir",
          value_parser = within(0.0, MAX_CURRENT, "m/s"))]
    current_speed: Option<f64>,
    /// Direction the current flows toward (deg from North toward East); needs --current-speed
    #[arg(long, value_name = "DEG", requires = "current_speed", value_parser = finite)]
    current_dir: Option<f64>,
    /// The paper's vortex current (centre N 1500 m, E 1200 m, R_v 500 m, V_max 2 m/s)
    #[arg(long, conflicts_with_all = ["current_speed", "current_dir"])]
    vortex: bool,
    /// Output directory
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Overwrite the results of an earlier run in --out
    #[arg(long)]
    force: bool,
}

/// Straight-flight surge speed at the cruise thrust of 3.86 N (m/s).
const CRUISE_SPEED: f64 = 1.5436;
const MAX_CURRENT: f64 = 5.0;

const HEADER: [&str; 16] =
    ["t", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r", "delta_s", "delta_r", "thrust"];
type Row = [f64; 16];

pub fn run(args: &Maneuver) -> Result<(), Failure> {
    output::prepare_dir(&args.out, "timeseries.csv", args.force)?;
    let (rows, wall) = simulate(args)?;
    output::write_csv(&args.out.join("timeseries.csv"), &HEADER, &rows)?;
    plot(&args.out.join("maneuver.png"), &rows)?;
    output::write_json(&args.out.join("summary.json"), &summary(&rows, wall))?;
    println!("{}", describe(&rows, wall, &args.out));
    Ok(())
}

fn fin_angle() -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    let max = ActuatorLimits::default().fin_max.to_degrees();
    within(-max, max, "deg")
}

/// Runs the plant; returns one row per control period (t = 0 included) and the wall time of
/// the loop.
fn simulate(args: &Maneuver) -> anyhow::Result<(Vec<Row>, Duration)> {
    let config = PlantConfig::default();
    let steps = (args.duration / config.ts).round() as usize;
    let params = Remus100Params { buoyancy: args.buoyancy, ..Default::default() };
    let command = Actuators::new(args.thrust, args.stern.to_radians(), args.rudder.to_radians());
    let mut plant =
        Plant::new(params, config, initial_state(args)).with_actuators(Actuators::new(args.thrust, 0.0, 0.0));
    let field = current(args);
    let started = Instant::now();
    let mut rows = Vec::with_capacity(steps + 1);
    rows.push(sample(&plant));
    for _ in 0..steps {
        plant.step(command, field.as_ref());
        ensure!(plant.state().is_finite(), "the simulation diverged at t = {} s", plant.time());
        rows.push(sample(&plant));
    }
    Ok((rows, started.elapsed()))
}

fn initial_state(args: &Maneuver) -> State {
    let mut x = State::default();
    x.eta[0] = args.x0;
    x.eta[1] = args.y0;
    x.nu[0] = args.u0;
    x
}

fn current(args: &Maneuver) -> Box<dyn CurrentField> {
    match (args.vortex, args.current_speed, args.current_dir) {
        (true, _, _) => Box::new(Vortex::default()),
        (false, Some(speed), Some(dir)) => Box::new(ConstantCurrent { speed, direction: dir.to_radians() }),
        _ => Box::new(NoCurrent),
    }
}

fn sample(plant: &Plant) -> Row {
    let (x, a) = (plant.state(), plant.actuators());
    let mut row = [0.0; 16];
    row[0] = plant.time();
    row[1..7].copy_from_slice(x.eta.as_slice());
    row[7..13].copy_from_slice(x.nu.as_slice());
    row[13..].copy_from_slice(&[a.delta_s, a.delta_r, a.thrust]);
    row
}

/// summary.json: the number of control periods, the loop's wall time and the final row, by
/// column name.
fn summary(rows: &[Row], wall: Duration) -> serde_json::Value {
    let last = rows.last().expect("the row at t = 0 is always there");
    let final_state: serde_json::Map<_, _> = HEADER.iter().zip(last).map(|(k, v)| (k.to_string(), json!(v))).collect();
    json!({ "steps": rows.len() - 1, "wall_time_s": wall.as_secs_f64(), "final": final_state })
}

/// The one-paragraph summary printed at the end of a run.
fn describe(rows: &[Row], wall: Duration, out: &Path) -> String {
    let [t, x, y, z, phi, theta, psi, u, v, w, ..] = *rows.last().expect("the row at t = 0 is always there");
    format!(
        "After {t} s: North {x:.2} m, East {y:.2} m, depth {z:.2} m; speed {:.3} m/s \
         (surge {u:.3} m/s); heading {:.1}°, roll {:.1}°, pitch {:.1}°. Simulated {} control \
         periods in {:.3} s of wall time. Results in {}.",
        (u * u + v * v + w * w).sqrt(),
        psi.to_degrees().rem_euclid(360.0),
        phi.to_degrees(),
        theta.to_degrees(),
        rows.len() - 1,
        wall.as_secs_f64(),
        out.display()
    )
}

/// The track on the left, the time-series panels stacked on the right.
fn plot(path: &Path, rows: &[Row]) -> anyhow::Result<()> {
    let column =
        |label, col: usize, scale: f64| Line { label, points: rows.iter().map(|r| (r[0], r[col] * scale)).collect() };
    let deg = 1f64.to_degrees();
    let panels = [
        Panel { title: "Depth", y_label: "z (m, down)", lines: vec![column("z", 3, 1.0)] },
        Panel {
            title: "Attitude",
            y_label: "deg",
            lines: vec![column("φ roll", 4, deg), column("θ pitch", 5, deg), column("ψ yaw", 6, deg)],
        },
        Panel {
            title: "Velocity",
            y_label: "m/s",
            lines: vec![column("u", 7, 1.0), column("v", 8, 1.0), column("w", 9, 1.0)],
        },
        Panel {
            title: "Rates",
            y_label: "deg/s",
            lines: vec![column("p", 10, deg), column("q", 11, deg), column("r", 12, deg)],
        },
        Panel {
            title: "Fins", y_label: "deg", lines: vec![column("δs stern", 13, deg), column("δr rudder", 14, deg)]
        },
    ];
    let track = Line { label: "track", points: rows.iter().map(|r| (r[2], r[1])).collect() };
    plot::png(path, (1800, 1200), |root| {
        let (left, right) = root.split_horizontally(780);
        plot::track(&left, "Track", &[track])?;
        plot::panels(&right, &panels, 1)
    })
}
