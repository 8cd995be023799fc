//! Gramians and margins against SciPy 1.17 / python-control 0.10 on seeded random systems
//! (fixtures/reference.json, made by fixtures/make_fixtures.py; versions recorded inside).

mod common;

use haltere_lti::control::{controllability_gramian, lyapunov};
use haltere_lti::freq::{log_grid, margins};
use haltere_lti::{AnalysisError, StateSpace};
use num_complex::Complex64;
use serde_json::Value;

fn fixture() -> Value {
    let text = include_str!("fixtures/reference.json");
    serde_json::from_str(text).expect("fixture is valid JSON")
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .expect("rows")
        .iter()
        .map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|x| x.as_f64().expect("number"))
                .collect()
        })
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

#[test]
fn gramians_match_scipy_and_solve_the_lyapunov_equation() {
    let f = fixture();
    let cases = f["gramians"].as_array().expect("cases");
    assert!(cases.iter().any(|c| c["n"] == 12));
    for c in cases {
        let a = common::mat(&rows(&c["A"]));
        let b = common::mat(&rows(&c["B"]));
        let want = common::mat(&rows(&c["X"]));
        let x = controllability_gramian(&a, &b).expect("Hurwitz");
        let n = a.nrows();
        // Residual of A X + X A^T + B B^T relative to |A| |X|: backward stability of LU on
        // the n^2 Kronecker system, a modest multiple of n^2 eps.
        let resid = &a * &x + &x * a.transpose() + &b * b.transpose();
        let scale = a.norm_l2() * x.norm_l2();
        let tol_resid = 100.0 * (n * n) as f64 * f64::EPSILON;
        assert!(
            resid.norm_l2() <= tol_resid * scale,
            "n={n}: residual {}",
            resid.norm_l2()
        );
        // Agreement with Bartels-Stewart: both solvers are backward stable, so they differ by
        // at most cond(Kronecker sum) times that; these systems are well separated from the
        // imaginary axis (shift >= 0.2), cond <= ~1e3.
        let diff = (&x - &want).norm_l2() / want.norm_l2();
        assert!(diff < 1e-10, "n={n}: relative difference {diff}");
        assert!((0..n).all(|i| (0..n).all(|j| x[(i, j)] == x[(j, i)])));
    }
}

#[test]
fn lyapunov_refuses_non_hurwitz() {
    let a = common::mat(&[vec![0.5, 1.0], vec![0.0, -1.0]]);
    let q = common::mat(&[vec![1.0, 0.0], vec![0.0, 1.0]]);
    let e = lyapunov(&a, &q).unwrap_err();
    assert!(
        matches!(e, AnalysisError::NotHurwitz { re, .. } if re == 0.5),
        "{e}"
    );
    assert!(e.to_string().contains("not Hurwitz"));
    // A marginally stable pole (an integrator) is refused too.
    let a = common::mat(&[vec![0.0, 1.0], vec![0.0, -1.0]]);
    assert!(matches!(
        lyapunov(&a, &q),
        Err(AnalysisError::NotHurwitz { .. })
    ));
}

#[test]
fn margins_match_python_control() {
    let f = fixture();
    let grid = floats(&f["provenance"]["grid_rad_s"]);
    let omega = log_grid(grid[0], grid[1], 4001).expect("grid");
    let mut crossings = 0;
    for c in f["margins"].as_array().expect("cases") {
        let a = common::mat(&rows(&c["A"]));
        let b = common::mat(&rows(&c["B"]));
        let n = a.nrows();
        let mut ss = StateSpace::new(
            a,
            b,
            (0..n).map(|i| format!("x{i}")).collect(),
            vec!["u".into()],
        )
        .expect("valid");
        ss.c = common::mat(&rows(&c["C"]));
        ss.outputs = vec!["y".into()];
        ss.d = faer::Mat::zeros(1, 1);
        let g = |w: f64| -> Result<Complex64, AnalysisError> {
            Ok(ss.transfer_at(Complex64::new(0.0, w))?[(0, 0)])
        };
        let m = margins(&g, &omega).expect("margins");
        let w180 = floats(&c["phase_crossover_rad_s"]);
        let gm = floats(&c["gain_margin_db"]);
        let wc = floats(&c["gain_crossover_rad_s"]);
        let pm = floats(&c["phase_margin_deg"]);
        assert_eq!(
            m.phase_crossovers.len(),
            w180.len(),
            "n={n}: {:?}",
            m.phase_crossovers
        );
        assert_eq!(
            m.gain_crossovers.len(),
            wc.len(),
            "n={n}: {:?}",
            m.gain_crossovers
        );
        // python-control finds crossings as polynomial roots, we by bisection to f64
        // resolution: both are limited by the conditioning of the transfer-function
        // polynomial, ~1e-9 relative for these orders.
        for (got, (w, g)) in m.phase_crossovers.iter().zip(w180.iter().zip(&gm)) {
            assert!((got.omega_rad_s - w).abs() < 1e-8 * w, "{got:?} vs {w}");
            assert!((got.margin - g).abs() < 1e-7, "{got:?} vs {g} dB");
        }
        for (got, (w, p)) in m.gain_crossovers.iter().zip(wc.iter().zip(&pm)) {
            assert!((got.omega_rad_s - w).abs() < 1e-8 * w, "{got:?} vs {w}");
            assert!((got.margin - p).abs() < 1e-6, "{got:?} vs {p} deg");
        }
        crossings += w180.len() + wc.len();
    }
    assert!(crossings >= 15);
}
