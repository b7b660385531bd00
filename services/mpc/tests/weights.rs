//! Eqs. (13)–(14) against hand-computed values (Table 2: q0 50, q_min 10, r0 600, ρ 400,
//! λ = γ = 0.8).

use eddy_mpc::{body_disturbance, q_v, r_weight, AdaptiveWeights};
use nalgebra::Vector6;

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9 * b.abs().max(1.0)
}

#[test]
fn weights_follow_eqs_13_and_14() {
    let w = AdaptiveWeights::default();
    // (|d|, Q_v = 10 + 40 e^(−0.8|d|), R = 600 + 400 (1 − e^(−0.8|d|))), e^−0.8 = 0.449329, e^−2 = 0.135335.
    for (d, q, r) in
        [(0.0, 50.0, 600.0), (1.0, 27.973_158_565, 820.268_414_353), (2.5, 15.413_411_329, 945.865_886_705)]
    {
        for sign in [1.0, -1.0] {
            let dv = Vector6::repeat(sign * d);
            assert!(q_v(&w, &dv).iter().all(|&x| close(x, q)), "Q_v at |d| = {d}: {:?}", q_v(&w, &dv));
            assert!(r_weight(&w, &dv).iter().all(|&x| close(x, r)), "R at |d| = {d}: {:?}", r_weight(&w, &dv));
        }
    }
}

#[test]
fn each_weight_follows_its_own_dof() {
    let w = AdaptiveWeights::default();
    // Only DOF 1 (surge) disturbed: Q_v,11 and R_thrust move, nothing else does.
    let surge = Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let (q, r) = (q_v(&w, &surge), r_weight(&w, &surge));
    assert!(close(q[0], 27.973_158_565) && q[1..].iter().all(|&x| x == 50.0), "{q:?}");
    assert!(close(r[0], 820.268_414_353) && r[1] == 600.0 && r[2] == 600.0, "{r:?}");
    // δ_s follows pitch (DOF 5), δ_r follows yaw (DOF 6).
    let pitch = Vector6::new(0.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    let yaw = Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 2.5);
    assert_eq!(r_weight(&w, &pitch)[0], 600.0);
    assert!(close(r_weight(&w, &pitch)[1], 820.268_414_353));
    assert!(close(r_weight(&w, &yaw)[2], 945.865_886_705));
}

#[test]
fn disturbance_is_rotated_into_the_body_frame() {
    let w = AdaptiveWeights::default();
    // Heading east: an eastward earth-frame disturbance is a surge disturbance.
    let eta = Vector6::new(0.0, 0.0, 50.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let d_earth = Vector6::new(0.0, 1.0, 0.0, 0.0, 0.0, 0.3);
    let d_body = body_disturbance(&eta, &d_earth);
    assert!((d_body - Vector6::new(1.0, 0.0, 0.0, 0.0, 0.0, 0.3)).norm() < 1e-12, "{d_body:?}");
    assert!(close(q_v(&w, &d_body)[0], 27.973_158_565));
    assert!(close(q_v(&w, &d_body)[1], 50.0));
}
