//! The published matrices reproduce what the dissertation prints next to them.

mod common;

use common::{model, numbers, pairs};
use haltere_lti::StateSpace;
use haltere_lti::control::{percent_gain, rank_combinations, reachability};
use haltere_lti::feedback::{gain_for_real_part, gain_matrix};
use haltere_lti::modes::{eigenvalues, modes};
use num_complex::Complex64;

/// Each published pole matches one computed pole within `rel` of its magnitude plus `abs`.
fn assert_poles(computed: &[Complex64], published: &[(f64, f64)], rel: f64, abs: f64, what: &str) {
    assert_eq!(computed.len(), published.len(), "{what}");
    for &(re, im) in published {
        let p = Complex64::new(re, im);
        let best = computed
            .iter()
            .map(|z| (z - p).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            best <= rel * p.norm() + abs,
            "{what}: published {p} is {best} from the nearest of {computed:?}"
        );
    }
}

#[test]
fn hover_longitudinal_eigenvalues_and_eigenvectors() {
    let ss = model("hover_longitudinal_haltere_on");
    let ev = eigenvalues(&ss.a).expect("converges");
    // Printed to 0.01: half a unit of the last digit.
    assert_poles(
        &ev,
        &pairs("hover_longitudinal_haltere_on", "eigenvalues"),
        0.0,
        0.005,
        "eq 3.32",
    );
    // Eq 3.31 prints unit eigenvectors: lambda_1 = (.0097, 0, .9996, .0259) and
    // lambda_2,3 = (0.0578, 0, 0.9948, 0.0843 at 1.8730 rad from q); to 0.00005.
    let m = modes(&ss.a, &ss.states).expect("converges");
    let mag = |k: usize| m[k].shape.iter().map(|p| p.magnitude).collect::<Vec<_>>();
    let by_re = |re: f64| {
        m.iter()
            .position(|x| (x.re - re).abs() < 0.01)
            .expect("mode")
    };
    let k1 = by_re(-38.564);
    let k2 = m
        .iter()
        .position(|x| x.im > 11.0)
        .expect("oscillatory mode");
    for (got, want) in mag(k1).iter().zip([0.0097, 0.0, 0.9996, 0.0259]) {
        assert!((got - want).abs() <= 5e-5, "lambda_1 {:?}", mag(k1));
    }
    for (got, want) in mag(k2).iter().zip([0.0578, 0.0, 0.9948, 0.0843]) {
        assert!((got - want).abs() <= 5e-5, "lambda_2 {:?}", mag(k2));
    }
    // The text lost the sign; theta = q / lambda lags q by arg(lambda) - 180 deg.
    let theta_phase = m[k2].shape[3].phase_deg.to_radians().abs();
    assert!((theta_phase - 1.8730).abs() <= 5e-4, "{theta_phase}");
    assert_eq!(m[k2].shape[2].phase_deg, 0.0);
}

#[test]
fn forward_and_lateral_poles() {
    // Entries printed to 3-4 significant digits (relative rounding up to 0.4 %, -1.32)
    // move the poles by up to about that fraction of their magnitude: 0.5 %.
    let rel = 5e-3;
    let fwd = model("forward_longitudinal");
    assert_poles(
        &eigenvalues(&fwd.a).expect("converges"),
        &pairs("forward_longitudinal", "poles"),
        rel,
        0.0,
        "eq 8.2",
    );
    // Eq 4.16: the union of the decoupled roll (eq 4.14) and yaw (eq 4.13) models.
    let roll = model("hover_lateral_haltere_on.roll");
    let n_r = common::published()["hover_lateral_haltere_on"]["yaw_N_r"]
        .as_float()
        .expect("N_r");
    let mut poles = eigenvalues(&roll.a).expect("converges");
    poles.push(Complex64::new(n_r, 0.0));
    // The roll pair is printed to 0.1 (-3.4 +- 22.9i).
    assert_poles(
        &poles,
        &pairs("hover_lateral_haltere_on", "decoupled_poles"),
        rel,
        0.05,
        "eq 4.16",
    );
    // Eq 4.16 eigenvectors of the roll model, printed to 0.001: lambda_2,3 has magnitudes
    // (0.018, 0.999, 0.043) on (v, p, phi), lambda_4 (0.000, 1.000, 0.006).
    let m = modes(&roll.a, &roll.states).expect("converges");
    let pair = m.iter().find(|x| x.im > 0.0).expect("roll pair");
    let real = m.iter().find(|x| x.re < -100.0).expect("roll subsidence");
    for (mode, want) in [(pair, [0.018, 0.999, 0.043]), (real, [0.0, 1.0, 0.006])] {
        for (p, w) in mode.shape.iter().zip(want) {
            assert!(
                (p.magnitude - w).abs() <= 5e-4,
                "{}: {} vs {w}",
                p.state,
                p.magnitude
            );
        }
    }
    // Table 6.1 (female): roll model from its derivatives, yaw from N_r.
    let t = &common::published()["hover_lateral_female"]["table_6_1"];
    let d = |k: &str| t[k].as_array().expect("row")[0].as_float().expect("value");
    let a = common::mat(&[
        vec![d("Yv"), 0.0, 9.81],
        vec![d("Lv"), d("Lp"), 0.0],
        vec![0.0, 1.0, 0.0],
    ]);
    let mut poles = eigenvalues(&a).expect("converges");
    poles.push(Complex64::new(d("Nr"), 0.0));
    assert_poles(
        &poles,
        &pairs("hover_lateral_female", "poles"),
        rel,
        0.05,
        "Fig 6.4",
    );
}

