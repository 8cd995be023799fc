//! Identification of known systems from simulated sweep records with measurement noise:
//! each parameter within 3 Cramer-Rao standard deviations of the truth, CIFER cost well
//! under 100, bounds that shrink as the noise falls, and structure reduction. Every check
//! is made with both estimators ([`ESTIMATORS`]): the composite of windowed responses, and
//! the local rational model of the whole record's DFT fitted at its independent bins.
//!
//! Measured mean bounds over the 12 seeds of `cramer_rao_bounds_match_monte_carlo_scatter`
//! (percent; composite / local): Xu 0.70 / 0.44, Zw 1.01 / 1.03, Mu 0.91 / 0.60, Mq 1.32 /
//! 0.79, X_beta 3.35 / 2.81, X_phioff 10.9 / 6.6, Z_Phi 0.86 / 0.70, M_beta 1.00 / 0.64,
//! M_phioff 0.84 / 0.55. The local estimator fitted at 20 log-spaced bins had bounds 1.7-4.3
//! times these (Xu 1.67, Zw 4.32, Mq 3.38) and failed three checks (the bounds' fall with
//! the noise, Zw's mean error in the Monte Carlo check, 2.2 bounds, and the lateral fit).
//!
//! Record sizes: sample rates of 10-30 times the top of the band (so that the linear hold of
//! the simulation, whose sampled response is `H(jw) sinc^2(w T / 2)`, droops by under 0.5 %
//! at the band edge) and 40-60 s per swept input
//! keep each test to about a second in the dev profile while giving the longest window
//! (20 s) two periods of the lowest fitted frequency.

mod common;

use common::*;
use haltere_sysid::fit::{self, FitResult};
use haltere_sysid::identify::{self, Estimator, Settings};
use haltere_sysid::local::LocalModel;

/// The estimators every check is made with: the composite, and the default local model.
const ESTIMATORS: [Estimator; 2] = [
    Estimator::Composite,
    Estimator::Local(LocalModel {
        kind: haltere_sysid::local::LocalKind::Rational,
        degree: 1,
        half_width: None,
    }),
];

#[test]
fn the_local_estimator_checked_is_the_default() {
    assert_eq!(ESTIMATORS[1], Estimator::Local(LocalModel::default()));
}

/// A log sweep per input with 5 s of quiet after it.
fn plan(
    amps: &[f64],
    f0_hz: f64,
    f1_hz: f64,
    sweep_s: f64,
    fs_hz: f64,
    noise: f64,
    seed: u64,
) -> SweepPlan {
    SweepPlan {
        amplitudes: amps.to_vec(),
        f0_hz,
        f1_hz,
        sweep_s,
        settle_s: 5.0,
        fs_hz,
        noise_frac: noise,
        seed,
    }
}

fn settings(min_hz: f64, max_hz: f64, estimator: Estimator) -> Settings {
    let mut s = Settings::for_record(100.0, min_hz, max_hz);
    s.windows_s = vec![20.0, 14.0, 10.0, 7.0, 5.0];
    s.estimator = estimator;
    s
}

fn check_within_3_cr(fit: &FitResult, truth: &std::collections::BTreeMap<String, f64>) {
    for p in &fit.parameters {
        let t = truth[&p.name];
        eprintln!(
            "{:>10} truth {:>10.4} fit {:>10.4} CR {:>6.2} % ins {:>6.2} % ({:+.2} sd)",
            p.name,
            t,
            p.value,
            p.cr_percent,
            p.insensitivity_percent,
            (p.value - t) / p.cr_sd
        );
        assert!(
            (p.value - t).abs() <= 3.0 * p.cr_sd,
            "{}: {} vs truth {t}, CR sd {}",
            p.name,
            p.value,
            p.cr_sd
        );
    }
    for c in &fit.costs {
        eprintln!(
            "J[{}][{}] = {:.2} ({} points)",
            c.output, c.input, c.cost, c.points
        );
        // CIFER guideline: single transfer functions <= 150-200, average <= 100. A correct
        // structure on noisy data should be well inside: we ask for 50 and 25.
        assert!(c.cost < 50.0, "J = {}", c.cost);
    }
    assert!(fit.average_cost < 25.0, "average J = {}", fit.average_cost);
}

