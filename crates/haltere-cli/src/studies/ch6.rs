//! Chapter 6: feedback and morphology. The root locus over the haltere pitch gain from the
//! bare airframe to the haltere-on model (Fig 6.2), the gain factors that move the CFD-derived
//! model's unstable pole to Re = 0 and Re = -3.5 (sec 6.2, Fig 6.3), and the female vehicle's
//! lateral model against Table 6.1 (Fig 6.4).

use anyhow::Result;
use haltere_flight::Vehicle;
use haltere_flight::average::Averager;
use haltere_flight::linearize::{StateSet, linearize};
use haltere_flight::trim::{TrimRequest, trim};
use haltere_lti::StateSpace;
use haltere_lti::feedback::{gain_for_real_part, gain_matrix, root_locus};
use haltere_report::plot::{Mark, Series};
use haltere_report::{Comparison, PoleComparison, StudyResult, Tolerance};

use super::Params;
use super::common::{eig, model, num, nums, pole_map, pole_series, poles, settings, strings};

/// Runs the study.
pub fn run(p: &Params, doc: &toml::Table, r: &mut StudyResult) -> Result<()> {
    // Root locus on our model.
    let v = Vehicle::load(&p.vehicle)?;
    let avg = Averager::new(&v, settings(p))?;
    let t = trim(&avg, &TrimRequest::for_vehicle(&v, 0.0))?;
    let (bare, _) = linearize(&avg, &t, StateSet::Longitudinal)?;
    let bare = bare.subsystem(&["u", "w", "q", "theta"], &["Phi", "beta", "phi_off"])?;
    let k_on = v.spec.haltere.pitch_rate_to_stroke_offset;
    let k = gain_matrix(&bare, &[("phi_off", "q", 1.0)])?;
    let n = p.sweep_points.max(2);
    let gains: Vec<f64> = (0..n).map(|i| k_on * i as f64 / (n - 1) as f64).collect();
    let locus = root_locus(&bare, &k, &gains)?;
    let cloud: Vec<(f64, f64)> = locus.iter().flat_map(|l| l.poles.iter().copied()).collect();
    let bare_ev = eig(&bare)?;
    let on_ev =
        haltere_lti::modes::eigenvalues(&haltere_lti::feedback::closed_loop_a(&bare, &k, k_on)?)?;
    r.number("root_locus/haltere_gain_rad_per_rad_s", k_on);
    r.figure(
        "root-locus",
        "Fig 6.2 style: poles of our hover longitudinal model as the pitch-rate gain to the stroke \
         offset grows from 0 (bare airframe) to the vehicle's haltere gain.",
        pole_map(
            "Root locus over the haltere pitch gain",
            vec![
                Series::new(&format!("0 <= k <= {k_on} rad per rad/s"), cloud, Mark::Dot),
                pole_series("bare (k = 0)", &bare_ev, Mark::Cross),
                pole_series("haltere on", &on_ev, Mark::Circle),
            ],
        )?,
    );

    // The CFD-derived model (Table 5.1 CFD A, gravity in X_theta, haltere-on B).
    let names = strings(doc, "hover_cfd_comparison", "derivatives")?;
    let cfd = nums(doc, "hover_cfd_comparison", "cfd")?;
    anyhow::ensure!(
        names.len() == 9 && cfd.len() == 9,
        "[hover_cfd_comparison] needs 9 derivatives"
    );
    let on = model(doc, "hover_longitudinal_haltere_on")?;
    let a = super::ch5::derivative_model(&names, &cfd, 9.81)?.a;
    let ss = StateSpace::new(a, on.b.clone(), on.states.clone(), on.inputs.clone())?;
    let kc = gain_matrix(&ss, &[("phi_off", "q", 1.0)])?;
    let sec = "feedback_variation";
    let modeled = num(doc, sec, "cfd_unstable_real_part_modeled_gain")?;
    let bare_re = eig(&ss)?.first().map(|z| z.re).unwrap_or(f64::NAN);
    r.compare(
        Comparison::new(
            "cfd/unstable_real_part_bare",
            "sec 6.2",
            "1/s",
            bare_re,
            num(doc, sec, "cfd_unstable_real_part_bare")?,
            Tolerance::rel(0.02),
        )
        .because(
            "Table 5.1's CFD derivatives are rounded; the dissertation's CFD matrix gave 12.1",
        ),
    );
    let k0 = gain_for_real_part(&ss, &kc, modeled, 0.0, 0.05, 500)?;
    let k_marginal = gain_for_real_part(&ss, &kc, 0.0, 0.0, 0.05, 500)?;
    let k_equal = gain_for_real_part(&ss, &kc, -modeled, 0.0, 0.05, 500)?;
    r.number("cfd/gain_at_modeled_real_part", k0.gain);
    // The reference gain is fixed by Re = +3.5, printed to 0.1 (0.8 % in k, see the lti
    // tests), and the bare matrix differs from the text's by ~7 % in Re: 3 %.
    for (key, sol, theirs) in [
        (
            "cfd/gain_factor_re_0",
            &k_marginal,
            num(doc, sec, "gain_factor_marginal")?,
        ),
        (
            "cfd/gain_factor_re_minus_3_5",
            &k_equal,
            num(doc, sec, "gain_factor_equivalent_convergence")?,
        ),
    ] {
        r.compare(
            Comparison::new(
                key,
                "sec 6.2, Fig 6.3",
                "",
                sol.gain / k0.gain,
                theirs,
                Tolerance::rel(0.03),
            )
            .because(
                "Table 5.1's rounded CFD derivatives give a bare unstable pole of 11.3, not 12.1",
            ),
        );
    }

    // Female lateral model against Table 6.1.
    let female = Vehicle::load("drosophila-female")?;
    let favg = Averager::new(&female, settings(p))?;
    let ft = trim(&favg, &TrimRequest::for_vehicle(&female, 0.0))?;
    let (flat, _) = linearize(&favg, &ft, StateSet::Lateral)?;
    let flat = super::common::dissertation_convention(
        flat.subsystem(&["v", "p", "phi", "r"], &["Phi_d", "beta_d"])?,
    )?;
    let fsec = "hover_lateral_female";
    super::ch4::compare_lateral(
        doc,
        fsec,
        "table_6_1",
        "Table 6.1",
        "female_lateral",
        &flat,
        r,
    )?;
    let fpoles = poles(doc, fsec, "poles")?;
    let mpoles = poles(doc, fsec, "male_poles")?;
    let ours = eig(&flat)?;
    r.compare_poles(
        PoleComparison::new("poles/female_ours_bare_vs_published", "Fig 6.4", &ours, &fpoles, 0.10)
            .because("ours is the bare airframe; the published female model is identified with the halteres on"),
    );
    r.figure(
        "female-poles",
        "Fig 6.4 style: lateral poles of the female and male (published) and of our female bare airframe.",
        pole_map(
            "Female against male lateral poles",
            vec![
                pole_series("female, published", &fpoles, Mark::Cross),
                pole_series("male, published", &mpoles, Mark::Circle),
                pole_series("female, ours (bare)", &ours, Mark::Cross),
            ],
        )?,
    );
    super::ch4id::female_vs_male(p, doc, r, &female, &favg, &ft)?;
    Ok(())
}
