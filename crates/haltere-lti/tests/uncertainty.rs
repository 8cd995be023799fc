//! Monte Carlo pole spread against closed-form distributions.

use haltere_lti::StateSpace;
use haltere_lti::uncertainty::{Matrix, Parameter, pole_spread};

fn model(rows: &[Vec<f64>], states: &[&str]) -> StateSpace {
    let n = rows.len();
    let a = faer::Mat::from_fn(n, n, |i, j| rows[i][j]);
    let b = faer::Mat::from_fn(n, 1, |i, _| if i + 1 == n { 1.0 } else { 0.0 });
    StateSpace::new(
        a,
        b,
        states.iter().map(|s| s.to_string()).collect(),
        vec!["d".into()],
    )
    .expect("valid")
}

/// A first-order pole a (1 + s z): sample mean a and standard deviation |a| s.
#[test]
fn real_pole_spread_has_the_given_deviation() {
    let ss = model(&[vec![-10.0]], &["x"]);
    let n = 10_000;
    let p = Parameter::new(&ss, Matrix::A, "x", "x", 5.0).expect("valid");
    let spread = pole_spread(&ss, &[p], None, n, 7).expect("runs");
    let re: Vec<f64> = spread.samples.iter().map(|s| s[0].re).collect();
    let mean = re.iter().sum::<f64>() / n as f64;
    let sd = (re.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    // Sampling error: 4 standard errors of the mean (0.5 / sqrt(n)) and of the sd
    // (0.5 / sqrt(2 n)).
    assert!(
        (mean + 10.0).abs() < 4.0 * 0.5 / (n as f64).sqrt(),
        "{mean}"
    );
    assert!(
        (sd - 0.5).abs() < 4.0 * 0.5 / (2.0 * n as f64).sqrt(),
        "{sd}"
    );
    assert_eq!(spread.fraction_kept(), 1.0);
    // The same seed gives the same samples.
    let again = pole_spread(
        &ss,
        &[Parameter::new(&ss, Matrix::A, "x", "x", 5.0).expect("valid")],
        None,
        n,
        7,
    )
    .expect("runs");
    assert_eq!(again.samples, spread.samples);
}

/// x'' + c x' + k x = 0 is oscillatory iff k > c^2 / 4. With k = k0 (1 + s z) and
/// k0 (1 - s) = c^2 / 4, the pair stays complex iff z > -1: probability Phi(1) =
/// 0.8413447460685429 (standard normal CDF).
#[test]
fn structure_kept_with_the_normal_probability() {
    let (k0, s) = (25.0_f64, 0.2_f64);
    let c = (4.0 * k0 * (1.0 - s)).sqrt();
    let ss = model(&[vec![0.0, 1.0], vec![-k0, -c]], &["x", "v"]);
    let n = 10_000;
    let p = Parameter::new(&ss, Matrix::A, "v", "x", 100.0 * s).expect("valid");
    let spread = pole_spread(&ss, &[p], None, n, 11).expect("runs");
    assert_eq!(spread.nominal_structure.complex_pairs, 1);
    let phi1 = 0.841_344_746_068_542_9;
    // Binomial standard error sqrt(p (1 - p) / n); 4 of them.
    let se = (phi1 * (1.0 - phi1) / n as f64).sqrt();
    assert!(
        (spread.fraction_kept() - phi1).abs() < 4.0 * se,
        "{}",
        spread.fraction_kept()
    );
}

#[test]
fn b_errors_move_poles_only_through_feedback() {
    let ss = model(&[vec![-1.0]], &["x"]);
    let pb = Parameter::new(&ss, Matrix::B, "x", "d", 10.0).expect("valid");
    let open = pole_spread(&ss, std::slice::from_ref(&pb), None, 100, 1).expect("runs");
    assert!(open.samples.iter().all(|s| s[0].re == -1.0));
    // u = -2 x: pole -1 - 2 b with b = 1 (1 + 0.1 z): sd 0.2.
    let k = faer::Mat::from_fn(1, 1, |_, _| 2.0);
    let closed = pole_spread(&ss, &[pb], Some(&k), 4000, 1).expect("runs");
    let re: Vec<f64> = closed.samples.iter().map(|s| s[0].re).collect();
    let mean = re.iter().sum::<f64>() / re.len() as f64;
    assert!((mean + 3.0).abs() < 4.0 * 0.2 / (4000f64).sqrt(), "{mean}");
    assert!(Parameter::new(&ss, Matrix::A, "x", "x", -1.0).is_err());
}
