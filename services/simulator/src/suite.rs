//! A vehicle's navigation sensors, each at its own rate and latency, seeded: a Doppler velocity
//! log (bottom and water track), an attitude and heading reference (attitude with a slowly
//! wandering bias, body rates), a pressure depth sensor and optional position fixes (USBL, or
//! GPS at the surface). [`SensorSuite::sample`] is called once per control period with the
//! truth and returns the readings that arrive in that period. Pure code, no I/O; the numbers of
//! the `remus100` profile and where they come from are in `docs/sensors.md`.

use std::collections::VecDeque;

use eddy_model::dynamics::State;
use eddy_model::kinematics::rotation;
use eddy_model::settings::{check, Key, OutOfRange};
use nalgebra::{Vector2, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// The highest rate (Hz) a sensor may have: the control rate, one sample per period.
pub const MAX_RATE_HZ: f64 = 20.0;

/// The valid range of a sensor's rate.
const RATE: &str = "greater than 0, at most 20 Hz (the control rate)";
/// The valid range of a latency or a delay.
const LATENCY: &str = "0 to 5 s";
/// The valid range of a standard deviation.
const SIGMA: &str = "0 to 100, finite";

/// The Doppler velocity log: velocity over ground (bottom track) and through the water (water
/// track), body frame, at each ping.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DvlSpec {
    /// Ping rate (Hz).
    pub rate_hz: f64,
    /// From the ping to its velocity's arrival (s).
    pub latency_s: f64,
    /// σ per axis proportional to the speed (a fraction of |v|).
    pub sigma_fraction: f64,
    /// σ per axis at zero speed (m/s), added to the proportional part.
    pub sigma_floor_m_s: f64,
    /// Probability that a ping gives no velocity (no bottom lock, a bad ping).
    pub dropout: f64,
}

/// The attitude and heading reference: roll, pitch, heading with a Gauss–Markov bias (a slowly
/// wandering offset) and white noise, body rates with white noise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AhrsSpec {
    /// Output rate (Hz).
    pub rate_hz: f64,
    /// From the sample to its arrival (s).
    pub latency_s: f64,
    /// White-noise σ of roll, pitch, heading (rad).
    pub sigma_attitude_rad: [f64; 3],
    /// Stationary σ of the bias of roll, pitch, heading (rad).
    pub bias_sigma_rad: [f64; 3],
    /// Correlation time of the bias (s): a first-order Gauss–Markov process.
    pub bias_tau_s: f64,
    /// White-noise σ of the body rates p, q, r (rad/s).
    pub sigma_rate_rad_s: f64,
}

/// The pressure depth sensor.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthSpec {
    /// Output rate (Hz).
    pub rate_hz: f64,
    /// From the sample to its arrival (s).
    pub latency_s: f64,
    /// White-noise σ of the depth (m).
    pub sigma_m: f64,
}

/// Where absolute position fixes come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FixKind {
    /// None: dead reckoning alone.
    None,
    /// An ultra-short-baseline fix from the support ship, at any depth.
    Usbl,
    /// A GPS fix, only with the antenna out of the water (depth below 0.5 m).
    Gps,
}

/// Horizontal position: dead reckoning from the DVL and the heading, with optional fixes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositionSpec {
    /// The source of absolute fixes.
    pub fix: FixKind,
    /// Fix rate (Hz).
    pub fix_rate_hz: f64,
    /// σ per horizontal axis of a fix (m).
    pub fix_sigma_m: f64,
    /// From the fix's time to its arrival (s): acoustic travel and processing.
    pub fix_delay_s: f64,
}

impl Default for DvlSpec {
    fn default() -> Self {
        Profile::Ideal.suite().dvl
    }
}
impl Default for AhrsSpec {
    fn default() -> Self {
        Profile::Ideal.suite().ahrs
    }
}
impl Default for DepthSpec {
    fn default() -> Self {
        Profile::Ideal.suite().depth
    }
}
impl Default for PositionSpec {
    fn default() -> Self {
        Profile::Ideal.suite().position
    }
}

/// The sensors' settings, one table per sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct SuiteSpec {
    pub dvl: DvlSpec,
    pub ahrs: AhrsSpec,
    pub depth: DepthSpec,
    pub position: PositionSpec,
}

