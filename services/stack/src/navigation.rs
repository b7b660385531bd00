//! The navigation filter between the sensor suite and the controllers: what a fielded AUV's
//! navigation computer does. Every control period it propagates the velocity through the water
//! with the nominal model and the actuators standing, the position by dead reckoning (that
//! velocity plus the estimated current, rotated by the attitude), and the attitude from the
//! newest AHRS sample over its age; each reading that arrives corrects the state it measures
//! at the time it was taken (the latency is not mistaken for motion). A fixed-gain
//! (steady-state Kalman) filter; the gains are `[navigation]`. A reading that is not finite is
//! refused, counted and never reaches the state. Pure code, no I/O; `docs/sensors.md` has the
//! design and its measured effect.

use std::collections::VecDeque;

use eddy_model::kinematics::{euler_rates, rotation};
use eddy_model::settings::{check, Key, OutOfRange};
use eddy_model::{Actuators, Remus100, State};
use eddy_shared_types::Measurement;
use eddy_simulator::suite::{sensor, Readings, Timed};
use nalgebra::{Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// The filter's gains, `[navigation]` (used with a sensor suite only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavigationSettings {
    /// Share of a DVL ping's water-track innovation taken into the velocity through the water.
    pub velocity_gain: f64,
    /// Time constant (s) of the current estimate (bottom track less water track).
    pub current_tau_s: f64,
    /// Share of a depth sample's innovation taken into the depth.
    pub depth_gain: f64,
    /// Share of a position fix's innovation taken into the horizontal position.
    pub fix_gain: f64,
    /// Time constant (s) over which a fix's correction is worked into the position: a fix
    /// never steps the position the guidance steers by.
    pub fix_tau_s: f64,
    /// Share of a gyro sample's innovation taken into the body rates (propagated by the
    /// model between samples).
    pub rate_gain: f64,
    /// Share of an AHRS attitude's innovation taken into the attitude (propagated by the body
    /// rates between samples).
    pub attitude_gain: f64,
}

impl Default for NavigationSettings {
    fn default() -> Self {
        Self {
            velocity_gain: 0.05,
            current_tau_s: 10.0,
            depth_gain: 0.2,
            fix_gain: 0.3,
            fix_tau_s: 30.0,
            rate_gain: 0.3,
            attitude_gain: 0.2,
        }
    }
}

impl NavigationSettings {
    /// The keys of `[navigation]`, in order.
    pub const KEYS: &'static [Key] = &[
        Key::new(
            "velocity_gain",
            "share of a DVL innovation taken, 1 = the ping as it is",
            "greater than 0, at most 1",
        ),
        Key::new("current_tau_s", "s, time constant of the current estimate", "greater than 0, at most 1e4 s"),
        Key::new("depth_gain", "share of a depth innovation taken", "greater than 0, at most 1"),
        Key::new("fix_gain", "share of a position fix's innovation taken", "greater than 0, at most 1"),
        Key::new("fix_tau_s", "s, time constant a fix's correction is worked in over", "0 (at once) to 1000 s"),
        Key::new("rate_gain", "share of a gyro innovation taken, 1 = the gyro as it is", "greater than 0, at most 1"),
        Key::new("attitude_gain", "share of an AHRS attitude innovation taken", "greater than 0, at most 1"),
    ];

    pub fn validate(&self) -> Result<(), OutOfRange> {
        let share = |name, v: f64| check(Self::KEYS, name, v > 0.0 && v <= 1.0, v);
        share("velocity_gain", self.velocity_gain)?;
        let tau = self.current_tau_s;
        check(Self::KEYS, "current_tau_s", tau > 0.0 && tau <= 1e4, tau)?;
        share("depth_gain", self.depth_gain)?;
        share("fix_gain", self.fix_gain)?;
        check(Self::KEYS, "fix_tau_s", (0.0..=1000.0).contains(&self.fix_tau_s), self.fix_tau_s)?;
        share("rate_gain", self.rate_gain)?;
        share("attitude_gain", self.attitude_gain)
    }
}

