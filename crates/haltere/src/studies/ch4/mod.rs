//! Chapter 4: hovering Drosophila, lateral-directional. Our stroke-averaged lateral model
//! against Table 4.2, the closed-form roll control derivative (eq 4.5), and the poles of
//! the published lateral models against the printed poles (eq 4.16).

mod ident;

use anyhow::Result;
use haltere_flight::Vehicle;
use haltere_flight::analytic::hover_derivatives;
use haltere_flight::average::Averager;
use haltere_flight::linearize::{StateSet, linearize};
use haltere_flight::trim::{TrimRequest, trim};
use haltere_report::plot::Mark;
use haltere_report::{Comparison, PoleComparison, StudyResult, Tolerance};
use num_complex::Complex64;

use crate::published::{model, num, poles};
use crate::studies::Params;
use crate::studies::common::{pole_map, pole_series, settings};
use crate::studies::lateral::compare_lateral;

/// Runs the study.
pub fn run(p: &Params, doc: &toml::Table, r: &mut StudyResult) -> Result<()> {
    let v = Vehicle::load(&p.vehicle)?;
    let avg = Averager::new(&v, settings(p))?;
    let t = trim(&avg, &TrimRequest::for_vehicle(&v, 0.0))?;
    let (lat, _) = linearize(&avg, &t, StateSet::Lateral)?;
    // Table 4.2 is identified with the halteres on: our model gets the vehicle's static roll
    // and yaw loops (eq 6.3, u = -K x) before it is compared.
    let lat = crate::studies::convention::dissertation_convention(crate::derivatives::haltere_on(
        &v,
        &lat.subsystem(&["v", "p", "phi", "r"], &["Phi_d", "beta_d"])?,
    )?)?;
    r.notes
        .push(crate::studies::convention::BETA_CONVENTION.into());
    let sec = "hover_lateral_haltere_on";
    compare_lateral(doc, sec, "table_4_2", "Table 4.2", "lateral", &lat, r)?;

    let hd = hover_derivatives(&v, &t, 2048);
    r.compare(
        Comparison::new(
            "analytic/L_Phi_d_magnitude",
            "eq 4.5",
            "1/s^2",
            hd.l_phi_d.abs(),
            num(doc, sec, "analytic_L_Phi_d_magnitude")?,
            Tolerance::rel(
                0.10,
                "10 %: the published closed form takes C_L = 1.8, ours the trimmed effective C_L",
            ),
        )
        .because(format!(
            "the dissertation evaluates eq 4.5 with C_L = 1.8; ours uses the vehicle file's \
             trimmed effective C_L = {:.3}, arm and inertia",
            hd.lift_coefficient
        )),
    );
    r.number("analytic/L_Phi_d_complete", hd.l_phi_d_complete);

    // Published models against printed poles: the decoupled yaw and roll models (eq 4.13,
    // 4.14) against eq 4.16 (printed to 0.1 on |lambda| >= 23: 1 %).
    let roll = model(doc, &format!("{sec}.roll"))?;
    let mut decoupled = roll.poles()?;
    decoupled.push(Complex64::new(num(doc, sec, "yaw_N_r")?, 0.0));
    let printed = poles(doc, sec, "decoupled_poles")?;
    r.compare_poles(
        PoleComparison::new(
            "poles/published_decoupled_vs_printed",
            "eq 4.13, 4.14, 4.16",
            &decoupled,
            &printed,
            0.01,
            "printed to 0.1 on |lambda| >= 23: 1 %",
        )
        .reference_check()
        .because("several published signs were inferred from these poles (published.toml signs_inferred)"),
    );
    let coupled = model(doc, sec)?.poles()?;
    r.compare_poles(
        PoleComparison::new(
            "poles/published_coupled_vs_decoupled",
            "eq 4.15, 4.16",
            &coupled,
            &printed,
            0.05,
            "5 %: the coupled model's small cross terms against the decoupled poles",
        )
        .reference_check()
        .because("the coupled model's cross terms move the poles a little"),
    );
    let ours = lat.poles()?;
    r.compare_poles(
        PoleComparison::new(
            "poles/ours_haltere_on_vs_published",
            "eq 4.16",
            &ours,
            &printed,
            crate::studies::common::POLE_REL,
            crate::studies::common::POLE_BASIS,
        )
        .because(
            "ours is the linearized airframe closed with the vehicle's static haltere roll and \
             yaw loops (eq 6.3); the published model is identified with the halteres on",
        ),
    );
    r.figure(
        "poles",
        "Fig 4.8-4.9 style: lateral poles of the published models and of our model with the static haltere loops.",
        pole_map(
            "Hover lateral-directional poles",
            vec![
                pole_series("published, eq 4.16", &printed, Mark::Cross),
                pole_series("published coupled (eq 4.15)", &coupled, Mark::Circle),
                pole_series("ours, haltere loops closed", &ours, Mark::Cross),
            ],
        )?,
    );
    crate::studies::ch4::ident::run(p, doc, r, &v, &avg, &t)?;
    Ok(())
}
