//! Eigenpairs of random non-symmetric matrices satisfy A V = V Lambda.

use faer::Mat;
use haltere_lti::modes::{eigen, pole_structure};
use num_complex::Complex64;
use rand::{Rng, SeedableRng};

#[test]
fn right_eigenpairs_of_random_nonsymmetric_matrices() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let mut pairs_seen = 0;
    for n in 1..=12 {
        for _ in 0..5 {
            let a = Mat::from_fn(n, n, |_, _| rng.random_range(-10.0..10.0));
            let e = eigen(&a).expect("converges");
            let norm_a = a.norm_l2();
            for j in 0..n {
                let lambda = e.values[j];
                // Backward error of a stable eigen-solver: a modest multiple of
                // n eps |A| for unit eigenvectors.
                let tol = 100.0 * n as f64 * f64::EPSILON * norm_a;
                let mut resid = 0.0_f64;
                for i in 0..n {
                    let mut av = Complex64::new(0.0, 0.0);
                    for k in 0..n {
                        av += e.vectors[(k, j)] * a[(i, k)];
                    }
                    resid = resid.max((av - e.vectors[(i, j)] * lambda).norm());
                }
                assert!(resid < tol, "n={n} j={j} lambda={lambda}: residual {resid}");
                let vnorm: f64 = (0..n).map(|i| e.vectors[(i, j)].norm_sqr()).sum();
                assert!((vnorm - 1.0).abs() < 1e-12);
            }
            // Complex eigenvalues of a real matrix come in conjugate pairs.
            let s = pole_structure(&e.values);
            pairs_seen += s.complex_pairs;
            assert_eq!(s.real + 2 * s.complex_pairs, n);
            for z in e.values.iter().filter(|z| z.im != 0.0) {
                assert!(
                    e.values
                        .iter()
                        .any(|w| (w - z.conj()).norm() < 1e-9 * norm_a),
                    "{z} lacks its conjugate"
                );
            }
            // Least stable first.
            assert!(e.values.windows(2).all(|w| w[0].re >= w[1].re));
        }
    }
    assert!(pairs_seen > 50, "the sample must contain complex pairs");
}