/// The state at one period, kept for the corrections of late readings.
#[derive(Clone, Copy, Debug)]
struct Past {
    t: f64,
    nu_r: Vector3<f64>,
    rates: Vector3<f64>,
    attitude: Vector3<f64>,
    /// The position with the fix corrections still to be worked in.
    position: Vector3<f64>,
}

/// The navigation filter.
pub struct Navigator {
    settings: NavigationSettings,
    model: Remus100,
    ts: f64,
    /// Pose: position by dead reckoning and its corrections, attitude from the AHRS.
    eta: Vector6<f64>,
    /// Velocity through the water (body frame, m/s).
    nu_r: Vector3<f64>,
    /// Body rates (rad/s).
    rates: Vector3<f64>,
    /// The part of the fixes' corrections (north, east; m) not yet worked into the position.
    pending_fix: [f64; 2],
    /// The water's velocity (earth frame, m/s); none before the first ping.
    current: Option<Vector3<f64>>,
    /// True once an AHRS sample came.
    ahrs: bool,
    /// The time of each sensor's newest valid reading.
    taken: [f64; sensor::COUNT],
    history: VecDeque<Past>,
    capacity: usize,
    last: Option<(f64, Actuators)>,
    invalid_readings: u64,
}

impl Navigator {
    /// Starts at `start` (the launch point's surveyed pose) at rest, with the nominal model;
    /// `max_latency_s` is the longest delay of a reading it must correct for.
    pub fn new(
        settings: NavigationSettings,
        model: Remus100,
        ts: f64,
        start: &Vector6<f64>,
        max_latency_s: f64,
    ) -> Self {
        let capacity = (max_latency_s / ts).ceil() as usize + 4;
        Self {
            settings,
            model,
            ts,
            eta: *start,
            nu_r: Vector3::zeros(),
            rates: Vector3::zeros(),
            pending_fix: [0.0; 2],
            current: None,
            ahrs: false,
            taken: [0.0; sensor::COUNT],
            history: VecDeque::with_capacity(capacity),
            capacity,
            last: None,
            invalid_readings: 0,
        }
    }

    /// Readings refused as not finite so far.
    pub fn invalid_readings(&self) -> u64 {
        self.invalid_readings
    }

