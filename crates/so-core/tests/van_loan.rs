//! Van Loan discretization against the closed forms of docs/theory.md §6.4, to 1e-12 relative.

use nalgebra::DMatrix;
use so_core::{Model, NoiseBlock, van_loan};

fn assert_close(got: &DMatrix<f64>, expected: &DMatrix<f64>, what: &str) {
    assert_eq!(got.shape(), expected.shape(), "{what}");
    for (g, e) in got.iter().zip(expected.iter()) {
        let scale = e.abs().max(1e-300);
        assert!(
            (g - e).abs() <= 1e-12 * scale || (g - e).abs() < 1e-300,
            "{what}: {g:e} vs {e:e}\n{got}\n{expected}"
        );
    }
}

#[test]
fn gauss_markov_closed_form() {
    for (beta, sigma2, dt) in [
        (0.01, 2e-3, 0.01),
        (0.5, 2.0, 1.0),
        (0.1, 1.0, 2.0),
        (3.0, 0.7, 0.25),
    ] {
        let (phi, q) = van_loan(
            &DMatrix::from_element(1, 1, -beta),
            &DMatrix::from_element(1, 1, 2.0 * beta * sigma2),
            dt,
        )
        .unwrap();
        let e = (-beta * dt).exp();
        assert_close(&phi, &DMatrix::from_element(1, 1, e), "GM phi");
        assert_close(
            &q,
            &DMatrix::from_element(1, 1, -sigma2 * (-2.0 * beta * dt).exp_m1()),
            "GM Q",
        );
    }
}

#[test]
fn random_walk_and_integrated_random_walk() {
    let (phi, q) = van_loan(
        &DMatrix::zeros(1, 1),
        &DMatrix::from_element(1, 1, 0.3),
        2.0,
    )
    .unwrap();
    assert_close(&phi, &DMatrix::identity(1, 1), "RW phi");
    assert_close(&q, &DMatrix::from_element(1, 1, 0.6), "RW Q");
    for (qc, dt) in [(0.7, 1.0), (0.7, 2.0), (1e-3, 0.01)] {
        let f = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let noise = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, qc]);
        let (phi, q) = van_loan(&f, &noise, dt).unwrap();
        assert_close(
            &phi,
            &DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]),
            "IRW phi",
        );
        let d2 = dt * dt;
        let expected = DMatrix::from_row_slice(
            2,
            2,
            &[qc * d2 * dt / 3.0, qc * d2 / 2.0, qc * d2 / 2.0, qc * dt],
        );
        assert_close(&q, &expected, "IRW Q");
    }
}

#[test]
fn random_ramp_and_sinusoid_blocks() {
    let model: Model = "RR(1e-4)+SIN(2,0.05)".parse().unwrap();
    let dt = 0.5;
    let blocks: Vec<_> = model
        .components()
        .iter()
        .map(|c| match c.noise_block("x", dt).unwrap() {
            NoiseBlock::States(b) => b,
            NoiseBlock::Measurement { .. } => panic!("expected states"),
        })
        .collect();
    assert_close(
        &blocks[0].phi,
        &DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0]),
        "ramp phi",
    );
    assert!(blocks[0].q.iter().all(|&v| v == 0.0));
    assert_close(
        &blocks[0].p0,
        &DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1e-4 / (dt * dt)]),
        "ramp P0",
    );
    let w = std::f64::consts::TAU * 0.05;
    let (c, s) = ((w * dt).cos(), (w * dt).sin());
    assert_close(
        &blocks[1].phi,
        &DMatrix::from_row_slice(2, 2, &[c, s / w, -w * s, c]),
        "sinusoid phi",
    );
    assert!(blocks[1].q.amax() < 1e-300);
}

#[test]
fn cli_example_gm_plus_rw() {
    // so discretize --model "GM(0.01,2e-3)+RW(1e-6)" --dt 0.01
    let model: Model = "GM(0.01,2e-3)+RW(1e-6)".parse().unwrap();
    let ss = model.state_space(0.01).unwrap();
    assert_eq!(ss.state_names, vec!["GM[0]", "RW[1]"]);
    let e = (-0.01f64 * 0.01).exp();
    assert_close(
        &ss.phi,
        &DMatrix::from_row_slice(2, 2, &[e, 0.0, 0.0, 1.0]),
        "phi",
    );
    let q_gm = -2e-3 * (-2.0f64 * 0.01 * 0.01).exp_m1();
    assert_close(
        &ss.q,
        &DMatrix::from_row_slice(2, 2, &[q_gm, 0.0, 0.0, 1e-6]),
        "q",
    );
    assert!(ss.f.is_some());
    assert_eq!(ss.measurement_variance, 0.0);
}