/// A named set of sensor settings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Every value exact and fresh every control period (the paper's, and `[noise]`'s).
    #[default]
    Ideal,
    /// The instruments a REMUS 100 carries (`docs/sensors.md`).
    Remus100,
}

impl Profile {
    /// The profile names, as a scenario writes them.
    pub const NAMES: [&'static str; 2] = ["ideal", "remus100"];

    /// The profile's settings.
    pub fn suite(self) -> SuiteSpec {
        match self {
            Profile::Ideal => SuiteSpec {
                dvl: DvlSpec { rate_hz: 20.0, latency_s: 0.0, sigma_fraction: 0.0, sigma_floor_m_s: 0.0, dropout: 0.0 },
                ahrs: AhrsSpec {
                    rate_hz: 20.0,
                    latency_s: 0.0,
                    sigma_attitude_rad: [0.0; 3],
                    bias_sigma_rad: [0.0; 3],
                    bias_tau_s: 300.0,
                    sigma_rate_rad_s: 0.0,
                },
                depth: DepthSpec { rate_hz: 20.0, latency_s: 0.0, sigma_m: 0.0 },
                position: PositionSpec { fix: FixKind::None, fix_rate_hz: 0.1, fix_sigma_m: 0.0, fix_delay_s: 0.0 },
            },
            // Values and their sources: docs/sensors.md, "The remus100 profile".
            Profile::Remus100 => SuiteSpec {
                dvl: DvlSpec {
                    rate_hz: 5.0,
                    latency_s: 0.1,
                    sigma_fraction: 0.004,
                    sigma_floor_m_s: 0.005,
                    dropout: 0.02,
                },
                ahrs: AhrsSpec {
                    rate_hz: 20.0,
                    latency_s: 0.05,
                    sigma_attitude_rad: [0.0017, 0.0017, 0.0035],
                    bias_sigma_rad: [0.0017, 0.0017, 0.0087],
                    bias_tau_s: 300.0,
                    sigma_rate_rad_s: 0.002,
                },
                depth: DepthSpec { rate_hz: 10.0, latency_s: 0.05, sigma_m: 0.02 },
                position: PositionSpec { fix: FixKind::Usbl, fix_rate_hz: 0.1, fix_sigma_m: 2.0, fix_delay_s: 1.5 },
            },
        }
    }
}

impl DvlSpec {
    /// The keys of `[sensors.dvl]`, in order.
    pub const KEYS: &'static [Key] = &[
        Key::new("rate_hz", "Hz, ping rate", RATE),
        Key::new("latency_s", "s, ping to arrival", LATENCY),
        Key::new("sigma_fraction", "σ per axis as a fraction of the speed", "0 to 1"),
        Key::new("sigma_floor_m_s", "m/s, σ per axis at zero speed", SIGMA),
        Key::new("dropout", "probability that a ping gives nothing", "0 to 1 (1 excluded)"),
    ];

    pub fn validate(&self) -> Result<(), OutOfRange> {
        rate(Self::KEYS, "rate_hz", self.rate_hz)?;
        latency(Self::KEYS, "latency_s", self.latency_s)?;
        let f = self.sigma_fraction;
        check(Self::KEYS, "sigma_fraction", (0.0..=1.0).contains(&f), f)?;
        sigma(Self::KEYS, "sigma_floor_m_s", self.sigma_floor_m_s)?;
        check(Self::KEYS, "dropout", (0.0..1.0).contains(&self.dropout), self.dropout)
    }
}

impl AhrsSpec {
    /// The keys of `[sensors.ahrs]`, in order.
    pub const KEYS: &'static [Key] = &[
        Key::new("rate_hz", "Hz", RATE),
        Key::new("latency_s", "s, sample to arrival", LATENCY),
        Key::new("sigma_attitude_rad", "rad, white-noise σ of roll, pitch, heading", SIGMA),
        Key::new("bias_sigma_rad", "rad, stationary σ of the bias of roll, pitch, heading", SIGMA),
        Key::new("bias_tau_s", "s, correlation time of the bias (Gauss–Markov)", "greater than 0, at most 1e6 s"),
        Key::new("sigma_rate_rad_s", "rad/s, white-noise σ of p, q, r", SIGMA),
    ];

    pub fn validate(&self) -> Result<(), OutOfRange> {
        rate(Self::KEYS, "rate_hz", self.rate_hz)?;
        latency(Self::KEYS, "latency_s", self.latency_s)?;
        sigmas(Self::KEYS, "sigma_attitude_rad", &self.sigma_attitude_rad)?;
        sigmas(Self::KEYS, "bias_sigma_rad", &self.bias_sigma_rad)?;
        let tau = self.bias_tau_s;
        check(Self::KEYS, "bias_tau_s", tau > 0.0 && tau <= 1e6, tau)?;
        sigma(Self::KEYS, "sigma_rate_rad_s", self.sigma_rate_rad_s)
    }
}