fn table_7_1_model() -> StateSpace {
    let mut ss = model("hover_longitudinal_haltere_on");
    for u in ["beta", "phi_off"] {
        ss.scale_input(u, std::f64::consts::PI / 180.0, "deg")
            .expect("input exists");
    }
    ss
}

#[test]
fn table_7_1_u1_gramian_measures() {
    let ss = table_7_1_model();
    let sub = ss
        .subsystem(&["u", "q", "theta"], &["beta", "phi_off"])
        .expect("names exist");
    let r = reachability(&sub.a, &sub.b).expect("Hurwitz");
    // Printed to 0.01: half a unit of the last digit.
    assert!(
        (r.det_sqrt_gramian - 5.87).abs() <= 0.005,
        "{}",
        r.det_sqrt_gramian
    );
    assert!(
        (r.frobenius_sqrt_gramian - 17.04).abs() <= 0.005,
        "{}",
        r.frobenius_sqrt_gramian
    );
    // Ellipsoid: product and root-sum-square of the semi-axes are the two measures.
    let prod: f64 = r.axes.iter().map(|a| a.length).product();
    let rss: f64 = r
        .axes
        .iter()
        .map(|a| a.length * a.length)
        .sum::<f64>()
        .sqrt();
    assert!((prod - r.det_sqrt_gramian).abs() < 1e-9 * prod);
    assert!((rss - r.frobenius_sqrt_gramian).abs() < 1e-12 * rss);
    // Chapter 7's percentages: 45.31 over 5.87 is "a 672% increase".
    assert!((percent_gain(45.31, 5.87) - 672.0).abs() < 0.5);
    // The ranking over (beta, phi_off): the pair beats each single input.
    let combos = rank_combinations(&ss, &["u", "q", "theta"], &["beta", "phi_off"]).expect("ok");
    assert_eq!(combos.len(), 3);
    assert_eq!(combos[0].inputs, vec!["beta", "phi_off"]);
    assert!(combos.iter().all(|c| c.rank.full()));
}

/// Chapter 6: the CFD-derived longitudinal A (Table 5.1 derivatives, gravity in X_theta)
/// with the haltere-on B, under pitch-rate feedback to phi_off.
#[test]
fn chapter_6_cfd_feedback_gains() {
    let names = common::published()["hover_cfd_comparison"]["derivatives"]
        .as_array()
        .expect("names")
        .iter()
        .map(|v| v.as_str().expect("name").to_string())
        .collect::<Vec<_>>();
    let cfd = numbers("hover_cfd_comparison", "cfd");
    let d = |k: &str| cfd[names.iter().position(|n| n == k).expect("derivative")];
    let on = model("hover_longitudinal_haltere_on");
    let a = common::mat(&[
        vec![d("Xu"), d("Xw"), d("Xq"), -9.81],
        vec![d("Zu"), d("Zw"), d("Zq"), 0.0],
        vec![d("Mu"), d("Mw"), d("Mq"), 0.0],
        vec![0.0, 0.0, 1.0, 0.0],
    ]);
    let ss = StateSpace::new(a, on.b.clone(), on.states.clone(), on.inputs.clone()).expect("valid");
    let k = gain_matrix(&ss, &[("phi_off", "q", 1.0)]).expect("names");
    let bare = eigenvalues(&ss.a).expect("converges")[0].re;
    let modeled_re =
        common::published()["feedback_variation"]["cfd_unstable_real_part_modeled_gain"]
            .as_float()
            .expect("value");
    let k0 = gain_for_real_part(&ss, &k, modeled_re, 0.0, 0.05, 500).expect("reachable");
    let k_marginal = gain_for_real_part(&ss, &k, 0.0, 0.0, 0.05, 500).expect("reachable");
    let k_equal = gain_for_real_part(&ss, &k, -modeled_re, 0.0, 0.05, 500).expect("reachable");
    let (f0, f35) = (k_marginal.gain / k0.gain, k_equal.gain / k0.gain);
    eprintln!(
        "bare Re = {bare:.3}; k(+3.5) = {:.6}; factor Re=0: {f0:.3}; factor Re=-3.5: {f35:.3}",
        k0.gain
    );
    // The solved gains put the least stable pole on its target (eigenvalue round-off of a
    // 4 x 4 with |A| ~ 5e3: 1e-9 is ample).
    for (sol, target) in [
        (&k0, modeled_re),
        (&k_marginal, 0.0),
        (&k_equal, -modeled_re),
    ] {
        assert!(
            (sol.least_stable.0 - target).abs() < 1e-9,
            "{:?}",
            sol.least_stable
        );
    }
    // Independent check of the reference gain: the haltere-on and bare quasi-steady models
    // imply k = (M_q,bare - M_q,on) / M_phioff (MODEL.md sec 6). The +3.5 of the text is
    // printed to 0.1; over dRe/dk ~ -1.45e3 that is +-3.5e-5 in k, 0.8 % of k. The A built
    // here from Table 5.1 has a bare real part of 11.29 against the text's 12.1, so the
    // dissertation's CFD matrix differed slightly from these rounded derivatives; 2 %
    // allows for that on top of the printing.
    let qs = numbers("hover_cfd_comparison", "quasi_steady");
    let mq_bare = qs[names.iter().position(|n| n == "Mq").expect("Mq")];
    let implied = (mq_bare - on.a[(2, 2)]) / on.b[(2, 2)];
    assert!(
        (k0.gain - implied).abs() <= 0.02 * implied,
        "k0 {} vs implied haltere gain {implied}",
        k0.gain
    );
    assert!(1.0 < f0 && f0 < f35);
}
