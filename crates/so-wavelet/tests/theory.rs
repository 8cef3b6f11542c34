//! Theoretical WV/AV (docs/theory.md §1.2, §2, §9) against the spec's test vectors, the reference
//! closed forms of simts/avar (tests/data/rref/theoretical_wv_av.json) and the generic γ(k) route;
//! analytic Jacobians against central differences (proptest).

mod wv_support;

use proptest::prelude::*;
use so_core::{Model, Process, ProcessKind};
use so_testdata::{numbers as f64s, read_json, reference};
use so_wavelet::theory::*;
use wv_support::*;

fn process(kind: ProcessKind, params: &[f64]) -> Process {
    Process::from_params(kind, params).unwrap()
}

/// docs/theory.md §9 values are printed with 7–8 significant digits: compare at 5e-7 relative.
#[test]
fn theory_section9_vectors() {
    // (process, Δt, [(m, AV(m))]).
    type Case = (Process, f64, Vec<(usize, f64)>);
    let cases: Vec<Case> = vec![
        (
            process(ProcessKind::Ar1, &[0.9, 2.0]),
            1.0,
            vec![
                (1, 1.0526316),
                (2, 1.45),
                (4, 2.2723362),
                (16, 4.0139149),
                (64, 2.4322171),
            ],
        ),
        (
            process(ProcessKind::Ma1, &[0.4, 2.0]),
            1.0,
            vec![(1, 1.52), (2, 1.36), (8, 0.4525)],
        ),
        (
            process(ProcessKind::Arma11, &[0.7, 0.3, 2.0]),
            1.0,
            vec![(1, 1.1764706), (2, 1.905), (8, 2.4102636), (32, 1.0191506)],
        ),
        (
            process(ProcessKind::Sin, &[1.5, 0.013]),
            1.0,
            vec![(1, 3.750831e-3), (5, 9.129784e-2), (20, 0.9528245)],
        ),
        (
            process(ProcessKind::Rw, &[1.0]),
            1.0,
            vec![(1, 0.5), (4, 1.375), (16, 5.34375)],
        ),
        (
            process(ProcessKind::Qn, &[1.0 / 12.0]),
            1.0,
            vec![(1, 0.25), (3, 0.25 / 9.0), (10, 0.0025)],
        ),
        // GM β = 0.5, σ² = 2 sampled at Δt = 0.01, τ = 3 s ⇒ m = 300.
        (
            process(ProcessKind::Gm, &[0.5, 2.0]),
            0.01,
            vec![(300, 0.7491061)],
        ),
    ];
    for (p, dt, points) in cases {
        for (m, expected) in points {
            let av = av_theoretical(&p, m, dt).unwrap();
            assert!(
                rel_err(av, expected) < 5e-7,
                "{p:?} AV({m}) = {av}, expected {expected}"
            );
        }
    }
}

fn reference_process(name: &str, params: &serde_json::Value) -> Process {
    let g = |k: &str| params[k].as_f64().unwrap();
    match name {
        "WN" => process(ProcessKind::Wn, &[g("sigma2")]),
        "QN" => process(ProcessKind::Qn, &[g("q2")]),
        "RW" => process(ProcessKind::Rw, &[g("gamma2")]),
        "DR" => process(ProcessKind::Dr, &[g("omega")]),
        "AR1" => process(ProcessKind::Ar1, &[g("phi"), g("sigma2")]),
        "MA1" => process(ProcessKind::Ma1, &[g("theta"), g("sigma2")]),
        "ARMA11" => process(ProcessKind::Arma11, &[g("phi"), g("theta"), g("sigma2")]),
        "ARMA" => {
            let list = |k: &str| match &params[k] {
                serde_json::Value::Array(_) => f64s(&params[k]),
                v => vec![v.as_f64().unwrap()],
            };
            let (ar, ma) = (list("ar"), list("ma"));
            let mut all = ar.clone();
            all.extend(&ma);
            all.push(g("sigma2"));
            process(
                ProcessKind::Arma {
                    p: ar.len(),
                    q: ma.len(),
                },
                &all,
            )
        }
        other => panic!("unknown reference process {other}"),
    }
}