    /// The navigation solution at `t` from the readings that arrived in this period, with
    /// `actuators` standing now: the measurement the observer and the MPC are given. Its
    /// `fresh`, `invalid`, `sensor_age_s` and `invalid_readings` say what it rests on;
    /// header, actuators and flags are the caller's.
    pub fn update(&mut self, t: f64, readings: &Readings, actuators: Actuators) -> Measurement {
        let (readings, invalid) = self.screen(readings);
        if let Some((t0, act)) = self.last {
            self.propagate(t - t0, &act);
        }
        self.last = Some((t, actuators));
        let mut fresh = 0;
        if let Some(a) = readings.ahrs {
            let (gyro, attitude) = (Vector3::from(a.value.rates), Vector3::from(a.value.attitude));
            if self.ahrs {
                let past = self.at(a.t).map_or((self.rates, self.attitude()), |p| (p.rates, p.attitude));
                self.rates += self.settings.rate_gain * (gyro - past.0);
                let attitude = self.attitude() + self.settings.attitude_gain * (attitude - past.1);
                self.eta.fixed_rows_mut::<3>(3).copy_from(&attitude);
            } else {
                // The first sample, taken `t - a.t` ago: brought forward by its rates.
                self.rates = gyro;
                let attitude = attitude + euler_rates(attitude[0], attitude[1]) * gyro * (t - a.t);
                self.eta.fixed_rows_mut::<3>(3).copy_from(&attitude);
            }
            self.ahrs = true;
            fresh |= 1 << sensor::AHRS;
        }
        if let Some(d) = readings.dvl {
            self.correct_velocity(d);
            fresh |= 1 << sensor::DVL;
        }
        if let Some(z) = readings.depth {
            let past = self.at(z.t).map_or(self.eta[2], |p| p.position[2]);
            self.eta[2] += self.settings.depth_gain * (z.value - past);
            fresh |= 1 << sensor::DEPTH;
        }
        if let Some(f) = readings.fix {
            let [n, e] = self.pending_fix;
            let now = self.eta.fixed_rows::<3>(0) + Vector3::new(n, e, 0.0);
            let past = self.at(f.t).map_or(now, |p| p.position);
            for i in 0..2 {
                self.pending_fix[i] += self.settings.fix_gain * (f.value[i] - past[i]);
            }
            fresh |= 1 << sensor::FIX;
        }
        let share = if self.settings.fix_tau_s > 0.0 { (self.ts / self.settings.fix_tau_s).min(1.0) } else { 1.0 };
        for i in 0..2 {
            let step = share * self.pending_fix[i];
            self.eta[i] += step;
            self.pending_fix[i] -= step;
        }
        for (i, taken) in [
            readings.dvl.map(|r| r.t),
            readings.ahrs.map(|r| r.t),
            readings.depth.map(|r| r.t),
            readings.fix.map(|r| r.t),
        ]
        .into_iter()
        .enumerate()
        {
            if let Some(taken) = taken {
                self.taken[i] = taken;
            }
        }
        if self.history.len() == self.capacity {
            self.history.pop_front();
        }
        let [n, e] = self.pending_fix;
        let position = self.eta.fixed_rows::<3>(0) + Vector3::new(n, e, 0.0);
        self.history.push_back(Past { t, nu_r: self.nu_r, rates: self.rates, attitude: self.attitude(), position });
        let ground = self.nu_r + self.body_current();
        let nu = Vector6::new(ground[0], ground[1], ground[2], self.rates[0], self.rates[1], self.rates[2]);
        let nu_r = Vector6::new(self.nu_r[0], self.nu_r[1], self.nu_r[2], self.rates[0], self.rates[1], self.rates[2]);
        Measurement {
            eta: self.eta.into(),
            nu: nu.into(),
            nu_r: nu_r.into(),
            sensor_age_s: self.taken.map(|taken| (t - taken).max(0.0)),
            fresh,
            invalid,
            invalid_readings: self.invalid_readings,
            ..Measurement::default()
        }
    }

    /// The readings with every one that is not finite removed, and the set of those removed.
    fn screen(&mut self, r: &Readings) -> (Readings, u32) {
        fn keep<T>(
            r: Option<Timed<T>>,
            finite: impl Fn(&T) -> bool,
            bit: usize,
            invalid: &mut u32,
        ) -> Option<Timed<T>> {
            let r = r?;
            if r.t.is_finite() && finite(&r.value) {
                Some(r)
            } else {
                *invalid |= 1 << bit;
                None
            }
        }
        let all = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let mut invalid = 0;
        let kept = Readings {
            dvl: keep(r.dvl, |d| all(&d.ground) && all(&d.water), sensor::DVL, &mut invalid),
            ahrs: keep(r.ahrs, |a| all(&a.attitude) && all(&a.rates), sensor::AHRS, &mut invalid),
            depth: keep(r.depth, |z| z.is_finite(), sensor::DEPTH, &mut invalid),
            fix: keep(r.fix, |f| all(f), sensor::FIX, &mut invalid),
        };
        self.invalid_readings += u64::from(invalid.count_ones());
        (kept, invalid)
    }

    fn attitude(&self) -> Vector3<f64> {
        self.eta.fixed_rows::<3>(3).into()
    }

    /// The current in the body frame at the present attitude.
    fn body_current(&self) -> Vector3<f64> {
        let r = rotation(self.eta[3], self.eta[4], self.eta[5]);
        r.transpose() * self.current.unwrap_or_default()
    }