impl DepthSpec {
    /// The keys of `[sensors.depth]`, in order.
    pub const KEYS: &'static [Key] = &[
        Key::new("rate_hz", "Hz", RATE),
        Key::new("latency_s", "s, sample to arrival", LATENCY),
        Key::new("sigma_m", "m, white-noise σ", SIGMA),
    ];

    pub fn validate(&self) -> Result<(), OutOfRange> {
        rate(Self::KEYS, "rate_hz", self.rate_hz)?;
        latency(Self::KEYS, "latency_s", self.latency_s)?;
        sigma(Self::KEYS, "sigma_m", self.sigma_m)
    }
}

impl PositionSpec {
    /// The keys of `[sensors.position]`, in order.
    pub const KEYS: &'static [Key] = &[
        Key::new("fix", "\"none\" | \"usbl\" | \"gps\" (at the surface only)", "one of those"),
        Key::new("fix_rate_hz", "Hz", RATE),
        Key::new("fix_sigma_m", "m, σ per horizontal axis", SIGMA),
        Key::new("fix_delay_s", "s, fix time to arrival", LATENCY),
    ];

    pub fn validate(&self) -> Result<(), OutOfRange> {
        rate(Self::KEYS, "fix_rate_hz", self.fix_rate_hz)?;
        sigma(Self::KEYS, "fix_sigma_m", self.fix_sigma_m)?;
        latency(Self::KEYS, "fix_delay_s", self.fix_delay_s)
    }
}

impl SuiteSpec {
    /// Checks every sensor; the error names the table (`dvl`, …) and the key.
    pub fn validate(&self) -> Result<(), (&'static str, OutOfRange)> {
        self.dvl.validate().map_err(|e| ("dvl", e))?;
        self.ahrs.validate().map_err(|e| ("ahrs", e))?;
        self.depth.validate().map_err(|e| ("depth", e))?;
        self.position.validate().map_err(|e| ("position", e))
    }

    /// The longest time (s) from a sample to its arrival.
    pub fn max_latency(&self) -> f64 {
        [self.dvl.latency_s, self.ahrs.latency_s, self.depth.latency_s, self.position.fix_delay_s]
            .into_iter()
            .fold(0.0, f64::max)
    }
}

fn rate(keys: &[Key], name: &'static str, v: f64) -> Result<(), OutOfRange> {
    check(keys, name, v > 0.0 && v <= MAX_RATE_HZ, v)
}

fn latency(keys: &[Key], name: &'static str, v: f64) -> Result<(), OutOfRange> {
    check(keys, name, (0.0..=5.0).contains(&v), v)
}

fn sigma(keys: &[Key], name: &'static str, v: f64) -> Result<(), OutOfRange> {
    check(keys, name, (0.0..=100.0).contains(&v), v)
}

fn sigmas(keys: &[Key], name: &'static str, v: &[f64; 3]) -> Result<(), OutOfRange> {
    check(keys, name, v.iter().all(|s| (0.0..=100.0).contains(s)), v)
}

/// A DVL ping: body-frame velocity over ground and through the water (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DvlReading {
    pub ground: [f64; 3],
    pub water: [f64; 3],
}

/// An AHRS sample: roll, pitch, heading (rad) and body rates p, q, r (rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AhrsReading {
    pub attitude: [f64; 3],
    pub rates: [f64; 3],
}

/// A reading and the time (s) it was taken, which is earlier than its arrival by the latency.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timed<T> {
    pub t: f64,
    pub value: T,
}

