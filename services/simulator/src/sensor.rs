//! The simulator's measurement: pose η and body velocity ν, each with optional seeded Gaussian
//! noise (off by default).

use nalgebra::Vector6;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use eddy_model::dynamics::State;

/// Standard deviations of the measurement noise per component (SI units, rad for angles).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorNoise {
    pub sigma_eta: [f64; 6],
    pub sigma_nu: [f64; 6],
    pub seed: u64,
}

/// A seeded noisy sensor: the same seed gives the same noise sequence on every machine.
pub struct Sensor {
    noise: SensorNoise,
    rng: ChaCha8Rng,
}

impl Sensor {
    pub fn new(noise: SensorNoise) -> Self {
        let rng = ChaCha8Rng::seed_from_u64(noise.seed);
        Self { noise, rng }
    }

    /// Measures the state: (η_meas, ν_meas).
    pub fn measure(&mut self, x: &State) -> (Vector6<f64>, Vector6<f64>) {
        let eta = add_noise(&mut self.rng, &x.eta, &self.noise.sigma_eta);
        let nu = add_noise(&mut self.rng, &x.nu, &self.noise.sigma_nu);
        (eta, nu)
    }
}

fn add_noise(rng: &mut ChaCha8Rng, clean: &Vector6<f64>, sigma: &[f64; 6]) -> Vector6<f64> {
    let mut out = *clean;
    for (value, &s) in out.iter_mut().zip(sigma) {
        if s > 0.0 {
            *value += Normal::new(0.0, s).expect("finite positive sigma").sample(rng);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_off_by_default_and_seeded_when_on() {
        let x = State { eta: Vector6::repeat(1.0), nu: Vector6::repeat(2.0) };
        let mut clean = Sensor::new(SensorNoise::default());
        assert_eq!(clean.measure(&x), (x.eta, x.nu));
        let noisy = SensorNoise { sigma_eta: [0.05; 6], seed: 7, ..Default::default() };
        let (a, b) = (Sensor::new(noisy.clone()).measure(&x), Sensor::new(noisy).measure(&x));
        assert_eq!(a, b);
        assert_ne!(a.0, x.eta);
        assert_eq!(a.1, x.nu);
    }

    #[test]
    fn noise_has_the_requested_spread() {
        let x = State::default();
        let mut s = Sensor::new(SensorNoise { sigma_eta: [0.05; 6], seed: 1, ..Default::default() });
        let n = 20_000;
        let var: f64 = (0..n).map(|_| s.measure(&x).0[0].powi(2)).sum::<f64>() / n as f64;
        assert!((var.sqrt() - 0.05).abs() < 0.002, "sigma {}", var.sqrt());
    }
}
