//! Chapter 8 identification from simulated sweeps: Calliphora's forward-flight longitudinal
//! model at 2.18 m/s flown under the stabilising controller (the hold loop of MODEL sec 6
//! with the haltere pitch loop; eq 8.1-8.2, Table 8.1), and its lateral model at 0, 1 and
//! 2 m/s for the roll and yaw derivatives of Tables 8.2-8.3. Both are bare-airframe models,
//! identified from the wings' total input (sweep + controller + haltere feedback).

use anyhow::Result;
use haltere_flight::Vehicle;
use haltere_flight::average::Averager;
use haltere_flight::haltere::{HaltereAxes, HaltereFeedback};
use haltere_flight::hold::HoldBandwidths;
use haltere_flight::kinematics::Input;
use haltere_flight::linearize::{StateSet, linearize};
use haltere_flight::trim::{Trim, TrimRequest, trim};
use haltere_report::plot::{Mark, Series};
use haltere_report::{Comparison, PoleComparison, StudyResult, Tolerance};
use rayon::prelude::*;

use super::Params;
use super::ch3id::dissertation_sign;
use super::ch4id::report_model;
use super::common::{num, nums, pole_map, pole_series, poles};
use super::ident::{
    Flight, SETTLE_S, fly_sweeps, identify, pole_cloud, series_inputs, settings, structure,
};

/// The stabilising controller of the forward-flight sweeps: the hold loops at higher
/// bandwidths than in hover (the dissertation closes a stabilising controller, eq 8.1).
const HOLD: HoldBandwidths = HoldBandwidths {
    heave_rad_s: 6.0,
    attitude_rad_s: 25.0,
    position_rad_s: 1.0,
    zeta: 0.7,
};

/// Identified values without a printed uncertainty: a stated 10 % (as the rest of ch 8).
const IDENTIFIED_REL: f64 = 0.10;

/// Sweep amplitudes of the longitudinal runs (rad): our Calliphora model at 2.18 m/s has
/// |Z_Phi| ~ 26 m/s^2 and M_phioff ~ 3900, M_beta ~ 1200, M_Phi ~ -1700 1/s^2; these keep the
/// responses to a few cm/s and under 0.05 rad of pitch with the controller closed.
const LON_AMPLITUDES: [(Input, f64); 3] = [
    (Input::Phi, 0.005),
    (Input::Beta, 0.003),
    (Input::PhiOff, 0.002),
];

/// Lateral sweep amplitudes (rad): L_Phi_d ~ -1.3e5 and L_beta_d, N_beta_d ~ 4e4 1/s^2.
const LAT_AMPLITUDES: [(Input, f64); 2] = [(Input::PhiD, 0.0002), (Input::BetaD, 0.0003)];

/// Swept band and fitted upper edge, Hz (forward flight: the dissertation's Fig 8.3 band).
const SWEEP_HZ: (f64, f64) = (0.2, 35.0);
const FIT_MAX_HZ: f64 = 30.0;

/// The fit quality in words: the average CIFER cost against the guideline of 100 (Tischler
/// and Remple 2012, sec 11.5).
fn cost_note(j: f64) -> String {
    if j <= 100.0 {
        format!("average fit cost J = {j:.0}")
    } else {
        format!(
            "average fit cost J = {j:.0}, past the guideline of 100: the 4-state structure does \
             not describe these responses under the stiff stabilising loop, so the value is \
             indicative"
        )
    }
}