/// The reference tau is the filter width 2^j, so its entry i is our level j = i + 1.
/// simts/avar print 15 significant digits; their AR1 closed form loses digits for φ → 1
/// (cancellation in m − 3φ − mφ² + …), so compare at 1e-9 relative (measured figure printed).
#[test]
fn matches_reference_closed_forms() {
    let path = reference("rref/theoretical_wv_av.json");
    let d = read_json(&path);
    let (mut worst, mut worst_unit_root): (f64, f64) = (0.0, 0.0);
    for entry in d["wv"]
        .as_array()
        .unwrap()
        .iter()
        .chain(d["wv_generic_arma"].as_array().unwrap())
    {
        let p = reference_process(entry["name"].as_str().unwrap(), &entry["params"]);
        let reference = f64s(&entry["wv"]);
        let ours = wv_theoretical(&p, reference.len(), 1.0).unwrap();
        // simts evaluates the AR1 form in plain f64, whose numerator cancels like (1 − φ)³:
        // for φ ≥ 0.99 the reference itself is only good to ≈ ε/(1 − φ)³·m ≲ 1e-6; there we
        // check the reference loosely and our value against the generic γ(k) route instead.
        let near_unit_root = matches!(&p, Process::Ar1(a) if a.phi() >= 0.99);
        let tol = if near_unit_root { 1e-5 } else { 1e-9 };
        for (j, (a, b)) in ours.iter().zip(&reference).enumerate() {
            let e = rel_err(*a, *b);
            if near_unit_root {
                worst_unit_root = worst_unit_root.max(e);
            } else {
                worst = worst.max(e);
            }
            assert!(e < tol, "{p:?} level {}: {a} vs {b} ({e:e})", j + 1);
        }
        if near_unit_root {
            let generic = wv_generic(&p, reference.len(), 1.0).unwrap();
            for (a, b) in ours.iter().zip(&generic) {
                assert!(rel_err(*a, *b) < 1e-9, "{p:?}: closed {a} vs generic {b}");
            }
        }
    }
    for entry in d["av"].as_array().unwrap() {
        let p = reference_process(entry["name"].as_str().unwrap(), &entry["params"]);
        let ms: Vec<usize> = f64s(&d["cluster_m"]).iter().map(|m| *m as usize).collect();
        for (m, b) in ms.iter().zip(f64s(&entry["av"])) {
            let a = av_theoretical(&p, *m, 1.0).unwrap();
            worst = worst.max(rel_err(a, b));
            assert!(rel_err(a, b) < 1e-9, "{p:?} AV({m}): {a} vs {b}");
        }
    }
    let c = &d["composite"];
    let model: Model = c["model"].as_str().unwrap().parse().unwrap();
    let reference = f64s(&c["wv"]);
    let ours = model_wv(&model, reference.len(), 1.0).unwrap();
    let mut worst_composite: f64 = 0.0;
    for (a, b) in ours.iter().zip(&reference) {
        worst_composite = worst_composite.max(rel_err(*a, *b));
    }
    eprintln!(
        "theoretical WV/AV vs reference: max rel err {worst:.2e}; AR1 with phi >= 0.99 {worst_unit_root:.2e}; composite (has AR1(0.999)) {worst_composite:.2e}"
    );
    assert!(worst_composite < 1e-9, "composite: {worst_composite:e}");
}

/// Closed forms vs the generic §1.2 route at 1e-10 (γ up to lag 2^J).
/// QN uses a dyadic q2: the generic sum cancels terms of size 2m·q2 down to 3q2, so any
/// rounding of q2·k would show as O(m·ε) ≈ 4e-9 at m = 2^24 — a property of the generic
/// formula, not of the closed form.
fn closed_vs_generic(levels: usize) {
    let cases = [
        process(ProcessKind::Wn, &[1.7]),
        process(ProcessKind::Qn, &[0.25]),
        process(ProcessKind::Ar1, &[0.9, 2.0]),
        process(ProcessKind::Ar1, &[-0.6, 0.5]),
        process(ProcessKind::Ma1, &[0.4, 2.0]),
        process(ProcessKind::Ma1, &[-0.7, 1.3]),
        process(ProcessKind::Arma11, &[0.7, 0.3, 2.0]),
        process(ProcessKind::Arma11, &[-0.5, 0.6, 0.8]),
    ];
    for p in cases {
        let closed = wv_theoretical(&p, levels, 1.0).unwrap();
        let generic = wv_generic(&p, levels, 1.0).unwrap();
        for (j, (a, b)) in closed.iter().zip(&generic).enumerate() {
            assert!(
                rel_err(*a, *b) < 1e-10,
                "{p:?} level {}: closed {a} generic {b}",
                j + 1
            );
        }
    }
    // GM and SIN through their sampled autocovariances, and BI's GM sum (Δt = 0.01).
    for p in [
        process(ProcessKind::Gm, &[0.5, 2.0]),
        process(ProcessKind::Sin, &[1.5, 1.3]),
        process(ProcessKind::Bi, &[0.1, 0.05, 50.0]),
    ] {
        let closed = wv_theoretical(&p, 16, 0.01).unwrap();
        let generic = wv_generic(&p, 16, 0.01).unwrap();
        for (j, (a, b)) in closed.iter().zip(&generic).enumerate() {
            let tol = 1e-10 * closed.iter().cloned().fold(0.0, f64::max);
            assert!(
                (a - b).abs() < tol.max(1e-10 * b.abs()),
                "{p:?} level {}: closed {a} generic {b}",
                j + 1
            );
        }
    }
}