fn heave(
    noise: f64,
    seed: u64,
    est: Estimator,
) -> (FitResult, std::collections::BTreeMap<String, f64>) {
    // First-order heave w' = Z_w w + Z_Phi Phi (Faruque 2011 sec 3.4.2, identified values).
    let t = published("hover_heave");
    let zw = t["identified_Z_w"].as_float().expect("Z_w");
    let zphi = t["identified_Z_Phi"].as_float().expect("Z_Phi");
    let truth = model(&[vec![zw]], &[vec![zphi]], &["w".into()], &["Phi".into()]);
    let free = [("A", 0, 0, "Zw"), ("B", 0, 0, "Z_Phi")];
    let s = structure(&truth, &["w"], &free, 0.5);
    let rec = sweep_record(
        &truth,
        &["w"],
        &plan(&[0.1], 0.1, 12.0, 50.0, 100.0, noise, seed),
    );
    let fit = identify::identify(&rec, &s, &settings(0.15, 10.0, est)).expect("heave fit");
    (fit, truth_values(&truth, &free))
}

#[test]
fn first_order_heave() {
    for est in ESTIMATORS {
        eprintln!("{est:?}");
        let (fit, truth) = heave(0.2, 1, est);
        check_within_3_cr(&fit, &truth);
    }
}

/// Bounds scale with the noise. Where every fitted point stays coherent (noise 0.1 and
/// 0.025 of the output RMS share the band), the response errors, and so the bounds, scale
/// with the noise: a quarter of the noise should give a quarter of the bound, plus the
/// noise-free floor of the record's own spectral bias (a bound of 0.011 on Z_w at zero
/// noise, 15 % of that at 0.1); we ask for under 0.4. From 0.1 to 0.4 the coherent band
/// itself narrows (points under gamma^2 = 0.6 drop out), and the Monte Carlo scatter over
/// 24 seeds grows only 1.5-fold (0.068 to 0.103 on Z_w), so there the bounds need only
/// grow. Measured, Z_w's bound from noise 0.1 to 0.025: composite 0.064 to 0.024, local
/// 0.083 to 0.025 (on 43 and 46 independent bins: its coherent band is nearly the same at
/// both; with the degree-2 local model, 37 and 45, and the bound fell only 2.4-fold).
#[test]
fn cramer_rao_bounds_shrink_with_noise() {
    for est in ESTIMATORS {
        eprintln!("{est:?}");
        let (noisy, _) = heave(0.4, 2, est);
        let (mid, _) = heave(0.1, 2, est);
        let (clean, _) = heave(0.025, 2, est);
        for ((a, b), c) in noisy
            .parameters
            .iter()
            .zip(&mid.parameters)
            .zip(&clean.parameters)
        {
            eprintln!(
                "{}: CR sd {} -> {} -> {}",
                a.name, a.cr_sd, b.cr_sd, c.cr_sd
            );
            assert!(b.cr_sd < a.cr_sd, "{}: {} vs {}", a.name, b.cr_sd, a.cr_sd);
            assert!(
                c.cr_sd < 0.4 * b.cr_sd,
                "{}: {} vs {}",
                a.name,
                c.cr_sd,
                b.cr_sd
            );
        }
    }
}

#[test]
fn hover_longitudinal_haltere_on() {
    for est in ESTIMATORS {
        eprintln!("{est:?}");
        let (fit, truth) = longitudinal(3, 0.1, est);
        check_within_3_cr(&fit, &truth);
    }
}

/// The published hover longitudinal model (Faruque 2011, eq 3.30-3.32) identified from a
/// sweep record with noise `noise` (of each output's RMS) and seed `seed`.
fn longitudinal(
    seed: u64,
    noise: f64,
    est: Estimator,
) -> (FitResult, std::collections::BTreeMap<String, f64>) {
    let truth = published_model("hover_longitudinal_haltere_on");
    let free = LONGITUDINAL_FREE;
    let outs = ["u", "w", "q", "theta"];
    let s = structure(&truth, &outs, &free, 0.7);
    let rec = sweep_record(
        &truth,
        &outs,
        &plan(&[0.05, 0.01, 0.01], 0.15, 15.0, 40.0, 150.0, noise, seed),
    );
    let fit = identify::identify(&rec, &s, &settings(0.2, 14.0, est)).expect("longitudinal fit");
    (fit, truth_values(&truth, &free))
}