/// Runs the chapter 8 identifications.
///
/// # Errors
/// Bad published entries, trim or linearization failures; a diverged flight or failed fit
/// is reported as not reproduced with its reason.
pub fn run(
    p: &Params,
    doc: &toml::Table,
    r: &mut StudyResult,
    v: &Vehicle,
    avg: &Averager<'_>,
    t: &Trim,
    table: &[(&str, &str, &str)],
) -> Result<()> {
    let sec = "forward_longitudinal";
    let (lin, jac) = linearize(avg, t, StateSet::Longitudinal)?;
    let outs = ["u", "w", "q", "theta"];
    let lin = lin.subsystem(&outs, &["Phi", "beta", "phi_off"])?;
    let flight = Flight {
        vehicle: v,
        trim: t,
        jac: &jac,
        haltere: Some(HaltereFeedback::new(&v.spec.haltere, HaltereAxes::ALL)),
        hold: true,
        bandwidths: HOLD,
    };
    r.notes.push(format!(
        "Forward-flight identification: {:.0} s log sweeps ({:.1}-{:.0} Hz), {SETTLE_S:.0} s \
         settling, the stabilising (hold) controller and haltere pitch loop closed; bare-airframe \
         models from the wings' total input.",
        p.sweep_s, SWEEP_HZ.0, SWEEP_HZ.1
    ));
    let flown = fly_sweeps(&flight, &LON_AMPLITUDES, SWEEP_HZ, p.sweep_s, &mut r.notes);
    let set = settings(p.sweep_s + SETTLE_S, SWEEP_HZ.0, FIT_MAX_HZ);
    let pairs: Vec<(&str, &str)> = outs
        .iter()
        .flat_map(|o| ["Phi", "beta", "phi_off"].map(|i| (*o, i)))
        .collect();
    let start = series_inputs(lin.clone(), "applied");
    let id = flown.runs(&["Phi", "beta", "phi_off"]).and_then(|runs| {
        let s = structure(&start, &outs, table)?;
        identify(&runs, &s, &set, &pairs, &[])
    });
    let published: std::collections::BTreeMap<&str, (f64, Tolerance, &str)> = table
        .iter()
        .map(|(name, ..)| {
            Ok((
                *name,
                (
                    num(doc, sec, &format!("table_8_1.{name}"))?,
                    Tolerance::rel(IDENTIFIED_REL),
                    "Table 8.1",
                ),
            ))
        })
        .collect::<Result<_>>()?;
    match &id {
        Ok(id) => {
            report_model(
                r,
                "identified/longitudinal",
                id,
                &lin,
                table,
                &published,
                &|_| {
                    "identified from our Calliphora's simulation at our trim (theta and phi_off \
                 differ from Fig 8.2); the dissertation's forward-flight kinematics are only \
                 partly stated"
                        .to_string()
                },
            )?;
            let cloud = pole_cloud(id, table, p.monte_carlo_samples, p.seed)?;
            for (k, z) in cloud.nominal.iter().enumerate() {
                r.number(&format!("identified/longitudinal/poles/{k}/re"), z.re);
                r.number(&format!("identified/longitudinal/poles/{k}/im"), z.im);
            }
            let printed = poles(doc, sec, "poles")?;
            r.compare_poles(
                PoleComparison::new(
                    "poles/identified_longitudinal",
                    "eq 8.2",
                    &cloud.nominal,
                    &printed,
                    0.10,
                )
                .because("identified bare airframe of our Calliphora at our trim"),
            );
            r.figure(
                "identified-poles",
                "Fig 8.3 style: poles of our identified forward-flight longitudinal model with a \
                 Monte Carlo cloud at its Cramer-Rao deviations, and the published poles.",
                pole_map(
                    "Identified Calliphora longitudinal poles, 2.18 m/s",
                    vec![
                        Series::new("CR draws", cloud.cloud, Mark::Dot),
                        pole_series("ours, identified", &cloud.nominal, Mark::Cross),
                        pole_series("published (eq 8.2)", &printed, Mark::Circle),
                    ],
                )?,
            );
        }
        Err(e) => r.compare(Comparison::not_reproduced(
            "identified/longitudinal/Mq",
            "Table 8.1",
            "1/s",
            published["Mq"].0,
            format!("identification failed: {e:#}"),
        )),
    }

    lateral_over_speed(p, doc, r, v, avg)
}

/// The free entries of the forward-flight lateral model: every coupling of the 4-state
/// model with both differential controls (forward flight couples roll and yaw strongly).
const LAT_FREE: [(&str, &str, &str); 11] = [
    ("Yv", "v", "v"),
    ("Lv", "p", "v"),
    ("Lp", "p", "p"),
    ("Lr", "p", "r"),
    ("Nv", "r", "v"),
    ("Np", "r", "p"),
    ("Nr", "r", "r"),
    ("L_Phi_d", "p", "Phi_d"),
    ("N_Phi_d", "r", "Phi_d"),
    ("L_beta_d", "p", "beta_d"),
    ("N_beta_d", "r", "beta_d"),
];