/// j = 1..20 in the default run (γ up to lag 2^20, ≈ 1 s in debug).
#[test]
fn closed_forms_equal_generic_route() {
    closed_vs_generic(20);
}

/// The full range j = 1..25 (γ up to lag 2^25 = 256 MB per process, ≈ 10 s debug).
#[test]
#[ignore = "heavy: autocovariances up to lag 2^25; run with --ignored"]
fn closed_forms_equal_generic_route_to_level_25() {
    closed_vs_generic(25);
}

#[test]
fn nonstationary_and_degenerate_components() {
    let rc = process(ProcessKind::Rc, &[3.0]);
    assert_eq!(wv_theoretical(&rc, 5, 1.0).unwrap(), vec![0.0; 5]);
    // RR: ν² = σ²m²/4 (ensemble); DR: ω²m²/4 = ω²L²/16 (docs/theory.md §2.4, §2.6).
    let rr = wv_theoretical(&process(ProcessKind::Rr, &[2.0]), 3, 1.0).unwrap();
    assert_eq!(rr, vec![0.5, 2.0, 8.0]);
    assert!(matches!(
        wv_generic(&process(ProcessKind::Rw, &[1.0]), 3, 1.0),
        Err(so_wavelet::WaveletError::Core(_))
    ));
    assert!(av_theoretical(&process(ProcessKind::Wn, &[1.0]), 0, 1.0).is_err());
    assert!(wv_theoretical(&process(ProcessKind::Wn, &[1.0]), 0, 1.0).is_err());
}