/// The bounds are honest: over noise seeds, each parameter's scatter matches its mean
/// reported bound and its mean error is small against it. With 12 records the ratio of
/// scatter to true deviation is distributed as `sqrt(chi2_11 / 11)`, inside [0.45, 1.75]
/// with probability 0.999 at either end, so a correct bound fails this only by a 1-in-1000
/// draw; the pooled-variance bound of CIFER gave ratios of 1.3-2.0 here. The mean of 12
/// errors has a sampling deviation of 0.29 bounds; a mean error under 2 bounds keeps a
/// record's chance of falling outside 3 bounds under one in six.
#[test]
fn cramer_rao_bounds_match_monte_carlo_scatter() {
    for est in ESTIMATORS {
        eprintln!("{est:?}");
        let runs: Vec<_> = (100..112).map(|s| longitudinal(s, 0.1, est)).collect();
        let truth = &runs[0].1;
        let n = runs.len() as f64;
        for (i, p) in runs[0].0.parameters.iter().enumerate() {
            let (mean, scatter, bound) = mean_scatter_bound(&runs, i);
            let t = truth[&p.name];
            eprintln!(
                "{:>10}: bound {:.3} %, scatter / bound {:.2}, mean error / bound {:+.2}",
                p.name,
                100.0 * bound / t.abs(),
                scatter / bound,
                (mean - t) / bound
            );
            assert!(
                (0.45..=1.75).contains(&(scatter / bound)),
                "{}: scatter {scatter} vs bound {bound}",
                p.name
            );
            assert!(
                (mean - t).abs() <= 2.0 * bound,
                "{}: mean {mean} vs truth {t}, bound {bound} ({n} runs)",
                p.name
            );
        }
    }
}

/// Mean, scatter (sample standard deviation) and mean bound of parameter `i` over `runs`.
fn mean_scatter_bound(
    runs: &[(FitResult, std::collections::BTreeMap<String, f64>)],
    i: usize,
) -> (f64, f64, f64) {
    let n = runs.len() as f64;
    let values: Vec<f64> = runs.iter().map(|(f, _)| f.parameters[i].value).collect();
    let mean = values.iter().sum::<f64>() / n;
    let scatter = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let bound = runs.iter().map(|(f, _)| f.parameters[i].cr_sd).sum::<f64>() / n;
    (mean, scatter, bound)
}

#[test]
fn hover_lateral_haltere_on() {
    // Several noise seeds, so that passing does not rest on one lucky record (seeds 1 and
    // 6 are the two of 1..=8 with the largest deviations of the composite, 2.7 bounds).
    for est in ESTIMATORS {
        for seed in [1, 4, 6] {
            eprintln!("{est:?} seed {seed}");
            let (fit, truth) = lateral(seed, 0.1, est);
            check_within_3_cr(&fit, &truth);
        }
    }
}

fn lateral(
    seed: u64,
    noise: f64,
    est: Estimator,
) -> (FitResult, std::collections::BTreeMap<String, f64>) {
    let truth = published_model("hover_lateral_haltere_on");
    // The six derivatives of Table 4.2 (Faruque 2011) plus the side-force control.
    let free = [
        ("A", 0, 0, "Yv"),
        ("A", 1, 0, "Lv"),
        ("A", 1, 1, "Lp"),
        ("A", 3, 3, "Nr"),
        ("B", 0, 0, "Y_Phi_d"),
        ("B", 1, 0, "L_Phi_d"),
        ("B", 3, 1, "N_beta_d"),
    ];
    let outs = ["v", "p", "phi", "r"];
    let s = structure(&truth, &outs, &free, 0.7);
    let rec = sweep_record(
        &truth,
        &outs,
        &plan(&[0.01, 0.005], 0.2, 40.0, 30.0, 1000.0, noise, seed),
    );
    let mut set = settings(0.3, 35.0, est);
    // The weak responses (v, and the roll pair at the top of the band) have coherence
    // only patchily over 0.6 at their ends; fit each response's contiguous band, as an
    // analyst would choose it, rather than the isolated points that noise lifted over the
    // threshold (fit::longest_band gives the bias those points carry).
    set.contiguous_band = true;
    let frf = identify::responses(&rec, &set).expect("responses");
    let (data, _) = identify::points(&frf, &s, &set);
    // As in flight-test practice, fit the responses the data define well: everything to
    // Phi_d except yaw, and yaw to beta_d. The weak cross-couplings (p, phi, v to beta_d
    // through the small L_r; r to Phi_d) have coherence only patchily above 0.6, and their
    // points sit where noise pushed the coherence estimate over the threshold.
    let data: Vec<_> = data
        .into_iter()
        .filter(|d| (d.input == 0 && d.output != 3) || (d.input == 1 && d.output == 3))
        .collect();
    let fit = fit::fit(&s, &data).expect("lateral fit");
    (fit, truth_values(&truth, &free))
}

