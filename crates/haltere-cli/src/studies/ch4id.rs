//! Chapter 4 identification from simulated sweeps (sec 4.3): the yaw-only model with only
//! yaw free (eq 4.13), the roll/sideslip model (eq 4.14), the coupled 4-state model (eq
//! 4.15) with the model-structure decision on its cross terms, Table 4.2 with bounds, pole
//! maps with Cramer-Rao clouds (Fig 4.8-4.9), and the flapping counter-torque estimate of
//! the yaw damping (Hedrick, Cheng & Deng 2009).
//!
//! The same flights serve chapter 6's female vehicle ([`identify_lateral`]).

use std::collections::BTreeMap;

use anyhow::{Result, bail};
use haltere_flight::Vehicle;
use haltere_flight::aero::drag_coefficient;
use haltere_flight::average::Averager;
use haltere_flight::haltere::{HaltereAxes, HaltereFeedback, HaltereGains};
use haltere_flight::kinematics::{Input, PitchProgram, StrokeProgram};
use haltere_flight::linearize::{StateSet, linearize};
use haltere_flight::trim::Trim;
use haltere_lti::StateSpace;
use haltere_lti::feedback::{close_loop, gain_matrix};
use haltere_report::plot::{Mark, Series};
use haltere_report::{Comparison, PoleComparison, StudyResult, Tolerance};
use num_complex::Complex64;

use super::Params;
use super::ch3::cr_entry;
use super::ch3id::dissertation_sign;
use super::ch4::TABLE_4_2;
use super::common::{eig, num, pole_map, pole_series, poles};
use super::ident::{
    Flight, Identified, SETTLE_S, bode, fly_sweeps, identify, pole_cloud, record_bounds,
    series_inputs, settings, structure,
};

/// Sweep amplitudes (rad): our roll-loop-closed model peaks near |p / Phi_d| ~ 200 rad/s per
/// rad and |r / beta_d| ~ 700, so these keep |p|, |r| under 0.2 rad/s and |phi| under
/// 0.01 rad, in the linear range and far inside the advance-ratio limit.
const AMPLITUDES: [(Input, f64); 2] = [(Input::PhiD, 0.001), (Input::BetaD, 0.0002)];

/// Swept band, Hz: past the roll subsidence (~25 Hz with the roll loop) toward the yaw
/// subsidence of our vehicle (|N_r| ~ 315 rad/s = 50 Hz).
const SWEEP_HZ: (f64, f64) = (0.2, 45.0);
/// Upper edge of the fits, Hz (the haltere low-pass corner is 40 Hz).
const FIT_MAX_HZ: f64 = 40.0;

/// Roll-rate haltere gain magnitude, rad per rad/s. The dissertation identifies the lateral
/// model with the halteres on but gives no roll gain, and our vehicle files leave it at 0
/// (their bare lateral airframe has an unstable roll-sideslip oscillation); we close the
/// roll loop with the pitch gain's magnitude (MODEL sec 6: 0.0045), signed to oppose the
/// roll rate through L_Phi_d. An estimate, stated as such in the report.
pub const ROLL_GAIN_RAD_PER_RAD_S: f64 = 0.0045;

/// Cross-coupling terms of the coupled model (eq 4.15) that structure reduction may drop.
const CROSS: [(&str, &str, &str); 3] = [("Lr", "p", "r"), ("Nv", "r", "v"), ("Np", "r", "p")];

/// The identified lateral models of one vehicle.
pub struct Lateral {
    /// Yaw only (eq 4.13).
    pub yaw: Result<Identified>,
    /// Roll/sideslip (eq 4.14).
    pub roll: Result<Identified>,
    /// Coupled 4-state (eq 4.15).
    pub coupled: Result<Identified>,
    /// Our linearized bare lateral airframe (haltere sense), the fits' start.
    pub start: StateSpace,
    /// The roll gain used, rad per rad/s (haltere sign convention).
    pub roll_gain: f64,
}