/// Richardson-extrapolated central difference of ν²_j in parameter p, relative step 1e-5
/// (truncation O(h⁴), rounding ≈ ε/h ≈ 1e-11 relative): the analytic entry must agree to 1e-6 relative
/// of the entry's natural scale max(|∂ν²/∂θ|, ν²_j/|θ|).
fn check_jacobian(p: &Process, levels: usize, dt: f64) {
    let analytic = wv_jacobian(p, levels, dt).unwrap();
    let params = p.params();
    let base = wv_theoretical(p, levels, dt).unwrap();
    for (k, column) in analytic.iter().enumerate() {
        let mut h = 1e-5 * params[k].abs().max(1e-6);
        if matches!(p, Process::Sinusoid(_)) && k == 1 {
            // ν² oscillates in f₀ with period ~1/(m·Δt): keep the phase step m·π·h·Δt ≤ 1e-4.
            h = h.min(1e-4 / (std::f64::consts::PI * (1u64 << (levels - 1)) as f64 * dt));
        }
        let eval = |d: f64| {
            let mut q = params.clone();
            q[k] += d;
            wv_theoretical(&Process::from_params(p.kind(), &q).unwrap(), levels, dt).unwrap()
        };
        let central = |h: f64| -> Vec<f64> {
            eval(h)
                .iter()
                .zip(eval(-h))
                .map(|(u, d)| (u - d) / (2.0 * h))
                .collect()
        };
        let (coarse, fine) = (central(h), central(h / 2.0));
        for l in 0..levels {
            // Richardson: (4·D(h/2) − D(h))/3 cancels the h² term (SIN oscillates fast in f₀
            // at coarse levels, where a plain central difference is off by (m·h·Δt)²).
            let fd = (4.0 * fine[l] - coarse[l]) / 3.0;
            let scale = column[l].abs().max(base[l] / params[k].abs().max(1e-6));
            assert!(
                (column[l] - fd).abs() <= 1e-6 * scale,
                "{p:?} param {k} level {}: analytic {} fd {fd}",
                l + 1,
                column[l]
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]
    #[test]
    fn jacobians_match_central_differences(
        phi in -0.95f64..0.95, theta in -0.9f64..0.9, s2 in 0.1f64..10.0,
        beta in 0.01f64..20.0, amp in 0.1f64..3.0, f0 in 0.1f64..40.0,
    ) {
        let levels = 15;
        check_jacobian(&process(ProcessKind::Wn, &[s2]), levels, 1.0);
        check_jacobian(&process(ProcessKind::Qn, &[s2]), levels, 1.0);
        check_jacobian(&process(ProcessKind::Rw, &[s2]), levels, 1.0);
        check_jacobian(&process(ProcessKind::Dr, &[theta]), levels, 1.0);
        check_jacobian(&process(ProcessKind::Rr, &[s2]), levels, 1.0);
        check_jacobian(&process(ProcessKind::Ar1, &[phi, s2]), levels, 1.0);
        check_jacobian(&process(ProcessKind::Gm, &[beta, s2]), levels, 0.01);
        check_jacobian(&process(ProcessKind::Ma1, &[theta, s2]), levels, 1.0);
        check_jacobian(&process(ProcessKind::Arma11, &[phi, theta, s2]), levels, 1.0);
        check_jacobian(&process(ProcessKind::Sin, &[amp, f0]), levels, 0.01);
        check_jacobian(&process(ProcessKind::Ar { p: 2 }, &[0.5 * phi, 0.3, s2]), 10, 1.0);
    }
}

#[test]
fn model_jacobian_stacks_components() {
    let model: Model = "WN(1)+AR1(0.9,0.1)+RW(1e-4)".parse().unwrap();
    let jac = model_wv_jacobian(&model, 8, 1.0).unwrap();
    assert_eq!(jac.len(), model.params().len());
    let ar1 = wv_jacobian(&model.components()[1], 8, 1.0).unwrap();
    assert_eq!(jac[1], ar1[0]);
    assert_eq!(jac[2], ar1[1]);
}

#[test]
fn wv_and_jacobian_together_equal_them_apart() {
    // Closed forms (GM, QN, RW, AR1), the roots' sum (AR(2)) and the generic sum (ARMA(2,1)):
    // the one-pass evaluation the GMWM fit uses gives the same Jacobian to the last bit and
    // the same ν² within 1e−14 (model_wv takes AR1/GM from their f64 value-only form, the
    // Jacobian's evaluation from the double-double one; they agree to 3e−15).
    let model: Model =
        "GM(0.3,2)+QN(0.01)+RW(1e-6)+AR1(0.99,0.1)+AR(0.5,-0.3,1)+ARMA(2,1,0.4,0.2,0.3,1)"
            .parse()
            .unwrap();
    let (levels, dt) = (9, 0.01);
    let (nu, jac) = model_wv_and_jacobian(&model, levels, dt).unwrap();
    let values = model_wv(&model, levels, dt).unwrap();
    for (a, b) in nu.iter().zip(&values) {
        assert!((a - b).abs() <= 1e-14 * b.abs(), "{a:e} vs {b:e}");
    }
    assert_eq!(jac, model_wv_jacobian(&model, levels, dt).unwrap());
}

#[test]
fn dyadic_ar1_and_gm_equal_the_per_level_closed_forms() {
    // Repeated squaring forms the same double-double products as φ^m per level: equal bits.
    for (phi, sigma2) in [(0.3, 1.0), (0.999, 1e-4), (1.0 - 1e-9, 2.0), (-0.7, 0.5)] {
        closed::ar1_dyadic::<true>(phi, sigma2, 30, |l, av, d_phi, d_s2| {
            let (expected, d) = closed::ar1(phi, sigma2, (1u64 << l) as f64);
            assert_eq!(
                (av, d_phi, d_s2),
                (expected, d[0], d[1]),
                "AR1({phi}) level {l}"
            );
        });
    }
    for (beta, sigma2, dt) in [(0.3, 2.0, 0.01), (1e-7, 1e3, 1.0), (50.0, 1e-6, 0.005)] {
        closed::gm_dyadic::<true>(beta, sigma2, dt, 30, |l, av, d_beta, d_s2| {
            let (expected, d) = closed::gm(beta, sigma2, dt, (1u64 << l) as f64);
            assert_eq!(
                (av, d_beta, d_s2),
                (expected, d[0], d[1]),
                "GM({beta}) level {l}"
            );
        });
    }
}