    /// Advances the velocity through the water and the body rates by the nominal model in still
    /// water (its own velocity is the water-relative one), and the position by that velocity
    /// and the current.
    fn propagate(&mut self, dt: f64, act: &Actuators) {
        if dt <= 0.0 {
            return;
        }
        let nu = Vector6::new(self.nu_r[0], self.nu_r[1], self.nu_r[2], self.rates[0], self.rates[1], self.rates[2]);
        let x = State { eta: self.eta, nu };
        let nu_dot = self.model.nu_dot(&x, act, &Vector3::zeros());
        let r = rotation(self.eta[3], self.eta[4], self.eta[5]);
        let ground = r * self.nu_r + self.current.unwrap_or_default();
        self.nu_r += nu_dot.fixed_rows::<3>(0) * dt;
        self.rates += nu_dot.fixed_rows::<3>(3) * dt;
        let position = self.eta.fixed_rows::<3>(0) + ground * dt;
        let attitude = self.attitude() + euler_rates(self.eta[3], self.eta[4]) * self.rates * dt;
        self.eta.fixed_rows_mut::<3>(0).copy_from(&position);
        self.eta.fixed_rows_mut::<3>(3).copy_from(&attitude);
    }

    /// A DVL ping: the water track corrects the velocity through the water as it was at the
    /// ping, bottom less water track the current (the first ping sets both).
    fn correct_velocity(&mut self, d: Timed<eddy_simulator::suite::DvlReading>) {
        let (water, ground) = (Vector3::from(d.value.water), Vector3::from(d.value.ground));
        let attitude = self.attitude();
        let measured_current = rotation(attitude[0], attitude[1], attitude[2]) * (ground - water);
        match self.current {
            None => {
                self.nu_r = water;
                self.current = Some(measured_current);
            }
            Some(current) => {
                let past = self.at(d.t).map_or(self.nu_r, |p| p.nu_r);
                self.nu_r += self.settings.velocity_gain * (water - past);
                let interval = (d.t - self.taken[sensor::DVL]).clamp(self.ts, 10.0);
                let share = 1.0 - (-interval / self.settings.current_tau_s).exp();
                self.current = Some(current + share * (measured_current - current));
            }
        }
    }

    /// The kept state nearest to time `t`, if `t` is within the history.
    fn at(&self, t: f64) -> Option<&Past> {
        let half = 0.5 * self.ts;
        self.history.iter().rev().find(|p| (p.t - t).abs() <= half)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use eddy_model::Remus100Params;
    use eddy_shared_types::Sample;
    use eddy_simulator::suite::{AhrsReading, DvlReading};

    fn navigator() -> Navigator {
        let model = Remus100::new(Remus100Params::default());
        Navigator::new(NavigationSettings::default(), model, 0.05, &Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0), 2.0)
    }

    fn all_readings(t: f64, u: f64) -> Readings {
        Readings {
            dvl: Some(Timed { t, value: DvlReading { ground: [u, 0.0, 0.0], water: [u, 0.0, 0.0] } }),
            ahrs: Some(Timed { t, value: AhrsReading { attitude: [0.0; 3], rates: [0.0; 3] } }),
            depth: Some(Timed { t, value: 10.0 }),
            fix: None,
        }
    }