/// Tables 8.2-8.3 at the study's speeds: the lateral model identified at each speed.
fn lateral_over_speed(
    p: &Params,
    doc: &toml::Table,
    r: &mut StudyResult,
    v: &Vehicle,
    avg: &Averager<'_>,
) -> Result<()> {
    let lsec = "forward_lateral";
    let speeds = nums(doc, lsec, "speeds")?;
    let cols = [
        ("roll_damping_Lp", "Lp"),
        ("roll_control_L_Phi_d", "L_Phi_d"),
        ("yaw_damping_Nr", "Nr"),
        ("yaw_control_N_beta_d", "N_beta_d"),
    ];
    let use_speeds: Vec<(usize, f64)> = speeds
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, s)| p.speeds_m_s.contains(s))
        .collect();
    let outs = ["v", "p", "phi", "r"];
    let results: Vec<(usize, f64, Vec<String>, Result<_>)> = use_speeds
        .par_iter()
        .map(|&(i, s)| {
            let mut notes = Vec::new();
            let out = (|| {
                let t = trim(avg, &TrimRequest::for_vehicle(v, s))?;
                let (lat, jac) = linearize(avg, &t, StateSet::Lateral)?;
                let lat = lat.subsystem(&outs, &["Phi_d", "beta_d"])?;
                let flight = Flight {
                    vehicle: v,
                    trim: &t,
                    jac: &jac,
                    haltere: Some(HaltereFeedback::new(&v.spec.haltere, HaltereAxes::ALL)),
                    hold: true,
                    bandwidths: HOLD,
                };
                let flown = fly_sweeps(&flight, &LAT_AMPLITUDES, SWEEP_HZ, p.sweep_s, &mut notes);
                let set = settings(p.sweep_s + SETTLE_S, SWEEP_HZ.0, FIT_MAX_HZ);
                let runs = flown.runs(&["Phi_d", "beta_d"])?;
                let s = structure(&series_inputs(lat.clone(), "applied"), &outs, &LAT_FREE)?;
                let pairs: Vec<(&str, &str)> = outs
                    .iter()
                    .flat_map(|o| ["Phi_d", "beta_d"].map(|i| (*o, i)))
                    .collect();
                let id = identify(&runs, &s, &set, &pairs, &[])?;
                Ok::<_, anyhow::Error>((id, lat))
            })();
            (i, s, notes, out)
        })
        .collect();
    for (i, s, notes, out) in results {
        r.notes.extend(notes);
        for (key, name) in cols {
            let theirs = nums(doc, lsec, key)?[i];
            let ckey = format!("identified/lateral/{key}/{s}_m_s");
            match &out {
                Ok((id, lat)) => {
                    let Some(par) = id.param(name) else { continue };
                    let (row, col) = match name {
                        "Lp" => ("p", "p"),
                        "L_Phi_d" => ("p", "Phi_d"),
                        "Nr" => ("r", "r"),
                        _ => ("r", "beta_d"),
                    };
                    let sign = dissertation_sign(col);
                    let lin = match lat.state_index(col) {
                        Ok(j) => lat.a[(lat.state_index(row)?, j)],
                        Err(_) => lat.b[(lat.state_index(row)?, lat.input_index(col)?)],
                    };
                    super::ident::record_bounds(r, &ckey, par, sign * lin);
                    r.compare(
                        Comparison::new(
                            &ckey,
                            "Tables 8.2-8.3",
                            "SI, rad",
                            sign * par.value,
                            theirs,
                            Tolerance::rel(IDENTIFIED_REL),
                        )
                        .because(format!(
                            "identified bare airframe of our Calliphora file, whose wing and \
                             inertia the dissertation only partly states; {}",
                            cost_note(id.fit.average_cost)
                        )),
                    );
                }
                Err(e) => r.compare(Comparison::not_reproduced(
                    &ckey,
                    "Tables 8.2-8.3",
                    "SI, rad",
                    theirs,
                    format!("identification failed at {s} m/s: {e:#}"),
                )),
            }
        }
        if let Ok((id, _)) = &out {
            r.number(
                &format!("identified/lateral/cost_average/{s}_m_s"),
                id.fit.average_cost,
            );
        }
    }
    Ok(())
}
