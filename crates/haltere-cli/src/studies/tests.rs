//! Each study on a shortened configuration, checked against what must hold whatever the
//! physics gives: the published-matrix checks match, every published number of the study
//! appears, keys are unique, and a broken study fails alone.

use super::*;
use haltere_report::{Results, Status};

fn short(name: &str) -> StudyFile {
    let mut s = StudyFile::load(name).expect("embedded");
    s.parameters.monte_carlo_samples = 20;
    s.parameters.sweep_points = 5;
    s.parameters.time_steps = Some(64);
    s.parameters.blade_elements = Some(8);
    s
}

fn doc() -> toml::Table {
    published()
        .expect("published.toml is found from the crate")
        .1
}

fn run(name: &str) -> haltere_report::StudyResult {
    let r = short(name).run(&doc());
    assert_eq!(
        r.status,
        haltere_report::StudyStatus::Ok,
        "{name}: {:?}",
        r.error
    );
    let mut keys: Vec<&str> = r
        .comparisons
        .iter()
        .map(|c| c.key.as_str())
        .chain(r.poles.iter().map(|p| p.key.as_str()))
        .collect();
    let n = keys.len();
    keys.sort_unstable();
    keys.dedup();
    assert_eq!(keys.len(), n, "{name}: duplicate keys");
    for c in &r.comparisons {
        assert!(c.key.starts_with(&format!("{name}/")), "{}", c.key);
        if c.status != Status::Matches {
            assert!(
                c.reason.is_some() || c.status == Status::SameSign || c.status == Status::Differs,
                "{}",
                c.key
            );
        }
        if c.status == Status::NotReproduced {
            assert!(
                c.reason.is_some(),
                "{}: not reproduced without a reason",
                c.key
            );
        }
    }
    r
}

fn status_of(r: &haltere_report::StudyResult, key: &str) -> Status {
    r.poles
        .iter()
        .find(|p| p.key.ends_with(key))
        .map(|p| p.status)
        .or_else(|| {
            r.comparisons
                .iter()
                .find(|c| c.key.ends_with(key))
                .map(|c| c.status)
        })
        .unwrap_or_else(|| panic!("{key} missing"))
}

#[test]
fn ch3_published_matrix_gives_the_printed_poles_and_every_table_entry_is_compared() {
    let r = run("ch3-hover-longitudinal");
    // Independent of our physics: eq 3.32's matrix has eq 3.30's poles.
    assert_eq!(
        status_of(&r, "poles/published_matrix_vs_printed"),
        Status::Matches
    );
    for (name, ..) in ch3::TABLE_3_5 {
        status_of(&r, &format!("haltere_on/{name}"));
    }
    // The analytic Z_f is -2 g / f0 at trim, whatever f0 is: check against the trimmed f.
    let f0 = r.numbers["ch3-hover-longitudinal/trim/f_Hz"];
    let zf = r.numbers["ch3-hover-longitudinal/analytic/z_f"];
    assert!(
        (zf + 2.0 * 9.81 / f0).abs() < 0.01 * zf.abs(),
        "{zf} vs {f0}"
    );
    assert_eq!(r.figures.len(), 1);
}

#[test]
fn ch4_published_decoupled_models_give_eq_4_16() {
    let r = run("ch4-hover-lateral");
    assert_eq!(
        status_of(&r, "poles/published_decoupled_vs_printed"),
        Status::Matches
    );
    assert_eq!(status_of(&r, "identified/yaw_N_r"), Status::NotReproduced);
}

#[test]
fn ch5_finite_difference_and_regression_agree() {
    let r = run("ch5-qs-vs-cfd");
    // Over a symmetric sweep the regression slope of a smooth load equals its derivative
    // to O(hw^2 f'''): compare the two estimates of each derivative (5 % of the larger, or
    // 1e-3 of the row's scale for near-zero cross terms).
    for name in ["Xu", "Zw", "Mu", "Mq"] {
        let fd = r.numbers[&format!("ch5-qs-vs-cfd/finite_difference/{name}")];
        let reg = r.numbers[&format!("ch5-qs-vs-cfd/regression/{name}")];
        assert!(
            (fd - reg).abs() <= 0.05 * fd.abs().max(reg.abs()),
            "{name}: {fd} vs {reg}"
        );
    }
    assert_eq!(r.comparisons.len(), 18);
}

#[test]
fn ch5_regression_slope_is_exact_on_a_line() {
    let x = [-1.0, -0.5, 0.0, 0.5, 1.0];
    let y: Vec<f64> = x.iter().map(|v| 3.0 * v - 2.0).collect();
    assert!((ch5::regression_slope(&x, &y) - 3.0).abs() < 1e-14);
}

#[test]
fn ch6_gain_factors_order_and_sign() {
    let r = run("ch6-feedback");
    // Independent of our physics: Table 5.1 CFD + published B (see the lti tests). Moving
    // the unstable pole further left takes more gain than the reference: 1 < f0 < f35, and
    // both keep the published sign.
    let ours = |k: &str| {
        let c = r
            .comparisons
            .iter()
            .find(|c| c.key.ends_with(k))
            .expect("compared");
        assert_ne!(c.status, Status::Differs, "{k}");
        c.ours.expect("computed")
    };
    let (f0, f35) = (
        ours("cfd/gain_factor_re_0"),
        ours("cfd/gain_factor_re_minus_3_5"),
    );
    assert!(1.0 < f0 && f0 < f35, "{f0} {f35}");
    status_of(&r, "female_lateral/Yv");
}

#[test]
fn ch7_u1_from_published_matrices_matches_table_7_1() {
    let r = run("ch7-reachability");
    assert_eq!(
        status_of(&r, "published/u1/det_sqrt_gramian"),
        Status::Matches
    );
    assert_eq!(
        status_of(&r, "published/u1/frobenius_sqrt_gramian"),
        Status::Matches
    );
    assert_eq!(
        status_of(&r, "published/u2/det_sqrt_gramian"),
        Status::NotReproduced
    );
}

#[test]
fn ch8_runs_at_the_chosen_speeds() {
    let mut s = short("ch8-forward");
    s.parameters.speeds_m_s = vec![0.0];
    let r = s.run(&doc());
    assert!(r.error.is_none(), "{:?}", r.error);
    assert_eq!(
        status_of(&r, "poles/published_matrix_vs_printed"),
        Status::Matches
    );
    assert_eq!(
        r.comparisons
            .iter()
            .filter(|c| c.key.contains("/lateral/"))
            .count(),
        4
    );
}

#[test]
fn a_failing_study_fails_alone_and_says_why() {
    let mut bad = short("ch3-hover-longitudinal");
    bad.parameters.vehicle = "no-such-vehicle".into();
    let d = doc();
    let results = Results::new(
        "test",
        "published.toml",
        vec![bad.run(&d), short("ch7-reachability").run(&d)],
    );
    assert_eq!(results.summary.studies_failed, 1);
    assert_eq!(results.summary.studies_ok, 1);
    let e = results.studies[0].error.as_deref().expect("error kept");
    assert!(e.contains("no-such-vehicle"), "{e}");
    assert!(haltere_report::terminal_summary(&results).contains("FAILED"));
}

#[test]
fn unknown_keys_and_kinds_are_refused() {
    let text = EMBEDDED[0].1;
    assert!(StudyFile::parse(&text.replace("seed = 2011", "seeed = 2011"), "t").is_err());
    assert!(
        StudyFile::parse(
            &text.replace("kind = \"hover-longitudinal\"", "kind = \"x\""),
            "t"
        )
        .is_err()
    );
    assert!(StudyFile::load("no-such-study").is_err());
}