/// The free entries of the coupled model: Table 4.2's six, the side-force control and the
/// cross terms.
fn coupled_free() -> Vec<(&'static str, &'static str, &'static str)> {
    let mut f: Vec<_> = TABLE_4_2.to_vec();
    f.push(("Y_Phi_d", "v", "Phi_d"));
    f.extend(CROSS);
    f
}

const ROLL_FREE: [(&str, &str, &str); 5] = [
    ("Yv", "v", "v"),
    ("Lv", "p", "v"),
    ("Lp", "p", "p"),
    ("Y_Phi_d", "v", "Phi_d"),
    ("L_Phi_d", "p", "Phi_d"),
];

const YAW_FREE: [(&str, &str, &str); 2] = [("Nr", "r", "r"), ("N_beta_d", "r", "beta_d")];

/// Flies the lateral sweeps of a hovering vehicle (haltere pitch and roll loops closed, the
/// hold controller on when the hover airframe is unstable) and identifies the three models
/// of the bare airframe from the wings' total input (point A plus the haltere feedback).
///
/// # Errors
/// Linearization failures; flight and fit failures are kept in the returned models.
pub fn identify_lateral(
    p: &Params,
    v: &Vehicle,
    avg: &Averager<'_>,
    t: &Trim,
    notes: &mut Vec<String>,
) -> Result<Lateral> {
    let (lat, jac) = linearize(avg, t, StateSet::Lateral)?;
    let lat = lat.subsystem(&["v", "p", "phi", "r"], &["Phi_d", "beta_d"])?;
    let l_phi_d = lat.b[(1, 0)];
    if l_phi_d == 0.0 {
        bail!("the vehicle has no roll control derivative L_Phi_d to close the roll loop with");
    }
    let roll_gain = ROLL_GAIN_RAD_PER_RAD_S * l_phi_d.signum();
    let k = gain_matrix(&lat, &[("Phi_d", "p", roll_gain)])?;
    let static_on = close_loop(&lat, &k)?;
    notes.push(format!(
        "{}: poles of our linearized lateral model with the static roll gain: {}.",
        v.name(),
        eig(&static_on)?
            .iter()
            .map(|z| format!("{:.1}{:+.1}i", z.re, z.im))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    let (full, _) = linearize(avg, t, StateSet::Full)?;
    let unstable = eig(&full)?.iter().any(|z| z.re > 0.0);
    let gains = HaltereGains {
        p_to_phi_d: roll_gain,
        ..HaltereGains::from_spec(&v.spec.haltere)
    };
    let flight = Flight {
        vehicle: v,
        trim: t,
        jac: &jac,
        haltere: Some(HaltereFeedback::with_gains(
            &v.spec.haltere,
            gains,
            HaltereAxes::ALL,
        )),
        hold: unstable,
        bandwidths: Default::default(),
    };
    notes.push(format!(
        "{}: lateral sweeps of {:.0} s ({:.1}-{:.0} Hz) with the haltere pitch loop and a roll \
         loop of {roll_gain:+.4} rad per rad/s closed (an estimate: the pitch gain's magnitude; \
         the dissertation gives no roll gain){}.",
        v.name(),
        p.sweep_s,
        SWEEP_HZ.0,
        SWEEP_HZ.1,
        if unstable { ", hold controller on" } else { "" }
    ));
    let duration = p.sweep_s + SETTLE_S;
    let flown = fly_sweeps(&flight, &AMPLITUDES, SWEEP_HZ, p.sweep_s, notes);
    let set = settings(duration, SWEEP_HZ.0, FIT_MAX_HZ);
    // The wings' total input (sweep + hold + haltere feedback): the bare airframe is
    // identified. Closing the static roll gain of our model on it would not give the flown
    // haltere-on responses: the flown loop acts one stroke late through a 40 Hz low-pass, and
    // at its ~25 Hz crossover that lag is a large part of the phase margin, which no 3- or
    // 4-state model with a static gain represents (fits of the sweep + hold input gave costs
    // above 180).
    let cmd = series_inputs(lat.clone(), "applied");
    let fit = |states: &[&str],
               inputs: &[&str],
               free: &[(&str, &str, &str)],
               sweeps: &[&str],
               pairs: &[(&str, &str)],
               reducible: &[&str]|
     -> Result<Identified> {
        let names: Vec<String> = inputs.iter().map(|i| format!("applied:{i}")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let sub = cmd.subsystem(states, &names)?;
        let s = structure(&sub, states, free)?;
        identify(&flown.runs(sweeps)?, &s, &set, pairs, reducible)
    };
    let (yaw, (roll, coupled)) = rayon::join(
        || {
            fit(
                &["r"],
                &["beta_d"],
                &YAW_FREE,
                &["beta_d"],
                &[("r", "beta_d")],
                &[],
            )
        },
        || {
            rayon::join(
                || {
                    fit(
                        &["v", "p", "phi"],
                        &["Phi_d"],
                        &ROLL_FREE,
                        &["Phi_d"],
                        &[("v", "Phi_d"), ("p", "Phi_d"), ("phi", "Phi_d")],
                        &[],
                    )
                },
                || {
                    fit(
                        &["v", "p", "phi", "r"],
                        &["Phi_d", "beta_d"],
                        &coupled_free(),
                        &["Phi_d", "beta_d"],
                        &[
                            ("v", "Phi_d"),
                            ("p", "Phi_d"),
                            ("phi", "Phi_d"),
                            ("r", "beta_d"),
                        ],
                        &CROSS.map(|c| c.0),
                    )
                },
            )
        },
    );
    Ok(Lateral {
        yaw,
        roll,
        coupled,
        start: lat,
        roll_gain,
    })
}

/// Records an identified model's parameters (dissertation sign), bounds and our starting
/// (linearized, roll loop closed) values; compares those in `published` (`name ->
/// (value, tolerance, source)`).
pub fn report_model(
    r: &mut StudyResult,
    group: &str,
    id: &Identified,
    start: &StateSpace,
    free: &[(&str, &str, &str)],
    published: &BTreeMap<&str, (f64, Tolerance, &str)>,
    why: &dyn Fn(&str) -> String,
) -> Result<()> {
    for (name, row, col) in free {
        let sign = dissertation_sign(col);
        let key = format!("{group}/{name}");
        let lin = match start.state_index(col) {
            Ok(j) => start.a[(start.state_index(row)?, j)],
            Err(_) => start.b[(start.state_index(row)?, start.input_index(col)?)],
        };
        let (ours, note) = match id.param(name) {
            Some(par) => {
                record_bounds(r, &key, par, sign * lin);
                (sign * par.value, None)
            }
            None if id.dropped.iter().any(|d| d == name) => {
                r.number(&format!("{key}/linearized"), sign * lin);
                (
                    0.0,
                    Some("dropped by structure reduction (past the CIFER guideline), fixed at 0"),
                )
            }
            None => continue,
        };
        match published.get(name) {
            Some((theirs, tol, source)) => {
                let reason = match note {
                    Some(n) => format!("{n}; {}", why(name)),
                    None => why(name),
                };
                r.compare(
                    Comparison::new(&key, *source, "SI, rad", ours, *theirs, *tol).because(reason),
                );
            }
            None => r.number(&key, ours),
        }
    }
    for c in &id.fit.costs {
        let (o, i) = (
            &id.structure.outputs[c.output],
            &id.structure.inputs[c.input],
        );
        r.number(&format!("{group}/cost/{o}/{i}"), c.cost);
    }
    r.number(&format!("{group}/cost/average"), id.fit.average_cost);
    Ok(())
}

/// Why our lateral derivative differs from the published one.
pub fn lateral_reason(name: &str) -> String {
    match name {
        "Nr" => "our blade-element yaw damping (the flapping counter-torque) follows our wing \
                 and inertia; it is about 4 times the dissertation's identified value"
            .into(),
        "N_beta_d" => "our differential stroke-plane yaw control follows our vehicle file's \
                       hinge geometry and inertia, which the dissertation only partly states"
            .into(),
        "Lp" => "ours is the bare airframe's roll damping (identified from the wings' total \
                 input); the published value includes the haltere roll loop"
            .into(),
        "Lv" => "the within-stroke simulation's sideslip-to-roll derivative comes out a quarter \
                 of our stroke-averaged one (the lateral modes are where averaging is least \
                 accurate; see haltere floquet), and the published vehicle's is larger still"
            .into(),
        "Lr" | "Nv" | "Np" => "our vehicle is left-right symmetric and hovers level, so the \
                               cross couplings are nearly zero; the published ones come from \
                               its identified coupled model"
            .into(),
        _ => "identified from our vehicle's simulation, whose lateral parameters the \
              dissertation only partly states"
            .into(),
    }
}

/// The flapping counter-torque yaw damping (Hedrick, Cheng & Deng 2009, Science 324:252,
/// eq 1-2): a yaw rate `r` adds `r y` to the stroke speed of each blade element on one
/// half-stroke and subtracts it on the other, so the drag `1/2 rho C_D c (U +- r y)^2` no
/// longer cancels over the stroke. Linearized in `r` and averaged over a stroke of mean
/// flapping rate `|phi_dot|_mean = 4 Phi f` (sinusoidal stroke of half-amplitude `Phi`),
/// both wings together give `N = -2 rho C_D |phi_dot|_mean (sum c y^3 dy) r`, so
/// `N_r = -2 rho C_D 4 Phi f S R^3 rhat_3^3 / I_zz`, with `C_D` at the mid-stroke angle of
/// attack of the pitch program.
///
/// # Errors
/// Stroke or pitch programs for which the closed form does not hold.
pub fn fct_yaw_damping(v: &Vehicle, t: &Trim) -> Result<f64> {
    let programs = v.programs();
    if !matches!(programs.stroke, StrokeProgram::Sinusoid) {
        bail!("the flapping counter-torque closed form assumes a sinusoidal stroke");
    }
    let PitchProgram::Tanh { amplitude_deg, .. } = programs.pitch else {
        bail!("the flapping counter-torque closed form needs the tanh pitch program");
    };
    // Mid-stroke angle of attack of the tanh program (eq 5.3 at sin = 1).
    let alpha = (amplitude_deg.to_radians() * 2.7f64.tanh()).abs();
    let c_d = drag_coefficient(alpha);
    let third_moment: f64 = v
        .blade_elements(200)?
        .iter()
        .map(|e| e.area_m2 * e.r_m.powi(3))
        .sum();
    let c = t.inputs.collective;
    let rho = v.spec.environment.air_density_kg_m3;
    let izz = v.inertia_s[(2, 2)];
    Ok(-2.0 * rho * c_d * 4.0 * c.stroke_amplitude_rad * c.f_hz * third_moment / izz)
}

/// Runs the identification part of chapter 4.
///
/// # Errors
/// Bad published entries, linearization failures.
pub fn run(
    p: &Params,
    doc: &toml::Table,
    r: &mut StudyResult,
    v: &Vehicle,
    avg: &Averager<'_>,
    t: &Trim,
) -> Result<()> {
    let sec = "hover_lateral_haltere_on";
    let lat = identify_lateral(p, v, avg, t, &mut r.notes)?;
    r.number("identification/roll_gain_rad_per_rad_s", lat.roll_gain);
    r.number("trim/f_Hz", t.inputs.collective.f_hz);
    let cr = |name: &str| -> Result<Tolerance> {
        Ok(Tolerance::CramerRao {
            std_percent: cr_entry(doc, sec, "table_4_2", name)?.1,
        })
    };
    let failed = |r: &mut StudyResult, key: &str, source: &str, theirs: f64, e: &anyhow::Error| {
        r.compare(Comparison::not_reproduced(
            key,
            source,
            "",
            theirs,
            format!("identification failed: {e:#}"),
        ));
    };

    // Yaw only (eq 4.13).
    let yaw_pub: BTreeMap<&str, (f64, Tolerance, &str)> = [
        ("Nr", (num(doc, sec, "yaw_N_r")?, cr("Nr")?, "eq 4.13")),
        (
            "N_beta_d",
            (num(doc, sec, "yaw_N_beta_d")?, cr("N_beta_d")?, "eq 4.13"),
        ),
    ]
    .into_iter()
    .collect();
    match &lat.yaw {
        Ok(id) => {
            report_model(
                r,
                "identified/yaw",
                id,
                &lat.start,
                &YAW_FREE,
                &yaw_pub,
                &lateral_reason,
            )?;
            bode_figures(r, id, &[("r", "beta_d")], "yaw only")?;
        }
        Err(e) => failed(r, "identified/yaw/Nr", "eq 4.13", yaw_pub["Nr"].0, e),
    }

    // Roll/sideslip (eq 4.14).
    let roll_model = super::common::model(doc, &format!("{sec}.roll"))?;
    let pick = |row: &str, col: &str| super::common::entry(&roll_model, row, col);
    let roll_pub: BTreeMap<&str, (f64, Tolerance, &str)> = [
        ("Yv", (pick("v", "v")?, cr("Yv")?, "eq 4.14")),
        ("Lv", (pick("p", "v")?, cr("Lv")?, "eq 4.14")),
        ("Lp", (pick("p", "p")?, cr("Lp")?, "eq 4.14")),
        ("L_Phi_d", (pick("p", "Phi_d")?, cr("L_Phi_d")?, "eq 4.14")),
        (
            "Y_Phi_d",
            (pick("v", "Phi_d")?, Tolerance::rel(0.10), "eq 4.14"),
        ),
    ]
    .into_iter()
    .collect();
    match &lat.roll {
        Ok(id) => {
            report_model(
                r,
                "identified/roll",
                id,
                &lat.start,
                &ROLL_FREE,
                &roll_pub,
                &lateral_reason,
            )?;
            bode_figures(
                r,
                id,
                &[("p", "Phi_d"), ("phi", "Phi_d"), ("v", "Phi_d")],
                "roll/sideslip",
            )?;
        }
        Err(e) => failed(r, "identified/roll/Lp", "eq 4.14", roll_pub["Lp"].0, e),
    }

    // Coupled (eq 4.15, Table 4.2).
    let coupled_model = super::common::model(doc, sec)?;
    let mut coupled_pub: BTreeMap<&str, (f64, Tolerance, &str)> = BTreeMap::new();
    for (name, ..) in TABLE_4_2 {
        coupled_pub.insert(
            name,
            (
                cr_entry(doc, sec, "table_4_2", name)?.0,
                cr(name)?,
                "Table 4.2",
            ),
        );
    }
    for (name, row, col) in CROSS {
        coupled_pub.insert(
            name,
            (
                super::common::entry(&coupled_model, row, col)?,
                Tolerance::rel(0.10),
                "eq 4.15",
            ),
        );
    }
    let printed = poles(doc, sec, "decoupled_poles")?;
    match &lat.coupled {
        Ok(id) => {
            report_model(
                r,
                "identified/coupled",
                id,
                &lat.start,
                &coupled_free(),
                &coupled_pub,
                &lateral_reason,
            )?;
            r.notes.push(format!(
                "Coupled lateral model (eq 4.15): structure reduction dropped {}.",
                if id.dropped.is_empty() {
                    "no cross term".to_string()
                } else {
                    id.dropped.join(", ")
                }
            ));
            let super::ident::PoleCloud {
                nominal,
                cloud,
                fraction_kept: kept,
            } = pole_cloud(id, &coupled_free(), p.monte_carlo_samples, p.seed)?;
            r.number(
                "identified/coupled/monte_carlo_fraction_structure_kept",
                kept,
            );
            for (k, z) in nominal.iter().enumerate() {
                r.number(&format!("identified/coupled/poles/{k}/re"), z.re);
                r.number(&format!("identified/coupled/poles/{k}/im"), z.im);
            }
            r.compare_poles(
                PoleComparison::new(
                    "poles/identified_coupled",
                    "eq 4.16",
                    &nominal,
                    &printed,
                    0.10,
                )
                .because(
                    "ours is the bare airframe (identified from the wings' total input), with \
                     the unstable roll-sideslip oscillation of our linearization; the \
                     published model includes the haltere roll loop, which makes it stable",
                ),
            );
            r.figure(
                "identified-poles",
                "Fig 4.8-4.9 style: poles of our identified coupled lateral model with a Monte \
                 Carlo cloud at its Cramer-Rao deviations, and the published poles (eq 4.16).",
                pole_map(
                    "Identified hover lateral poles",
                    vec![
                        Series::new(
                            &format!(
                                "{} draws at the identified CR deviations",
                                p.monte_carlo_samples
                            ),
                            cloud,
                            Mark::Dot,
                        ),
                        pole_series(
                            "ours, identified (eq 4.15 structure)",
                            &nominal,
                            Mark::Cross,
                        ),
                        pole_series("published (eq 4.16)", &printed, Mark::Circle),
                    ],
                )?,
            );
        }
        Err(e) => failed(
            r,
            "identified/coupled/Lp",
            "Table 4.2",
            coupled_pub["Lp"].0,
            e,
        ),
    }

    // Flapping counter-torque (Hedrick et al. 2009).
    match fct_yaw_damping(v, t) {
        Ok(n_r) => r.compare(
            Comparison::new(
                "fct/N_r",
                "sec 4.3 (Hedrick et al. 2009)",
                "1/s",
                n_r,
                num(doc, sec, "fct_model_N_r")?,
                Tolerance::rel(0.10),
            )
            .because(
                "closed form on our wing (third moment of area, C_D at the mid-stroke angle) \
                 and our I_zz at our trimmed f0 = 251 Hz; the dissertation's inputs to it are \
                 not printed",
            ),
        ),
        Err(e) => r.compare(Comparison::not_reproduced(
            "fct/N_r",
            "sec 4.3 (Hedrick et al. 2009)",
            "1/s",
            num(doc, sec, "fct_model_N_r")?,
            format!("{e:#}"),
        )),
    }
    Ok(())
}

/// Bode magnitude/phase/coherence figures of the pairs.
pub fn bode_figures(
    r: &mut StudyResult,
    id: &Identified,
    pairs: &[(&str, &str)],
    what: &str,
) -> Result<()> {
    for (o, i) in pairs {
        let [m, ph, c] = bode(id, o, i, &format!("{o}/{i}, {what}"))?;
        let stem = format!("bode-{}-{o}-{i}", what.replace([' ', '/'], "-"));
        r.figure(
            &format!("{stem}-magnitude"),
            &format!("{o}/{i} magnitude ({what} model): composite measured response against the identified model."),
            m,
        );
        r.figure(
            &format!("{stem}-phase"),
            &format!("{o}/{i} phase ({what} model)."),
            ph,
        );
        r.figure(
            &format!("{stem}-coherence"),
            &format!("{o}/{i} partial coherence ({what} model)."),
            c,
        );
    }
    Ok(())
}

/// The oscillatory pole (largest imaginary part) and the real pole nearest `yaw` of a set.
fn osc_and_yaw(p: &[Complex64], yaw: f64) -> Option<(Complex64, f64)> {
    let osc = p.iter().copied().max_by(|a, b| a.im.total_cmp(&b.im))?;
    let y = p
        .iter()
        .filter(|z| z.im.abs() <= 1e-9 * z.norm())
        .map(|z| z.re)
        .min_by(|a, b| (a - yaw).abs().total_cmp(&(b - yaw).abs()))?;
    Some((osc, y))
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
    favg: &Averager<'_>,
    ft: &Trim,
) -> Result<()> {
    let male = Vehicle::load(&p.vehicle)?;
    let mavg = Averager::new(&male, super::common::settings(p))?;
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
    let fe = eig(&fid.fit.model)?;
    let me = eig(&mid.fit.model)?;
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