/// What arrived in one control period: the newest reading of each sensor, if any.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Readings {
    pub dvl: Option<Timed<DvlReading>>,
    pub ahrs: Option<Timed<AhrsReading>>,
    /// Depth (m, positive down).
    pub depth: Option<Timed<f64>>,
    /// North, East (m).
    pub fix: Option<Timed<[f64; 2]>>,
}

/// Sensor indices: the bit of each in a measurement's `fresh` and `invalid` sets.
pub mod sensor {
    pub const DVL: usize = 0;
    pub const AHRS: usize = 1;
    pub const DEPTH: usize = 2;
    pub const FIX: usize = 3;
    pub const COUNT: usize = 4;
    pub const NAMES: [&str; COUNT] = ["dvl", "ahrs", "depth", "fix"];
}

/// A sensor's sampling clock and the samples on their way.
struct Channel<T> {
    period: f64,
    latency: f64,
    /// The number of the next sample: it is due at `next · period`.
    next: u64,
    queue: VecDeque<(f64, Timed<T>)>,
}

impl<T: Copy> Channel<T> {
    fn new(rate_hz: f64, latency: f64) -> Self {
        Self { period: 1.0 / rate_hz, latency, next: 0, queue: VecDeque::new() }
    }

    /// True when a sample is due at `t` (and schedules the next).
    fn due(&mut self, t: f64) -> bool {
        if t + 1e-9 < self.next as f64 * self.period {
            return false;
        }
        while self.next as f64 * self.period <= t + 1e-9 {
            self.next += 1;
        }
        true
    }

    fn send(&mut self, t: f64, value: T) {
        self.queue.push_back((t + self.latency, Timed { t, value }));
    }

    /// The newest sample that has arrived by `t`.
    fn receive(&mut self, t: f64) -> Option<Timed<T>> {
        let mut newest = None;
        while self.queue.front().is_some_and(|(arrival, _)| *arrival <= t + 1e-9) {
            newest = self.queue.pop_front().map(|(_, s)| s);
        }
        newest
    }
}

/// What a period's draw needs of the plant: the state and the water's velocity (earth frame).
#[derive(Clone, Copy, Debug)]
pub struct SensedTruth<'a> {
    pub t: f64,
    pub state: &'a State,
    pub current: &'a Vector3<f64>,
}

/// The seeded sensors. Each has its own random stream of `seed`, so changing one sensor's
/// settings leaves the others' noise as it was.
pub struct SensorSuite {
    spec: SuiteSpec,
    rng: [ChaCha8Rng; sensor::COUNT],
    dvl: Channel<DvlReading>,
    ahrs: Channel<AhrsReading>,
    depth: Channel<f64>,
    fix: Channel<[f64; 2]>,
    /// The AHRS's attitude bias now (rad) and when it was last advanced.
    bias: [f64; 3],
    bias_t: f64,
    dropouts: u64,
}

