//! The error-feedback functions of the observers.

/// sig^α(e) = |e|^α sgn(e), the fractional power of Eq. (9).
pub fn sig(e: f64, alpha: f64) -> f64 {
    e.abs().powf(alpha).copysign(e)
}

/// Han's fal(e, α, δ): sig^α(e) outside the linear zone |e| ≤ δ and the line e / δ^(1−α)
/// inside it, continuous at |e| = δ. The linear zone caps the slope near zero at δ^(α−1)
/// (pure sig^α has an infinite one and chatters in discrete time). δ = 0 is pure sig^α.
pub fn fal(e: f64, alpha: f64, delta: f64) -> f64 {
    if e.abs() < delta {
        e / delta.powf(1.0 - alpha)
    } else {
        sig(e, alpha)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sig_is_odd_and_has_the_exponent() {
        for alpha in [0.125, 0.5, 0.9] {
            assert_eq!(sig(0.0, alpha), 0.0);
            for e in [1e-6, 0.3, 2.0, 50.0] {
                assert_eq!(sig(-e, alpha), -sig(e, alpha));
                assert!(sig(e, alpha) > 0.0);
                assert!((sig(e, alpha).ln() - alpha * e.ln()).abs() < 1e-12);
            }
        }
        assert_eq!(sig(-3.0, 1.0), -3.0);
    }

    #[test]
    fn fal_is_linear_inside_and_continuous_at_delta() {
        let (alpha, delta) = (0.25, 0.04_f64);
        let slope = delta.powf(alpha - 1.0);
        for e in [-delta, -0.01, 0.0, 0.003, delta] {
            assert!((fal(e, alpha, delta) - slope * e).abs() < 1e-15);
        }
        for side in [1.0, -1.0] {
            let at = fal(side * delta, alpha, delta);
            let beyond = fal(side * delta * (1.0 + 1e-12), alpha, delta);
            assert!((at - beyond).abs() < 1e-12, "jump at {side}·δ: {at} vs {beyond}");
            assert!((at - side * delta.powf(alpha)).abs() < 1e-15);
        }
        assert_eq!(fal(0.5, alpha, delta), sig(0.5, alpha));
        assert_eq!(fal(-0.5, alpha, 0.0), sig(-0.5, alpha));
    }
}