#[test]
fn arma_blocks_have_the_stationary_covariance() {
    // The Harvey-form block's output variance h P0 h' equals γ(0).
    for spec in [
        "AR1(0.9,2)",
        "MA1(0.4,2)",
        "ARMA11(0.7,0.3,2)",
        "AR(1.5,-0.56,1)",
        "ARMA(2,1,0.5,0.2,-0.4,1.5)",
    ] {
        let model: Model = spec.parse().unwrap();
        let ss = model.state_space(1.0).unwrap();
        let variance = (&ss.h * &ss.p0 * ss.h.transpose())[(0, 0)];
        let gamma0 = model.autocovariances(0, 1.0).unwrap()[0];
        assert!(
            (variance - gamma0).abs() < 1e-12 * gamma0,
            "{spec}: {variance} vs {gamma0}"
        );
        // P0 is a fixed point of the Riccati-free propagation P = Φ P Φ' + Q.
        let propagated = &ss.phi * &ss.p0 * ss.phi.transpose() + &ss.q;
        assert!((propagated - &ss.p0).amax() < 1e-12 * ss.p0.amax());
    }
}

#[test]
fn white_and_quantization_noise_are_measurement_noise() {
    let model: Model = "WN(2)+QN(0.5)+RW(1)".parse().unwrap();
    let ss = model.state_space(1.0).unwrap();
    assert_eq!(ss.measurement_variance, 3.0);
    assert_eq!(ss.state_names.len(), 1);
}

#[test]
fn bad_matrices_are_rejected() {
    assert!(van_loan(&DMatrix::zeros(2, 3), &DMatrix::zeros(2, 2), 1.0).is_err());
    assert!(van_loan(&DMatrix::zeros(2, 2), &DMatrix::zeros(3, 3), 1.0).is_err());
    assert!(
        van_loan(
            &DMatrix::zeros(2, 2),
            &DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 0.0, 1.0]),
            1.0
        )
        .is_err()
    );
    assert!(
        van_loan(
            &DMatrix::from_element(1, 1, f64::NAN),
            &DMatrix::zeros(1, 1),
            1.0
        )
        .is_err()
    );
    assert!(van_loan(&DMatrix::zeros(1, 1), &DMatrix::zeros(1, 1), -1.0).is_err());
}

#[test]
fn semigroup_identities_on_a_weakly_coupled_system() {
    // The Schuler loop of docs/theory.md §8.5 (couplings g and 1/R spanning 1e7): discretizing over
    // 2Δt must equal two steps of Δt, Φ(2Δt) = Φ², Q(2Δt) = Φ Q Φ' + Q, to near round-off.
    let (g, r) = (9.80665, 6_371_000.0);
    let mut f = DMatrix::zeros(5, 5);
    f[(0, 1)] = 1.0;
    f[(1, 2)] = -g;
    f[(1, 3)] = 1.0;
    f[(2, 1)] = 1.0 / r;
    f[(2, 4)] = 1.0;
    f[(3, 3)] = -1.0 / 3600.0;
    f[(4, 4)] = -1.0 / 3600.0;
    let noise = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
        0.0,
        (8.3333e-4f64).powi(2),
        (2.9089e-5f64).powi(2),
        2.0 * (9.80665e-3f64).powi(2) / 3600.0,
        2.0 * (4.8481e-6f64).powi(2) / 3600.0,
    ]));
    let (phi1, q1) = van_loan(&f, &noise, 1.0).unwrap();
    let (phi2, q2) = van_loan(&f, &noise, 2.0).unwrap();
    let two_steps = &phi1 * &phi1;
    for (a, b) in phi2.iter().zip(two_steps.iter()) {
        assert!((a - b).abs() <= 1e-13 * b.abs().max(1e-9), "{a:e} vs {b:e}");
    }
    let propagated = &phi1 * &q1 * phi1.transpose() + &q1;
    for i in 0..5 {
        let (a, b) = (q2[(i, i)], propagated[(i, i)]);
        assert!((a / b - 1.0).abs() < 1e-10, "Q[{i}{i}] {a:e} vs {b:e}");
    }
}

#[test]
fn a_gauss_markov_far_below_one_sample_discretizes_to_white_noise() {
    // β·Δt = 3507 (a fitted GM in its white-noise limit): e^(βΔt) overflows in Van Loan's
    // block exponential; the exact scalar forms give Φ = 0, Q_d = σ².
    let model: Model = "GM(35073.99,1.0316)".parse().unwrap();
    let ss = model.state_space(0.1).unwrap();
    assert_eq!(ss.phi[(0, 0)], 0.0);
    assert_eq!(ss.q[(0, 0)], 1.0316);
    assert_eq!(ss.p0[(0, 0)], 1.0316);
}