/// A parameter the data cannot see: an extra first-order state x' = -2000 x + 2000 Phi
/// (a lag far above the band, so x is Phi within 1.5 % there) enters w' through a free
/// `Zx` whose truth is 0. Within the band Zx and Z_Phi act almost identically, so Zx's
/// Cramer-Rao bound is far past 20 %; reduction must drop Zx and only Zx, and the reduced
/// fit must recover the truth.
#[test]
fn structure_reduction_drops_invisible_parameter() {
    let t = published("hover_heave");
    let zw = t["identified_Z_w"].as_float().expect("Z_w");
    let zphi = t["identified_Z_Phi"].as_float().expect("Z_Phi");
    let truth = model(
        &[vec![zw, 0.0], vec![0.0, -2000.0]],
        &[vec![zphi], vec![2000.0]],
        &["w".into(), "x".into()],
        &["Phi".into()],
    );
    let rec = sweep_record(&truth, &["w"], &plan(&[0.1], 0.1, 6.0, 50.0, 100.0, 0.2, 5));
    let mut start_truth = truth.clone();
    start_truth.a[(0, 1)] = 1.0; // give Zx a non-zero start
    let free = [("A", 0, 0, "Zw"), ("A", 0, 1, "Zx"), ("B", 0, 0, "Z_Phi")];
    let s = structure(&start_truth, &["w"], &free, 0.8);
    for est in ESTIMATORS {
        eprintln!("{est:?}");
        let set = settings(0.15, 5.0, est);
        let frf = identify::responses(&rec, &set).expect("responses");
        let (data, _) = identify::points(&frf, &s, &set);
        let full = fit::fit(&s, &data).expect("full fit");
        let zx = full.parameters.iter().find(|p| p.name == "Zx").expect("Zx");
        eprintln!("Zx before reduction: {} CR {} %", zx.value, zx.cr_percent);
        assert!(zx.flagged());
        let (reduced, dropped) = fit::reduce(&s, &data).expect("reduction");
        assert_eq!(dropped, ["Zx"]);
        check_within_3_cr(
            &reduced,
            &truth_values(&truth, &[("A", 0, 0, "Zw"), ("B", 0, 0, "Z_Phi")]),
        );
    }
}

/// A first-order transfer-function fit to the heave record recovers `a1 = -Z_w` and
/// `b1 = Z_Phi` within 3 Cramer-Rao deviations, from unit starting magnitudes.
#[test]
fn transfer_function_fit_of_heave() {
    let t = published("hover_heave");
    let zw = t["identified_Z_w"].as_float().expect("Z_w");
    let zphi = t["identified_Z_Phi"].as_float().expect("Z_Phi");
    let truth = model(&[vec![zw]], &[vec![zphi]], &["w".into()], &["Phi".into()]);
    let rec = sweep_record(
        &truth,
        &["w"],
        &plan(&[0.1], 0.1, 12.0, 50.0, 100.0, 0.2, 8),
    );
    let mut s = haltere_sysid::structure::Structure::transfer_function(0, 1, false, "Phi", "w")
        .expect("valid orders");
    // Unit magnitudes, but the gain's sign from the data (the low-frequency phase is near
    // 180 deg): from the wrong sign the phase error sits on its +-180 deg branch cut.
    s.start = vec![1.0, -1.0];
    let truth_v = [("a1".to_string(), -zw), ("b1".to_string(), zphi)]
        .into_iter()
        .collect();
    for est in ESTIMATORS {
        eprintln!("{est:?}");
        let fit = identify::identify(&rec, &s, &settings(0.15, 10.0, est)).expect("TF fit");
        check_within_3_cr(&fit, &truth_v);
    }
}