    #[test]
    fn a_reading_that_is_not_finite_is_refused_counted_and_held_out() {
        let mut nav = navigator();
        let act = Actuators { thrust: 10.0, delta_s: 0.0, delta_r: 0.0 };
        let good = nav.update(0.0, &all_readings(0.0, 1.0), act);
        assert_eq!(good.fresh, 0b0111);
        for (k, bad) in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY].into_iter().enumerate() {
            let t = 0.05 * (k + 1) as f64;
            let mut r = all_readings(t, 1.0);
            if let Some(d) = r.dvl.as_mut() {
                d.value.ground[1] = bad;
            }
            if let Some(a) = r.ahrs.as_mut() {
                a.value.rates[2] = bad;
            }
            r.depth = Some(Timed { t, value: bad });
            let m = nav.update(t, &r, act);
            assert_eq!(m.invalid, 1 << sensor::DVL | 1 << sensor::AHRS | 1 << sensor::DEPTH);
            assert_eq!(m.fresh, 0);
            assert_eq!(m.invalid_readings, 3 * (k as u64 + 1));
            assert!(m.eta.iter().chain(&m.nu).chain(&m.nu_r).all(|v| v.is_finite()), "{m:?}");
            assert!((m.sensor_age_s[sensor::DVL] - t).abs() < 1e-12, "the age runs on from the last good ping");
            assert_eq!(m.validate(), Ok(()));
        }
        assert_eq!(nav.invalid_readings(), 9);
    }

    #[test]
    fn between_pings_the_velocity_follows_the_model_not_a_staircase() {
        // Thrust well above the drag at 1 m/s: the vehicle speeds up, and the navigator's
        // surge must rise between pings as the nominal model says, not stay at the last ping.
        let mut nav = navigator();
        let act = Actuators { thrust: 40.0, delta_s: 0.0, delta_r: 0.0 };
        let first = nav.update(0.0, &all_readings(0.0, 1.0), act);
        let ahrs_only = |t: f64| Readings { dvl: None, depth: None, ..all_readings(t, 0.0) };
        let later = nav.update(0.05, &ahrs_only(0.05), act);
        let model = Remus100::new(Remus100Params::default());
        let x =
            State { eta: Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0), nu: Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0) };
        let want = 1.0 + 0.05 * model.nu_dot(&x, &act, &Vector3::zeros())[0];
        assert!(later.nu[0] > first.nu[0] && (later.nu[0] - want).abs() < 1e-12, "{} vs {want}", later.nu[0]);
        assert!((later.eta[0] - 0.05).abs() < 1e-12, "dead reckoning: {}", later.eta[0]);
        assert_eq!(later.fresh, 1 << sensor::AHRS);
    }

    #[test]
    fn a_late_ping_corrects_the_state_it_measured_and_the_current_is_bottom_less_water() {
        let mut nav = navigator();
        let act = Actuators { thrust: 0.0, delta_s: 0.0, delta_r: 0.0 };
        // At rest in 0.5 m/s of water flowing north: the ground track reads the water's drift.
        let mut r = all_readings(0.0, 0.0);
        r.dvl = Some(Timed { t: 0.0, value: DvlReading { ground: [0.5, 0.0, 0.0], water: [0.0; 3] } });
        let m = nav.update(0.0, &r, act);
        assert!((m.nu[0] - 0.5).abs() < 1e-12 && m.nu_r[0].abs() < 1e-12, "{:?}", m.nu);
        for k in 1..=40 {
            let t = 0.05 * k as f64;
            nav.update(t, &Readings { dvl: None, depth: None, ..all_readings(t, 0.0) }, act);
        }
        assert!((nav.eta[0] - 1.0).abs() < 1e-3, "drifted {} m in 2 s at 0.5 m/s", nav.eta[0]);
        // A depth sample taken 0.5 s ago, 0.4 m below the depth kept for then, moves the
        // depth by its gain times 0.4 m, whatever the vehicle did since.
        let mut without = navigator();
        without.update(0.0, &r, act);
        for k in 1..=40 {
            let t = 0.05 * k as f64;
            without.update(t, &Readings { dvl: None, depth: None, ..all_readings(t, 0.0) }, act);
        }
        let then = nav.at(1.55).unwrap().position[2];
        let quiet = Readings { dvl: None, depth: None, ..all_readings(2.05, 0.0) };
        let r = Readings { depth: Some(Timed { t: 1.55, value: then + 0.4 }), ..quiet };
        let m = nav.update(2.05, &r, act);
        let plain = without.update(2.05, &quiet, act);
        assert!((m.eta[2] - plain.eta[2] - 0.2 * 0.4).abs() < 1e-12, "{} against {}", m.eta[2], plain.eta[2]);
        assert!((m.sensor_age_s[sensor::DEPTH] - 0.5).abs() < 1e-12);
    }
}
