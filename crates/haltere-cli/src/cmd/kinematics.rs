//! `haltere kinematics fit`: wingbeat segmentation, time-synchronous averaging and fits of
//! the kinematic programs to digitized angles, printed, and written with `--toml` as the
//! `[kinematics]` table of a vehicle file.

use std::f64::consts::PI;
use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use clap::Subcommand;
use haltere_digitize::curve_fit::{Fit, Program, ProgramKind, fit};
use haltere_digitize::pipeline::read_angles_csv;
use haltere_digitize::tsa::{average, downward_crossings};
use haltere_flight::kinematics::{PitchProgram, Programs, StrokeProgram};
use haltere_flight::vehicle::{KinematicsSpec, Vehicle, VehicleFile};
use serde::Serialize;

/// Arguments of `haltere kinematics`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    sub: Sub,
}

#[derive(Subcommand)]
enum Sub {
    /// Average wingbeats and fit kinematic programs to an angles CSV.
    Fit(FitArgs),
}

#[derive(clap::Args)]
struct FitArgs {
    /// Angles CSV written by `haltere digitize`.
    #[arg(long)]
    angles: PathBuf,
    /// Program for stroke (sinusoid, eq2.2) or pitch (tanh, eq2.3); the other angle keeps
    /// its default (stroke eq2.2, pitch tanh). Deviation is fitted with a sinusoid.
    #[arg(long)]
    program: Option<String>,
    /// Phase bins per wingbeat.
    #[arg(long, default_value_t = 64)]
    bins: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    /// Also write the fitted kinematics as a vehicle file's `[kinematics]` table here.
    #[arg(long)]
    toml: Option<PathBuf>,
    /// Vehicle (embedded name or path) whose allowed ranges the `--toml` block must meet
    /// and which supplies what the angles cannot measure (the stroke-plane inclination).
    #[arg(long, default_value = "drosophila-male")]
    vehicle: String,
    /// Wing whose fits go into the `--toml` block (a vehicle's nominal kinematics are
    /// symmetric): right or left.
    #[arg(long, value_enum, default_value_t = Wing::Right)]
    wing: Wing,
    /// Overwrite the `--toml` file if it exists.
    #[arg(long)]
    force: bool,
}

/// A wing, in the order of the digitizer's angle columns.
#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum Wing {
    Right,
    Left,
}

#[derive(Serialize)]
struct AngleFit {
    angle: &'static str,
    fit: Fit,
    parameters: Vec<&'static str>,
}

#[derive(Serialize)]
struct WingFits {
    wing: &'static str,
    fits: Vec<AngleFit>,
}

#[derive(Serialize)]
struct Block {
    freq_hz: f64,
    beats: usize,
    wings: Vec<WingFits>,
}

