//! Chapter 6: feedback and morphology. The root locus over the haltere pitch gain from the
//! bare airframe to the haltere-on model (Fig 6.2), the gain factors that move the CFD-derived
//! model's unstable pole to Re = 0 and Re = -3.5 (sec 6.2, Fig 6.3), and the female vehicle's
//! lateral model against Table 6.1 (Fig 6.4).

use std::collections::BTreeMap;

use anyhow::Result;
use haltere_flight::Vehicle;
use haltere_flight::average::Averager;
use haltere_flight::linearize::{StateSet, linearize};
use haltere_flight::trim::{Trim, TrimRequest, trim};
use haltere_lti::StateSpace;
use haltere_lti::feedback::{gain_for_real_part, gain_matrix, root_locus};
use haltere_report::plot::{Mark, Series};
use haltere_report::{Comparison, PoleComparison, StudyResult, Tolerance};

use crate::pipeline::identify::Identified;
use crate::published::{cr_entry, model, num, nums, poles, strings};
use crate::studies::Params;
use crate::studies::common::{pole_map, pole_series, settings};
use crate::studies::lateral::TABLE_4_2;
use crate::studies::lateral::{
    coupled_free, identify_lateral, lateral_reason, osc_and_yaw, report_model,
};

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
    let bare_ev = bare.poles()?;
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
    let a = crate::studies::common::derivative_model(&names, &cfd, 9.81)?.a;
    let ss = StateSpace::new(a, on.b.clone(), on.states.clone(), on.inputs.clone())?;
    let kc = gain_matrix(&ss, &[("phi_off", "q", 1.0)])?;
    let sec = "feedback_variation";
    let modeled = num(doc, sec, "cfd_unstable_real_part_modeled_gain")?;
    let bare_re = ss.poles()?.first().map(|z| z.re).unwrap_or(f64::NAN);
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
    let flat = crate::studies::convention::dissertation_convention(
        flat.subsystem(&["v", "p", "phi", "r"], &["Phi_d", "beta_d"])?,
    )?;
    let fsec = "hover_lateral_female";
    crate::studies::lateral::compare_lateral(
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
    let ours = flat.poles()?;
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
    crate::studies::ch6::female_vs_male(p, doc, r, &female, &favg, &ft)?;
    Ok(())
}

/// Chapter 6 (Table 6.1, Fig 6.4): the female vehicle's coupled lateral model identified
/// like the male's, and the pole shift from male to female, both identified from our
/// simulations (the male again here, so that both come from the same chain and settings).
///
/// # Errors
/// Bad published entries, vehicle or linearization failures.
pub fn female_vs_male(
    p: &Params,
    doc: &toml::Table,
    r: &mut StudyResult,
    female: &Vehicle,
    favg: &Averager,
    ft: &Trim,
) -> Result<()> {
    let male = Vehicle::load(&p.vehicle)?;
    let mavg = Averager::new(&male, crate::studies::common::settings(p))?;
    let mt = haltere_flight::trim::trim(
        &mavg,
        &haltere_flight::trim::TrimRequest::for_vehicle(&male, 0.0),
    )?;
    let (mut fnotes, mut mnotes) = (Vec::new(), Vec::new());
    let (f, m) = rayon::join(
        || identify_lateral(p, female, favg, ft, &mut fnotes),
        || identify_lateral(p, &male, &mavg, &mt, &mut mnotes),
    );
    r.notes.extend(fnotes);
    r.notes.extend(mnotes);
    let (f, m) = (f?, m?);
    let fsec = "hover_lateral_female";
    let mut published = BTreeMap::new();
    for (name, ..) in TABLE_4_2 {
        let (v, cr) = cr_entry(doc, fsec, "table_6_1", name)?;
        published.insert(
            name,
            (v, Tolerance::CramerRao { std_percent: cr }, "Table 6.1"),
        );
    }
    let fpoles = poles(doc, fsec, "poles")?;
    let mpoles = poles(doc, fsec, "male_poles")?;
    let (fid, mid) = match (&f.coupled, &m.coupled) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            r.compare(Comparison::not_reproduced(
                "identified/female_coupled/Lp",
                "Table 6.1",
                "",
                published["Lp"].0,
                format!("identification failed: {e:#}"),
            ));
            return Ok(());
        }
    };
    report_model(
        r,
        "identified/female_coupled",
        fid,
        &f.start,
        &coupled_free(),
        &published,
        &|name: &str| match name {
            "L_Phi_d" => "Table 6.1's female L_Phi_d (-341) is 36 times below the male's; ours \
                          scales with our female wing and inertia like the male's"
                .to_string(),
            _ => lateral_reason(name),
        },
    )?;
    let fe = fid.fit.model.poles()?;
    let me = mid.fit.model.poles()?;
    for (k, z) in fe.iter().enumerate() {
        r.number(&format!("identified/female_coupled/poles/{k}/re"), z.re);
        r.number(&format!("identified/female_coupled/poles/{k}/im"), z.im);
    }
    r.compare_poles(
        PoleComparison::new("poles/identified_female", "Fig 6.4", &fe, &fpoles, 0.10).because(
            "our bare airframe (identified from the wings' total input) against the published \
             haltere-on female model",
        ),
    );
    let nr = |id: &Identified| id.param("Nr").map_or(-1.0, |q| q.value);
    if let (Some((fo, fy)), Some((mo, my)), Some((po_f, py_f)), Some((po_m, py_m))) = (
        osc_and_yaw(&fe, nr(fid)),
        osc_and_yaw(&me, nr(mid)),
        osc_and_yaw(&fpoles, num(doc, fsec, "table_6_1.Nr").unwrap_or(-70.55)),
        osc_and_yaw(&mpoles, -73.0),
    ) {
        for (key, ours, theirs, why) in [
            (
                "shift/oscillatory_re",
                fo.re - mo.re,
                po_f.re - po_m.re,
                "our roll-sideslip oscillation is the bare airframe's (unstable); the published \
                 one has the haltere roll loop",
            ),
            (
                "shift/oscillatory_im",
                fo.im - mo.im,
                po_f.im - po_m.im,
                "the oscillation frequency follows Lv and the roll inertia of our vehicle files",
            ),
            (
                "shift/yaw",
                fy - my,
                py_f - py_m,
                "our yaw subsidence is the blade-element yaw damping, about 4 times the published",
            ),
        ] {
            r.compare(
                Comparison::new(
                    key,
                    "Fig 6.4, Table 6.1",
                    "1/s",
                    ours,
                    theirs,
                    Tolerance::Relative { rel: 0.2, abs: 0.2 },
                )
                .because(why),
            );
        }
    }
    r.figure(
        "identified-female-poles",
        "Fig 6.4 style: lateral poles of the female and male models identified from our \
         simulations, and the published ones.",
        pole_map(
            "Identified female against male lateral poles",
            vec![
                pole_series("female, identified", &fe, Mark::Cross),
                pole_series("male, identified", &me, Mark::Circle),
                pole_series("female, published", &fpoles, Mark::Dot),
                pole_series("male, published", &mpoles, Mark::Dot),
            ],
        )?,
    );
    Ok(())
}