impl SensorSuite {
    pub fn new(spec: SuiteSpec, seed: u64) -> Self {
        let rng = std::array::from_fn(|i| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            r.set_stream(i as u64 + 1);
            r
        });
        let mut suite = Self {
            dvl: Channel::new(spec.dvl.rate_hz, spec.dvl.latency_s),
            ahrs: Channel::new(spec.ahrs.rate_hz, spec.ahrs.latency_s),
            depth: Channel::new(spec.depth.rate_hz, spec.depth.latency_s),
            fix: Channel::new(spec.position.fix_rate_hz, spec.position.fix_delay_s),
            rng,
            bias: [0.0; 3],
            bias_t: 0.0,
            dropouts: 0,
            spec,
        };
        // The bias starts drawn from its stationary distribution.
        let sigma = suite.spec.ahrs.bias_sigma_rad;
        for (b, s) in suite.bias.iter_mut().zip(sigma) {
            *b = s * gauss(&mut suite.rng[sensor::AHRS]);
        }
        suite
    }

    pub fn spec(&self) -> &SuiteSpec {
        &self.spec
    }

    /// DVL pings lost so far.
    pub fn dropouts(&self) -> u64 {
        self.dropouts
    }

    /// Samples the sensors that are due at `truth.t` and returns what arrives by then.
    pub fn sample(&mut self, truth: &SensedTruth) -> Readings {
        let (t, x) = (truth.t, truth.state);
        if self.dvl.due(t) {
            let rng = &mut self.rng[sensor::DVL];
            let lost = rng_uniform(rng) < self.spec.dvl.dropout;
            let r = rotation(x.eta[3], x.eta[4], x.eta[5]);
            let ground = Vector3::new(x.nu[0], x.nu[1], x.nu[2]);
            let water = ground - r.transpose() * truth.current;
            let d = &self.spec.dvl;
            let noisy = |v: Vector3<f64>, rng: &mut ChaCha8Rng| {
                let s = d.sigma_fraction * v.norm() + d.sigma_floor_m_s;
                [v[0] + s * gauss(rng), v[1] + s * gauss(rng), v[2] + s * gauss(rng)]
            };
            let reading = DvlReading { ground: noisy(ground, rng), water: noisy(water, rng) };
            if lost {
                self.dropouts += 1;
            } else {
                self.dvl.send(t, reading);
            }
        }
        if self.ahrs.due(t) {
            let a = &self.spec.ahrs;
            let rng = &mut self.rng[sensor::AHRS];
            let decay = (-(t - self.bias_t) / a.bias_tau_s).exp();
            let drive = (1.0 - decay * decay).sqrt();
            for (b, s) in self.bias.iter_mut().zip(a.bias_sigma_rad) {
                *b = *b * decay + s * drive * gauss(rng);
            }
            self.bias_t = t;
            let attitude = std::array::from_fn(|i| x.eta[3 + i] + self.bias[i] + a.sigma_attitude_rad[i] * gauss(rng));
            let rates = std::array::from_fn(|i| x.nu[3 + i] + a.sigma_rate_rad_s * gauss(rng));
            self.ahrs.send(t, AhrsReading { attitude, rates });
        }
        if self.depth.due(t) {
            let z = x.eta[2] + self.spec.depth.sigma_m * gauss(&mut self.rng[sensor::DEPTH]);
            self.depth.send(t, z);
        }
        let p = &self.spec.position;
        if p.fix != FixKind::None && self.fix.due(t) {
            let rng = &mut self.rng[sensor::FIX];
            let noise = Vector2::new(gauss(rng), gauss(rng)) * p.fix_sigma_m;
            let visible = p.fix == FixKind::Usbl || x.eta[2] < 0.5;
            if visible {
                self.fix.send(t, [x.eta[0] + noise[0], x.eta[1] + noise[1]]);
            }
        }
        Readings {
            dvl: self.dvl.receive(t),
            ahrs: self.ahrs.receive(t),
            depth: self.depth.receive(t),
            fix: self.fix.receive(t),
        }
    }
}

fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    StandardNormal.sample(rng)
}