/// The issue's goal on noise-free records: every parameter within 1 %. Both estimators
/// meet it on the hover longitudinal and lateral records; measured, the largest errors
/// (composite / local): longitudinal Xu +0.45 % / X_phioff -0.14 %, lateral Y_Phi_d
/// +0.45 % / Nr -0.014 %. The composite's are its windows' resolution bias.
#[test]
fn noise_free_records_give_every_parameter_within_one_percent() {
    for est in ESTIMATORS {
        for (name, (fit, truth)) in [
            ("longitudinal", longitudinal(1, 0.0, est)),
            ("lateral", lateral(1, 0.0, est)),
        ] {
            for p in &fit.parameters {
                let err = p.value / truth[&p.name] - 1.0;
                eprintln!("{est:?} {name} {:>9}: {:+.4} %", p.name, 100.0 * err);
                assert!(err.abs() < 0.01, "{name} {}: {:+.3} %", p.name, 100.0 * err);
            }
        }
    }
}

/// The issue's goal with 1 % output noise over 20 seeds, on the hover longitudinal and
/// lateral records, for the local estimator: each parameter's mean error under one mean
/// bound, and its scatter over the seeds matching the mean bound. For a correct bound the
/// scatter/bound ratio is distributed as `sqrt(chi2_19 / 19)`, inside [0.56, 1.52] with
/// probability 0.999 at either end, which is what is asked (the issue's [0.7, 1.4] a
/// correct bound misses with probability 0.04, so over 16 parameters about one would miss
/// it by chance; the ratios are printed). The mean of 20 errors has a sampling deviation
/// of `ratio / sqrt(20)`, 0.22 bounds at ratio 1, so a mean error over one bound is a
/// bias, not bad luck.
///
/// Measured: mean errors at most 0.83 bounds (Mu, longitudinal; lateral at most 0.22),
/// scatter/bound 0.74-1.30 longitudinal and 0.71-0.92 lateral, all inside [0.7, 1.4];
/// bounds 0.10-2.0 % longitudinal and 0.06-0.27 % lateral. The composite does not meet
/// this goal: on the longitudinal record Xu's mean error is 1.75 bounds and Mu's 1.18, its
/// scatter/bound 0.45-0.63 on Xu, Zw, Mu and Mq (its bounds carry the windows' resolution
/// bias as if it were noise), and its bounds are 1.5-3 times the local estimator's there
/// and 3-5 times on the lateral record.
#[test]
fn one_percent_noise_over_20_seeds_meets_the_goal_with_the_local_estimator() {
    let est = ESTIMATORS[1];
    for name in ["longitudinal", "lateral"] {
        let runs: Vec<_> = (1..=20)
            .map(|seed| match name {
                "longitudinal" => longitudinal(seed, 0.01, est),
                _ => lateral(seed, 0.01, est),
            })
            .collect();
        let truth = &runs[0].1;
        for (i, p) in runs[0].0.parameters.iter().enumerate() {
            let (mean, scatter, bound) = mean_scatter_bound(&runs, i);
            let t = truth[&p.name];
            let ratio = scatter / bound;
            eprintln!(
                "{name} {:>9}: mean error {:+.3} % ({:+.2} bounds), bound {:.3} %, \
                 scatter / bound {ratio:.2}{}",
                p.name,
                100.0 * (mean / t - 1.0),
                (mean - t) / bound,
                100.0 * bound / t.abs(),
                if (0.7..=1.4).contains(&ratio) {
                    ""
                } else {
                    " (outside [0.7, 1.4])"
                }
            );
            assert!(
                (mean - t).abs() < bound,
                "{name} {}: mean {mean} vs {t}, bound {bound}",
                p.name
            );
            assert!(
                (0.56..=1.52).contains(&ratio),
                "{name} {}: scatter {scatter} vs bound {bound}",
                p.name
            );
        }
    }
}