/// Runs `haltere kinematics`.
pub fn run(args: &Args) -> Result<()> {
    let Sub::Fit(a) = &args.sub;
    let text = std::fs::read_to_string(&a.angles)
        .with_context(|| format!("reading {}", a.angles.display()))?;
    let rec = read_angles_csv(&text)?;
    if rec.len() < 8 {
        bail!(
            "{} has {} frames; need several wingbeats",
            a.angles.display(),
            rec.len()
        );
    }
    let (mut stroke_kind, mut pitch_kind) = (ProgramKind::Eq22, ProgramKind::Tanh);
    if let Some(p) = &a.program {
        match ProgramKind::parse(p)? {
            k @ (ProgramKind::Sinusoid | ProgramKind::Eq22) => stroke_kind = k,
            k => pitch_kind = k,
        }
    }
    let t: Vec<f64> = rec.iter().map(|r| r.t_s).collect();
    let mut wings = Vec::new();
    let mut freq = 0.0;
    let mut beats = 0;
    for (k, name) in ["right", "left"].into_iter().enumerate() {
        let stroke: Vec<f64> = rec.iter().map(|r| r.wings[k].stroke_rad).collect();
        let dev: Vec<f64> = rec.iter().map(|r| r.wings[k].deviation_rad).collect();
        let pitch: Vec<f64> = rec.iter().map(|r| r.wings[k].pitch_rad).collect();
        let cuts = downward_crossings(&t, &stroke)?;
        let mut fits = Vec::new();
        for (angle, y, kind) in [
            ("stroke", &stroke, stroke_kind),
            ("deviation", &dev, ProgramKind::Sinusoid),
            ("pitch", &pitch, pitch_kind),
        ] {
            let avg = average(&t, y, &cuts, a.bins)?;
            freq = avg.freq_hz;
            beats = avg.beats;
            let f = fit(kind, &avg.absolute_phase_rad(), &avg.mean)?;
            fits.push(AngleFit {
                angle,
                fit: f,
                parameters: kind.names().to_vec(),
            });
        }
        wings.push(WingFits { wing: name, fits });
    }
    let block = Block {
        freq_hz: freq,
        beats,
        wings,
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&block)?);
    } else {
        println!(
            "wingbeat frequency {:.2} Hz over {} beats",
            block.freq_hz, block.beats
        );
        for w in &block.wings {
            for f in &w.fits {
                println!(
                    "{} {}: {:?}  R^2 = {:.4}",
                    w.wing,
                    f.angle,
                    f.fit.program.kind(),
                    f.fit.r_squared
                );
                for ((n, v), s) in f
                    .parameters
                    .iter()
                    .zip(f.fit.program.params())
                    .zip(&f.fit.std_errors)
                {
                    println!("    {n:<14} {v:12.5} +- {s:.5}");
                }
            }
        }
    }
    // after the fits are shown, so that an out-of-range fit is seen along with the error
    if let Some(path) = &a.toml {
        let k = a.wing as usize;
        let base = Vehicle::load(&a.vehicle)?;
        let [stroke, _, pitch] = [0, 1, 2].map(|i| &block.wings[k].fits[i].fit);
        let text = vehicle_block(&base.spec, block.freq_hz, stroke, pitch)
            .with_context(|| format!("{:?} wing fits as kinematics of {}", a.wing, base.source))?;
        crate::output::write_new_file(path, &text, a.force)?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// Wraps an angle to (-180, 180] deg.
fn wrap_deg(x_rad: f64) -> f64 {
    let d = x_rad.to_degrees().rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

/// The fitted stroke and pitch programs as a vehicle's kinematics, on the vehicle's time
/// origin (stroke phase zero: the vehicle's stroke is `Phi cos(2 pi f t) + phi_off`, or
/// eq 2.2 with `psi1 = 0`). The fitted program at time t equals the vehicle's at
/// `t + phase / (2 pi f)`, so every pitch phase is moved by minus the stroke phase
/// (and eq 2.2's psi2, which runs at half the rate, by minus half of it). A negative
/// amplitude is made positive by a half turn of phase. The digitizer's pitch is the wing
/// plane's angle to the stroke plane about the span in the frames of MODEL.md sec 2, taken
/// as the vehicle's geometric pitch `alpha_g` with the same sign; its fitted offset is the
/// pitch asymmetry `u_d` (tanh program) or the offset `d` (eq 2.3). The vehicle's tanh
/// program fixes the sharpness at 2.7, so a fitted sharpness is dropped (and noted).
/// `base` supplies the stroke-plane inclination, which the angles cannot measure (they are
/// in the stroke-plane frame).
fn kinematics_from_fits(
    base: &KinematicsSpec,
    freq_hz: f64,
    stroke: &Program,
    pitch: &Program,
) -> Result<KinematicsSpec> {
    // parameters in the order of ProgramKind::names
    let q = stroke.params();
    let half_turn = |amplitude: f64| if amplitude < 0.0 { PI } else { 0.0 };
    let (amp, shift, offset, stroke_prog) = match stroke.kind() {
        // amplitude, phase, offset
        ProgramKind::Sinusoid => (
            q[0].abs(),
            q[1] + half_turn(q[0]),
            q[2],
            StrokeProgram::Sinusoid,
        ),
        // amplitude, phase1, stretch, phase2, offset
        ProgramKind::Eq22 => {
            let ph = q[1] + half_turn(q[0]);
            let prog = StrokeProgram::Stretched {
                psi1_deg: 0.0,
                d: q[2],
                psi2_deg: wrap_deg(q[3] - 0.5 * ph),
            };
            (q[0].abs(), ph, q[4], prog)
        }
        other => bail!(
            "a stroke fitted with the {other:?} program has no vehicle form (sinusoid or eq2.2)"
        ),
    };
    let (asym, pitch_prog) = match *pitch {
        Program::Tanh {
            amplitude_rad,
            phase_rad,
            offset_rad,
            ..
        } => {
            let ph = phase_rad + if amplitude_rad < 0.0 { PI } else { 0.0 };
            (
                offset_rad.to_degrees(),
                PitchProgram::Tanh {
                    amplitude_deg: amplitude_rad.abs().to_degrees(),
                    phase_deg: wrap_deg(ph - shift),
                },
            )
        }
        Program::Eq23 { .. } => {
            // parameters in the order of ProgramKind::names: A1, b1, psi_e, psi, A2, b2,
            // psi_c, offset
            let q = pitch.params();
            (
                0.0,
                PitchProgram::Combined {
                    a1_deg: q[0].to_degrees(),
                    b1: q[1],
                    psi_e_deg: wrap_deg(q[2] - shift),
                    psi_deg: wrap_deg(q[3]),
                    a2_deg: q[4].to_degrees(),
                    b2: q[5],
                    psi_c_deg: wrap_deg(q[6] - shift),
                    d_deg: q[7].to_degrees(),
                },
            )
        }
        other => bail!(
            "a pitch fitted with the {:?} program has no vehicle form (tanh or eq2.3)",
            other.kind()
        ),
    };
    Ok(KinematicsSpec {
        frequency_hz: freq_hz,
        stroke_amplitude_deg: amp.to_degrees(),
        stroke_plane_deg: base.stroke_plane_deg,
        stroke_offset_deg: offset.to_degrees(),
        pitch_asymmetry_deg: asym,
        programs: Programs {
            stroke: stroke_prog,
            pitch: pitch_prog,
        },
    })
}

/// The `[kinematics]` table text for the fits, checked against `base`'s loader (every
/// range the flight model allows): a value out of range is an error naming key, value and
/// range, never written.
fn vehicle_block(base: &VehicleFile, freq_hz: f64, stroke: &Fit, pitch: &Fit) -> Result<String> {
    let spec = kinematics_from_fits(&base.kinematics, freq_hz, &stroke.program, &pitch.program)?;
    let mut check = base.clone();
    check.kinematics = spec.clone();
    Vehicle::from_spec(check, &base.name)
        .map_err(|e| anyhow!("the fitted kinematics are outside what the vehicle allows: {e}"))?;
    #[derive(serde::Serialize)]
    struct Table {
        kinematics: KinematicsSpec,
    }
    let body = toml::to_string(&Table { kinematics: spec })?;
    let mut text = format!(
        "# Fitted by `haltere kinematics fit` (time-synchronous average of the digitized\n\
         # angles): stroke {:?} (R^2 = {:.4}), pitch {:?} (R^2 = {:.4}). Time origin at the\n\
         # stroke phase zero. stroke_plane_deg is {}'s: the angles are measured in the\n\
         # stroke-plane frame and cannot give it.\n",
        stroke.program.kind(),
        stroke.r_squared,
        pitch.program.kind(),
        pitch.r_squared,
        base.name,
    );
    if let Program::Tanh { sharpness, .. } = pitch.program {
        text.push_str(&format!(
            "# The fitted tanh sharpness b = {sharpness:.4}; the vehicle's tanh program fixes \
             b = 2.7.\n"
        ));
    }
    text.push_str(&body);
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use haltere_flight::vehicle::EMBEDDED;

    fn fit_of(program: Program) -> Fit {
        let n = program.params().len();
        Fit {
            program,
            r_squared: 0.99,
            std_errors: vec![0.0; n],
            rms: 0.01,
        }
    }

    /// Replaces the `[kinematics]` table of an embedded vehicle's text by `block`.
    fn with_block(vehicle_text: &str, block: &str) -> String {
        let start = vehicle_text
            .find("[kinematics]")
            .expect("has a kinematics table");
        let end = vehicle_text[start + 1..]
            .find("\n[")
            .map_or(vehicle_text.len(), |i| start + 2 + i);
        format!(
            "{}{block}\n{}",
            &vehicle_text[..start],
            &vehicle_text[end..]
        )
    }

    /// The written block, pasted into a vehicle file, loads through the flight crate's
    /// loader, and the loaded programs reproduce the fitted curves on the shifted time
    /// origin (fitted value at t = vehicle value at t + phase / (2 pi f)) to round-off,
    /// for the sinusoid + tanh and the eq 2.2 + eq 2.3 pairs, with a negative fitted
    /// amplitude among them.
    #[test]
    fn block_round_trips_through_the_vehicle_loader() {
        let (name, text) = EMBEDDED[0];
        let base = Vehicle::load(name).expect("embedded");
        let f = 180.0;
        let cases = [
            (
                Program::Sinusoid {
                    amplitude_rad: -1.2,
                    phase_rad: 0.4,
                    offset_rad: 0.05,
                },
                Program::Tanh {
                    amplitude_rad: 0.7,
                    sharpness: 2.7,
                    phase_rad: 1.1,
                    offset_rad: -0.03,
                },
                0.4 + PI,
            ),
            (
                Program::Eq22 {
                    amplitude_rad: 1.1,
                    phase1_rad: -0.3,
                    stretch: 0.4,
                    phase2_rad: 0.9,
                    offset_rad: 0.1,
                },
                Program::Eq23 {
                    a1_rad: 0.5,
                    b1: 2.0,
                    psi_e_rad: 0.3,
                    psi_rad: -0.6,
                    a2_rad: 0.4,
                    b2: 3.0,
                    psi_c_rad: 1.2,
                    offset_rad: 0.02,
                },
                -0.3,
            ),
        ];
        for (stroke, pitch, phase) in cases {
            let block = vehicle_block(&base.spec, f, &fit_of(stroke), &fit_of(pitch))
                .expect("within range");
            let v = Vehicle::from_toml_str(&with_block(text, &block), "test")
                .unwrap_or_else(|e| panic!("{e}\n{block}"));
            let (progs, inp) = (v.programs(), v.nominal_inputs().right());
            assert_eq!(inp.f_hz, f);
            let dt = phase / (2.0 * PI * f);
            for k in 0..40 {
                let t = k as f64 / (40.0 * f);
                let s = progs.wing_state(&inp, t + dt);
                assert!((s.phi - stroke.eval(f, t)).abs() < 1e-12, "stroke at {t}");
                assert!((s.alpha_g - pitch.eval(f, t)).abs() < 1e-12, "pitch at {t}");
            }
            assert_eq!(
                v.spec.kinematics.stroke_plane_deg,
                base.spec.kinematics.stroke_plane_deg
            );
        }
    }

    /// Fits outside the vehicle's ranges are errors naming the key and the range, and
    /// nothing is produced: a 95 deg stroke amplitude (allowed (0, 90]) and a tanh pitch
    /// amplitude of 100 deg (allowed [0, 90]).
    #[test]
    fn out_of_range_fits_are_reported() {
        let base = Vehicle::load(EMBEDDED[0].0).expect("embedded");
        let ok_pitch = Program::Tanh {
            amplitude_rad: 0.7,
            sharpness: 2.7,
            phase_rad: 0.0,
            offset_rad: 0.0,
        };
        let e = vehicle_block(
            &base.spec,
            200.0,
            &fit_of(Program::Sinusoid {
                amplitude_rad: 95f64.to_radians(),
                phase_rad: 0.0,
                offset_rad: 0.0,
            }),
            &fit_of(ok_pitch),
        )
        .expect_err("amplitude beyond 90 deg")
        .to_string();
        assert!(
            e.contains("kinematics.stroke_amplitude_deg") && e.contains("(0, 90]"),
            "{e}"
        );
        let e = vehicle_block(
            &base.spec,
            200.0,
            &fit_of(Program::Sinusoid {
                amplitude_rad: 1.0,
                phase_rad: 0.0,
                offset_rad: 0.0,
            }),
            &fit_of(Program::Tanh {
                amplitude_rad: 100f64.to_radians(),
                sharpness: 2.7,
                phase_rad: 0.0,
                offset_rad: 0.0,
            }),
        )
        .expect_err("pitch amplitude beyond 90 deg")
        .to_string();
        assert!(
            e.contains("kinematics.pitch.amplitude_deg") && e.contains("[0, 90]"),
            "{e}"
        );
    }
}