fn rng_uniform(rng: &mut ChaCha8Rng) -> f64 {
    rand::Rng::random::<f64>(rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector6;

    fn truth_run(spec: SuiteSpec, seed: u64, seconds: f64) -> Vec<(f64, Readings)> {
        let state = State {
            eta: Vector6::new(10.0, 20.0, 30.0, 0.01, -0.02, 0.5),
            nu: Vector6::new(2.0, 0.1, 0.0, 0.0, 0.0, 0.01),
        };
        let current = Vector3::new(0.5, 0.0, 0.0);
        let mut suite = SensorSuite::new(spec, seed);
        (0..(seconds / 0.05).round() as usize)
            .map(|k| {
                let t = k as f64 * 0.05;
                (t, suite.sample(&SensedTruth { t, state: &state, current: &current }))
            })
            .collect()
    }

    #[test]
    fn each_sensor_keeps_its_rate_and_latency() {
        let run = truth_run(Profile::Remus100.suite(), 3, 100.0);
        let count = |f: fn(&Readings) -> bool| run.iter().filter(|(_, r)| f(r)).count();
        let dvl = count(|r| r.dvl.is_some());
        assert!((480..=500).contains(&dvl), "{dvl} pings in 100 s at 5 Hz with 2 % dropouts");
        assert_eq!(count(|r| r.ahrs.is_some()), 1999, "20 Hz, the first arrives one period late");
        assert_eq!(count(|r| r.depth.is_some()), 1000);
        assert_eq!(count(|r| r.fix.is_some()), 10, "0.1 Hz, 1.5 s late");
        for (t, r) in &run {
            let age = |s: f64| t - s;
            if let Some(d) = r.dvl {
                assert!((age(d.t) - 0.1).abs() < 1e-9, "dvl age {}", age(d.t));
            }
            if let Some(f) = r.fix {
                assert!((age(f.t) - 1.5).abs() < 1e-9, "fix age {}", age(f.t));
            }
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_readings_and_another_seed_others() {
        let a = truth_run(Profile::Remus100.suite(), 9, 20.0);
        assert_eq!(a, truth_run(Profile::Remus100.suite(), 9, 20.0));
        assert_ne!(a, truth_run(Profile::Remus100.suite(), 10, 20.0));
    }

    #[test]
    fn the_ideal_profile_reads_the_truth_every_period() {
        let run = truth_run(Profile::Ideal.suite(), 1, 1.0);
        for (t, r) in &run {
            let dvl = r.dvl.unwrap();
            assert_eq!(dvl.t, *t);
            assert_eq!(dvl.value.ground, [2.0, 0.1, 0.0]);
            assert_eq!(r.ahrs.unwrap().value.attitude, [0.01, -0.02, 0.5]);
            assert_eq!(r.depth.unwrap().value, 30.0);
            assert!(r.fix.is_none());
        }
    }

    #[test]
    fn the_dvl_noise_grows_with_the_speed_and_the_heading_bias_wanders() {
        let spec =
            SuiteSpec { dvl: DvlSpec { dropout: 0.0, ..Profile::Remus100.suite().dvl }, ..Profile::Remus100.suite() };
        let run = truth_run(spec.clone(), 5, 2000.0);
        let errors: Vec<f64> = run.iter().filter_map(|(_, r)| r.dvl).map(|d| d.value.ground[0] - 2.0).collect();
        let sd = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        let want = spec.dvl.sigma_fraction * (2.0f64.powi(2) + 0.01).sqrt() + spec.dvl.sigma_floor_m_s;
        assert!((sd / want - 1.0).abs() < 0.05, "sd {sd}, want {want}");
        // The heading error: white noise about a bias that changes over minutes, not between samples.
        let psi: Vec<f64> = run.iter().filter_map(|(_, r)| r.ahrs).map(|a| a.value.attitude[2] - 0.5).collect();
        let step_sd = (psi.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>() / (psi.len() - 1) as f64).sqrt();
        let white = spec.ahrs.sigma_attitude_rad[2];
        assert!((step_sd / (white * 2f64.sqrt()) - 1.0).abs() < 0.05, "sample-to-sample sd {step_sd}");
        let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
        let (first, last) = (mean(&psi[..2000]), mean(&psi[psi.len() - 2000..]));
        assert!((first - last).abs() > white, "the bias did not move: {first} then {last}");
    }

    #[test]
    fn gps_fixes_only_at_the_surface() {
        let spec = SuiteSpec {
            position: PositionSpec { fix: FixKind::Gps, fix_rate_hz: 1.0, fix_sigma_m: 1.0, fix_delay_s: 0.0 },
            ..Profile::Remus100.suite()
        };
        assert!(truth_run(spec, 1, 10.0).iter().all(|(_, r)| r.fix.is_none()), "a fix at 30 m depth");
    }

    #[test]
    fn bad_settings_name_their_key() {
        let mut s = Profile::Remus100.suite();
        s.dvl.rate_hz = 0.0;
        let (table, e) = s.validate().unwrap_err();
        assert_eq!((table, e.key), ("dvl", "rate_hz"));
        s.dvl.rate_hz = 25.0;
        assert_eq!(s.validate().unwrap_err().1.key, "rate_hz");
        let mut s = Profile::Remus100.suite();
        s.ahrs.sigma_attitude_rad[1] = -0.1;
        assert_eq!(s.validate().unwrap_err(), ("ahrs", s.ahrs.validate().unwrap_err()));
        let mut s = Profile::Remus100.suite();
        s.depth.sigma_m = f64::NAN;
        assert_eq!(s.validate().unwrap_err().1.key, "sigma_m");
        assert!(Profile::Remus100.suite().validate().is_ok() && Profile::Ideal.suite().validate().is_ok());
    }
}
