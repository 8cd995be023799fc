//! Vehicles: morphology, planform, inertia, hinge geometry and nominal kinematics, read from
//! TOML files whose every value carries its source in a comment.
//!
//! Three vehicles are embedded in the binary (`drosophila-male`, `drosophila-female`,
//! `calliphora`); any other file can be given by path.

use std::path::Path;

use nalgebra::{DMatrix, Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::FlightError;
use crate::kinematics::{Inputs, Programs, WingInputs};

/// The embedded vehicle files, by name.
pub const EMBEDDED: [(&str, &str); 3] = [
    (
        "drosophila-male",
        include_str!("../../../vehicles/drosophila-male.toml"),
    ),
    (
        "drosophila-female",
        include_str!("../../../vehicles/drosophila-female.toml"),
    ),
    (
        "calliphora",
        include_str!("../../../vehicles/calliphora.toml"),
    ),
];

/// A vehicle file as written (all angles in degrees, SI otherwise).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleFile {
    /// Short name.
    pub name: String,
    /// One line saying what the vehicle is.
    pub description: String,
    /// Mass and inertia.
    pub body: BodySpec,
    /// Wing hinge position relative to the centre of mass.
    pub hinge: HingeSpec,
    /// Wing size and planform.
    pub wing: WingSpec,
    /// Air and gravity.
    pub environment: EnvironmentSpec,
    /// Nominal (reference) kinematics.
    pub kinematics: KinematicsSpec,
    /// Haltere rate-feedback parameters.
    pub haltere: HaltereSpec,
    /// Which inputs trim uses.
    #[serde(default)]
    pub trim: TrimSpec,
}

/// Mass and inertia of the body (wing mass neglected, MODEL sec 4).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Body mass, kg.
    pub mass_kg: f64,
    /// Inertia about the morphological body axes (x along the body), kg m^2.
    pub inertia_xx_kg_m2: f64,
    /// Inertia about the body y axis, kg m^2.
    pub inertia_yy_kg_m2: f64,
    /// Inertia about the body z axis, kg m^2.
    pub inertia_zz_kg_m2: f64,
    /// Product of inertia `I_xz` in body axes, kg m^2.
    #[serde(default)]
    pub inertia_xz_kg_m2: f64,
    /// Body hovering angle `chi`: the pitch from the morphological axis to the stability
    /// axes (Fig 3.1), deg. The inertia tensor is rotated into S by it.
    pub hovering_angle_deg: f64,
}

/// Hinge (thorax) position relative to the centre of mass, in S (x forward, z down).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HingeSpec {
    /// `dx`, m (positive: hinge ahead of the centre of mass).
    pub dx_m: f64,
    /// `dz`, m (negative: hinge above the centre of mass).
    pub dz_m: f64,
    /// Lateral offset of each hinge from the symmetry plane, m.
    pub lateral_m: f64,
}

/// Wing size and planform.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WingSpec {
    /// Wing length `R` (hinge to tip), m.
    pub length_m: f64,
    /// Area of one wing `S`, m^2.
    pub area_m2: f64,
    /// Non-dimensional radius of the first moment of area (Ellington 1984c).
    pub r1_hat: f64,
    /// Non-dimensional radius of the second moment of area (Ellington 1984c).
    pub r2_hat: f64,
}

/// Air density and gravity.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSpec {
    /// Air density, kg/m^3.
    pub air_density_kg_m3: f64,
    /// Gravitational acceleration, m/s^2.
    pub gravity_m_s2: f64,
}

/// Nominal kinematics: the programs and the reference inputs (degrees in the file).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KinematicsSpec {
    /// Flapping frequency, Hz.
    pub frequency_hz: f64,
    /// Stroke amplitude `Phi`, deg.
    pub stroke_amplitude_deg: f64,
    /// Stroke-plane inclination `beta`, deg.
    pub stroke_plane_deg: f64,
    /// Stroke offset `phi_off`, deg.
    pub stroke_offset_deg: f64,
    /// Pitch asymmetry `u_d`, deg.
    #[serde(default)]
    pub pitch_asymmetry_deg: f64,
    /// Stroke and pitch programs.
    #[serde(flatten)]
    pub programs: Programs,
}

/// Haltere rate-feedback parameters (MODEL sec 6).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HaltereSpec {
    /// Static pitch-rate gain to the stroke offset, rad per rad/s (eq 6.3).
    pub pitch_rate_to_stroke_offset: f64,
    /// Static pitch-rate gain to the stroke plane, rad per rad/s.
    #[serde(default)]
    pub pitch_rate_to_stroke_plane: f64,
    /// Static roll-rate gain to the differential amplitude, rad per rad/s.
    #[serde(default)]
    pub roll_rate_to_differential_amplitude: f64,
    /// Static yaw-rate gain to the differential stroke plane, rad per rad/s.
    #[serde(default)]
    pub yaw_rate_to_differential_stroke_plane: f64,
    /// Low corner of the haltere band-pass, Hz.
    pub band_low_hz: f64,
    /// High corner of the haltere band-pass, Hz. The filter runs at the stroke rate, so the
    /// corner must lie below half the nominal flapping frequency.
    pub band_high_hz: f64,
    /// Number of first-order sections at each corner of the band-pass (1 to 4).
    pub filter_order: u32,
}

/// Which collective input balances heave, and which balances pitch.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrimSpec {
    /// Input solved for the vertical force balance.
    #[serde(default)]
    pub heave: HeaveInput,
    /// Input solved for the pitch moment balance.
    #[serde(default)]
    pub pitch: PitchInput,
}

/// The input that meets the vertical force balance.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeaveInput {
    /// Flapping frequency `f`.
    #[default]
    Frequency,
    /// Stroke amplitude `Phi`.
    Amplitude,
}

/// The input that meets the pitch moment balance.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PitchInput {
    /// Stroke offset `phi_off` (stroke plane held at its nominal value).
    #[default]
    StrokeOffset,
    /// Stroke plane `beta` (stroke offset held at its nominal value).
    StrokePlane,
}

/// A blade element: a spanwise station of one wing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BladeElement {
    /// Distance from the hinge along the span, m.
    pub r_m: f64,
    /// The element's share of the wing area, `c(r) dr`, m^2.
    pub area_m2: f64,
}

/// A validated vehicle, ready for the physics.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// Where it came from (embedded name or file path).
    pub source: String,
    /// The file contents as parsed.
    pub spec: VehicleFile,
    /// Inertia tensor in the stability frame S, kg m^2.
    pub inertia_s: Matrix3<f64>,
    /// Its inverse.
    pub inertia_s_inv: Matrix3<f64>,
}

fn range_err(path: &str, key: &str, value: f64, allowed: &str) -> FlightError {
    FlightError::OutOfRange {
        path: path.to_string(),
        key: key.to_string(),
        value,
        allowed: allowed.to_string(),
    }
}

/// Checks `lo < value < hi` (open bounds) or `lo <= value <= hi` (closed); finite always.
fn check(
    path: &str,
    key: &str,
    value: f64,
    lo: f64,
    hi: f64,
    closed: bool,
) -> Result<(), FlightError> {
    let ok = value.is_finite()
        && if closed {
            value >= lo && value <= hi
        } else {
            value > lo && value < hi
        };
    if ok {
        return Ok(());
    }
    let (l, r) = if closed { ('[', ']') } else { ('(', ')') };
    let fmt = |x: f64| {
        if x.is_infinite() {
            if x > 0.0 { "inf".into() } else { "-inf".into() }
        } else {
            format!("{x}")
        }
    };
    Err(range_err(
        path,
        key,
        value,
        &format!("must be in {l}{}, {}{r}", fmt(lo), fmt(hi)),
    ))
}

impl Vehicle {
    /// The embedded vehicle of this name, or the vehicle file at this path.
    ///
    /// # Errors
    /// [`FlightError::UnknownVehicle`] when neither exists; read, parse and range errors
    /// otherwise.
    pub fn load(name_or_path: &str) -> Result<Self, FlightError> {
        if let Some((name, text)) = EMBEDDED.iter().find(|(n, _)| *n == name_or_path) {
            return Self::from_toml_str(text, name);
        }
        let path = Path::new(name_or_path);
        if path.exists() {
            return Self::from_file(path);
        }
        Err(FlightError::UnknownVehicle {
            name: name_or_path.to_string(),
            embedded: EMBEDDED.map(|(n, _)| n).join(", "),
        })
    }

    /// Reads and validates a vehicle file.
    ///
    /// # Errors
    /// [`FlightError::Io`], [`FlightError::Parse`] (naming the key), [`FlightError::OutOfRange`].
    pub fn from_file(path: &Path) -> Result<Self, FlightError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| FlightError::Io {
            path: shown.clone(),
            source,
        })?;
        Self::from_toml_str(&text, &shown)
    }

    /// Parses and validates vehicle TOML; `source` names it in errors.
    ///
    /// # Errors
    /// [`FlightError::Parse`] for syntax errors and unknown or missing keys,
    /// [`FlightError::OutOfRange`] for non-physical values.
    pub fn from_toml_str(text: &str, source: &str) -> Result<Self, FlightError> {
        let spec: VehicleFile = toml::from_str(text).map_err(|e| FlightError::Parse {
            path: source.to_string(),
            message: e.to_string().trim_end().replace('\n', " | "),
        })?;
        Self::from_spec(spec, source)
    }

    /// Validates a parsed vehicle.
    ///
    /// # Errors
    /// [`FlightError::OutOfRange`] naming the first non-physical value.
    pub fn from_spec(spec: VehicleFile, source: &str) -> Result<Self, FlightError> {
        let p = source;
        let inf = f64::INFINITY;
        let b = &spec.body;
        check(p, "body.mass_kg", b.mass_kg, 0.0, inf, false)?;
        check(
            p,
            "body.inertia_xx_kg_m2",
            b.inertia_xx_kg_m2,
            0.0,
            inf,
            false,
        )?;
        check(
            p,
            "body.inertia_yy_kg_m2",
            b.inertia_yy_kg_m2,
            0.0,
            inf,
            false,
        )?;
        check(
            p,
            "body.inertia_zz_kg_m2",
            b.inertia_zz_kg_m2,
            0.0,
            inf,
            false,
        )?;
        check(
            p,
            "body.inertia_xz_kg_m2",
            b.inertia_xz_kg_m2,
            -inf,
            inf,
            false,
        )?;
        check(
            p,
            "body.hovering_angle_deg",
            b.hovering_angle_deg,
            -180.0,
            180.0,
            true,
        )?;
        let h = &spec.hinge;
        let w = &spec.wing;
        check(p, "wing.length_m", w.length_m, 0.0, inf, false)?;
        check(p, "wing.area_m2", w.area_m2, 0.0, inf, false)?;
        let lim = 10.0 * w.length_m;
        let allowed = format!("must be finite and within 10 wing lengths ({lim} m)");
        for (key, v) in [("hinge.dx_m", h.dx_m), ("hinge.dz_m", h.dz_m)] {
            if !v.is_finite() || v.abs() > lim {
                return Err(range_err(p, key, v, &allowed));
            }
        }
        check(p, "hinge.lateral_m", h.lateral_m, 0.0, lim, true)?;
        check(p, "wing.r1_hat", w.r1_hat, 0.0, 1.0, false)?;
        check(p, "wing.r2_hat", w.r2_hat, 0.0, 1.0, false)?;
        // A chord distribution on [0, 1] has r1 < r2 < sqrt(r1) (Jensen and r^2 <= r); only
        // then does Ellington's beta distribution exist.
        check(p, "wing.r2_hat", w.r2_hat, w.r1_hat, w.r1_hat.sqrt(), false).map_err(|_| {
            range_err(
                p,
                "wing.r2_hat",
                w.r2_hat,
                &format!(
                    "must lie between r1_hat = {} and sqrt(r1_hat) = {:.4} for a chord \
                     distribution on the span",
                    w.r1_hat,
                    w.r1_hat.sqrt()
                ),
            )
        })?;
        let e = &spec.environment;
        check(
            p,
            "environment.air_density_kg_m3",
            e.air_density_kg_m3,
            0.0,
            inf,
            false,
        )?;
        check(
            p,
            "environment.gravity_m_s2",
            e.gravity_m_s2,
            0.0,
            inf,
            false,
        )?;
        let k = &spec.kinematics;
        check(
            p,
            "kinematics.frequency_hz",
            k.frequency_hz,
            0.0,
            inf,
            false,
        )?;
        let amp = k.stroke_amplitude_deg;
        if !(amp.is_finite() && amp > 0.0 && amp <= 90.0) {
            return Err(range_err(
                p,
                "kinematics.stroke_amplitude_deg",
                amp,
                "must be in (0, 90] deg (a stroke of 2 Phi beyond 180 deg would sweep the \
                 wings through each other)",
            ));
        }
        check(
            p,
            "kinematics.stroke_plane_deg",
            k.stroke_plane_deg,
            -90.0,
            90.0,
            true,
        )?;
        check(
            p,
            "kinematics.stroke_offset_deg",
            k.stroke_offset_deg,
            -90.0,
            90.0,
            true,
        )?;
        check(
            p,
            "kinematics.pitch_asymmetry_deg",
            k.pitch_asymmetry_deg,
            -45.0,
            45.0,
            true,
        )?;
        match k.programs.pitch {
            crate::kinematics::PitchProgram::Tanh {
                amplitude_deg,
                phase_deg,
            } => {
                check(
                    p,
                    "kinematics.pitch.amplitude_deg",
                    amplitude_deg,
                    0.0,
                    90.0,
                    true,
                )?;
                check(
                    p,
                    "kinematics.pitch.phase_deg",
                    phase_deg,
                    -360.0,
                    360.0,
                    true,
                )?;
            }
            crate::kinematics::PitchProgram::Combined {
                a1_deg,
                b1,
                psi_e_deg,
                psi_deg,
                a2_deg,
                b2,
                psi_c_deg,
                d_deg,
            } => {
                for (key, v) in [
                    ("kinematics.pitch.a1_deg", a1_deg),
                    ("kinematics.pitch.a2_deg", a2_deg),
                    ("kinematics.pitch.d_deg", d_deg),
                ] {
                    check(p, key, v, -180.0, 180.0, true)?;
                }
                for (key, v) in [("kinematics.pitch.b1", b1), ("kinematics.pitch.b2", b2)] {
                    check(p, key, v, 0.0, 100.0, true)?;
                }
                for (key, v) in [
                    ("kinematics.pitch.psi_e_deg", psi_e_deg),
                    ("kinematics.pitch.psi_deg", psi_deg),
                    ("kinematics.pitch.psi_c_deg", psi_c_deg),
                ] {
                    check(p, key, v, -360.0, 360.0, true)?;
                }
            }
        }
        if let crate::kinematics::StrokeProgram::Stretched {
            psi1_deg,
            d,
            psi2_deg,
        } = k.programs.stroke
        {
            check(p, "kinematics.stroke.d", d, -1.0, 10.0, true)?;
            check(
                p,
                "kinematics.stroke.psi1_deg",
                psi1_deg,
                -360.0,
                360.0,
                true,
            )?;
            check(
                p,
                "kinematics.stroke.psi2_deg",
                psi2_deg,
                -360.0,
                360.0,
                true,
            )?;
        }
        let hs = &spec.haltere;
        for (key, v) in [
            (
                "haltere.pitch_rate_to_stroke_offset",
                hs.pitch_rate_to_stroke_offset,
            ),
            (
                "haltere.pitch_rate_to_stroke_plane",
                hs.pitch_rate_to_stroke_plane,
            ),
            (
                "haltere.roll_rate_to_differential_amplitude",
                hs.roll_rate_to_differential_amplitude,
            ),
            (
                "haltere.yaw_rate_to_differential_stroke_plane",
                hs.yaw_rate_to_differential_stroke_plane,
            ),
        ] {
            check(p, key, v, -1.0, 1.0, true)?;
        }
        check(p, "haltere.band_low_hz", hs.band_low_hz, 0.0, inf, true)?;
        check(
            p,
            "haltere.band_high_hz",
            hs.band_high_hz,
            hs.band_low_hz,
            0.5 * k.frequency_hz,
            false,
        )?;
        check(
            p,
            "haltere.filter_order",
            f64::from(hs.filter_order),
            1.0,
            4.0,
            true,
        )?;

        // Inertia into S: S is reached from the body axes by pitching through chi about y.
        let chi = b.hovering_angle_deg.to_radians();
        let (s, c) = chi.sin_cos();
        let rot = Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c);
        let ib = Matrix3::new(
            b.inertia_xx_kg_m2,
            0.0,
            -b.inertia_xz_kg_m2,
            0.0,
            b.inertia_yy_kg_m2,
            0.0,
            -b.inertia_xz_kg_m2,
            0.0,
            b.inertia_zz_kg_m2,
        );
        let inertia_s = rot * ib * rot.transpose();
        let eig = SymmetricEigen::new(inertia_s).eigenvalues;
        let min_eig = eig.min();
        // NaN (an overflowing tensor) fails this test too.
        if !(min_eig > 0.0 && eig.max().is_finite()) {
            return Err(range_err(
                p,
                "body.inertia_xz_kg_m2",
                b.inertia_xz_kg_m2,
                &format!(
                    "the inertia tensor must be positive definite (smallest principal moment \
                     {min_eig:e})"
                ),
            ));
        }
        // Positive definite, but its determinant may still underflow (moments of 1e-110 kg
        // m^2) or its inverse overflow: refuse a tensor the physics cannot invert.
        let inertia_s_inv = inertia_s
            .try_inverse()
            .filter(|m| m.iter().all(|x| x.is_finite()))
            .ok_or_else(|| {
                range_err(
                    p,
                    "body.inertia_xx_kg_m2",
                    b.inertia_xx_kg_m2,
                    &format!(
                        "the inertia tensor (principal moments {:e} to {:e} kg m^2) must have a \
                         finite inverse",
                        min_eig,
                        eig.max()
                    ),
                )
            })?;
        Ok(Self {
            source: source.to_string(),
            spec,
            inertia_s,
            inertia_s_inv,
        })
    }

    /// The vehicle's short name.
    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// Mass, kg.
    pub fn mass_kg(&self) -> f64 {
        self.spec.body.mass_kg
    }

    /// Gravitational acceleration, m/s^2.
    pub fn gravity(&self) -> f64 {
        self.spec.environment.gravity_m_s2
    }

    /// Weight `m g`, N.
    pub fn weight_n(&self) -> f64 {
        self.mass_kg() * self.gravity()
    }

    /// Air density, kg/m^3.
    pub fn rho(&self) -> f64 {
        self.spec.environment.air_density_kg_m3
    }

    /// The kinematic programs.
    pub fn programs(&self) -> Programs {
        self.spec.kinematics.programs
    }

    /// The nominal inputs of the file (collective only), in rad and Hz.
    pub fn nominal_inputs(&self) -> Inputs {
        let k = &self.spec.kinematics;
        Inputs::collective(WingInputs {
            f_hz: k.frequency_hz,
            stroke_amplitude_rad: k.stroke_amplitude_deg.to_radians(),
            stroke_plane_rad: k.stroke_plane_deg.to_radians(),
            stroke_offset_rad: k.stroke_offset_deg.to_radians(),
            pitch_asymmetry_rad: k.pitch_asymmetry_deg.to_radians(),
        })
    }

    /// Hinge position of one wing relative to the centre of mass, in S.
    pub fn hinge(&self, side_sign: f64) -> Vector3<f64> {
        let h = &self.spec.hinge;
        Vector3::new(h.dx_m, side_sign * h.lateral_m, h.dz_m)
    }

    /// Beta-distribution exponents `(p, q)` of the chord, `c ~ r^(p-1) (1-r)^(q-1)`
    /// (Ellington 1984c, eq 40-41): with `nu = r1 (1 - r1) / (r2^2 - r1^2) - 1`,
    /// `p = r1 nu`, `q = (1 - r1) nu`.
    pub fn chord_beta_exponents(&self) -> (f64, f64) {
        let (r1, r2) = (self.spec.wing.r1_hat, self.spec.wing.r2_hat);
        let nu = r1 * (1.0 - r1) / (r2 * r2 - r1 * r1) - 1.0;
        (r1 * nu, (1.0 - r1) * nu)
    }

    /// Non-dimensional radius of the third moment of area, `r3^3 = int c r^3 dr`, of the beta
    /// planform (the third raw moment of the beta distribution).
    pub fn r3_hat(&self) -> f64 {
        let (p, q) = self.chord_beta_exponents();
        let m3 = p * (p + 1.0) * (p + 2.0) / ((p + q) * (p + q + 1.0) * (p + q + 2.0));
        m3.cbrt()
    }

    /// Blade elements of one wing: `n` Gauss-Jacobi stations for the beta-distribution chord.
    ///
    /// The chord is the weight of the rule, so `sum area * r^k` is exact for the area and its
    /// first `2n - 1` moments: the quasi-steady lift of eq 3.3 (which needs `r2^2`) is
    /// reproduced exactly by any `n >= 2`, and the elements converge spectrally for the
    /// perturbed integrands. The stations are Golub & Welsch (1969) nodes of the Jacobi
    /// matrix; written here because the `gauss-quad` crate overwrites the middle node of
    /// odd-degree rules with zero, which is right only for symmetric weights.
    ///
    /// # Errors
    /// [`FlightError::BadSetting`] for `n` outside 1..=512.
    pub fn blade_elements(&self, n: usize) -> Result<Vec<BladeElement>, FlightError> {
        if !(1..=512).contains(&n) {
            return Err(FlightError::BadSetting {
                name: "blade_elements".into(),
                value: n as f64,
                allowed: "a whole number from 1 to 512".into(),
            });
        }
        let (p, q) = self.chord_beta_exponents();
        // Jacobi weight (1-x)^a (1+x)^b on [-1, 1], x = 2 rhat - 1.
        let (a, b) = (q - 1.0, p - 1.0);
        let mut jm = DMatrix::<f64>::zeros(n, n);
        for k in 0..n {
            let kf = k as f64;
            let s = 2.0 * kf + a + b;
            jm[(k, k)] = if k == 0 {
                (b - a) / (a + b + 2.0)
            } else {
                (b * b - a * a) / (s * (s + 2.0))
            };
            if k + 1 < n {
                let k1 = kf + 1.0;
                let s1 = 2.0 * k1 + a + b;
                let off = 2.0 / s1
                    * (k1 * (k1 + a) * (k1 + b) * (k1 + a + b) / ((s1 + 1.0) * (s1 - 1.0))).sqrt();
                jm[(k, k + 1)] = off;
                jm[(k + 1, k)] = off;
            }
        }
        let eig = SymmetricEigen::new(jm);
        let mut pts: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let v0 = eig.eigenvectors[(0, i)];
                ((eig.eigenvalues[i] + 1.0) * 0.5, v0 * v0)
            })
            .collect();
        pts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let total: f64 = pts.iter().map(|p| p.1).sum();
        let (len, area) = (self.spec.wing.length_m, self.spec.wing.area_m2);
        Ok(pts
            .into_iter()
            .map(|(rhat, w)| BladeElement {
                r_m: rhat * len,
                area_m2: area * w / total,
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn male_text() -> &'static str {
        EMBEDDED[0].1
    }

    #[test]
    fn embedded_vehicles_load() {
        for (name, _) in EMBEDDED {
            let v = Vehicle::load(name).unwrap();
            assert_eq!(v.name(), name);
        }
    }

    #[test]
    fn blade_elements_reproduce_planform_moments() {
        // Gauss-Jacobi with n nodes integrates polynomials of degree 2n-1 against the chord
        // exactly, so the area and the first three moments are right to rounding (1e-13).
        let v = Vehicle::load("drosophila-male").unwrap();
        let (s, len) = (v.spec.wing.area_m2, v.spec.wing.length_m);
        for n in [2, 3, 5, 8, 17] {
            let el = v.blade_elements(n).unwrap();
            let m = |k: i32| {
                el.iter()
                    .map(|e| e.area_m2 * (e.r_m / len).powi(k))
                    .sum::<f64>()
                    / s
            };
            assert!((m(0) - 1.0).abs() < 1e-13, "n={n}");
            assert!((m(1) - v.spec.wing.r1_hat).abs() < 1e-13, "n={n}");
            assert!((m(2) - v.spec.wing.r2_hat.powi(2)).abs() < 1e-13, "n={n}");
            assert!((m(3) - v.r3_hat().powi(3)).abs() < 1e-13, "n={n}");
            assert!(
                el.iter()
                    .all(|e| e.r_m > 0.0 && e.r_m < len && e.area_m2 > 0.0)
            );
        }
    }

    #[test]
    fn inertia_rotates_by_hovering_angle() {
        // chi = 90 deg swaps the body x and z moments (a rotation about y).
        let v = Vehicle::load("drosophila-male").unwrap();
        let b = &v.spec.body;
        assert_eq!((b.hovering_angle_deg, b.inertia_xz_kg_m2), (90.0, 0.0));
        assert!((v.inertia_s[(0, 0)] - b.inertia_zz_kg_m2).abs() < 1e-25);
        assert!((v.inertia_s[(2, 2)] - b.inertia_xx_kg_m2).abs() < 1e-25);
        let mut spec: VehicleFile = toml::from_str(male_text()).unwrap();
        spec.body.hovering_angle_deg = 30.0;
        spec.body.inertia_xz_kg_m2 = 0.0;
        let v = Vehicle::from_spec(spec.clone(), "t").unwrap();
        // Trace and I_yy are invariant under a rotation about y.
        let tr =
            spec.body.inertia_xx_kg_m2 + spec.body.inertia_yy_kg_m2 + spec.body.inertia_zz_kg_m2;
        assert!((v.inertia_s.trace() - tr).abs() < 1e-12 * tr);
        assert_eq!(v.inertia_s[(1, 1)], spec.body.inertia_yy_kg_m2);
        let (s, c) = 30f64.to_radians().sin_cos();
        let ixz = (spec.body.inertia_zz_kg_m2 - spec.body.inertia_xx_kg_m2) * s * c;
        assert!((v.inertia_s[(0, 2)] - ixz).abs() < 1e-12 * tr);
    }

    /// The male file with one key set to a new value (dotted path into the TOML tables).
    fn with_value(path: &str, value: toml::Value) -> String {
        let mut doc: toml::Table = toml::from_str(male_text()).unwrap();
        let mut keys: Vec<&str> = path.split('.').collect();
        let last = keys.pop().unwrap();
        let mut t = &mut doc;
        for k in keys {
            t = t.get_mut(k).and_then(toml::Value::as_table_mut).unwrap();
        }
        t.insert(last.to_string(), value);
        toml::to_string(&doc).unwrap()
    }

    fn rejected(text: &str) -> String {
        Vehicle::from_toml_str(text, "vehicles/test.toml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn every_rejection_names_file_key_value_and_range() {
        use toml::Value::{Float, Table};
        // (key, bad value, text the value must print as, fragment of the allowed range)
        let nan = f64::NAN;
        let cases: &[(&str, f64, &str, &str)] = &[
            ("body.mass_kg", -1e-6, "-0.000001", "(0, inf)"),
            ("body.mass_kg", 0.0, "0", "(0, inf)"),
            ("body.inertia_xx_kg_m2", 0.0, "0", "(0, inf)"),
            (
                "body.inertia_yy_kg_m2",
                -1e-13,
                "-0.0000000000001",
                "(0, inf)",
            ),
            ("body.inertia_zz_kg_m2", nan, "NaN", "(0, inf)"),
            (
                "body.inertia_xz_kg_m2",
                1e-12,
                "0.000000000001",
                "positive definite",
            ),
            ("body.hovering_angle_deg", 200.0, "200", "[-180, 180]"),
            ("hinge.dx_m", 1.0, "1", "within 10 wing lengths"),
            ("hinge.dz_m", -1.0, "-1", "within 10 wing lengths"),
            ("hinge.lateral_m", -1e-4, "-0.0001", "[0, 0.0212]"),
            ("wing.length_m", 0.0, "0", "(0, inf)"),
            ("wing.area_m2", -1.0, "-1", "(0, inf)"),
            ("wing.r1_hat", 1.5, "1.5", "(0, 1)"),
            ("wing.r2_hat", 1.2, "1.2", "(0, 1)"),
            ("wing.r2_hat", 0.4, "0.4", "between r1_hat"),
            ("environment.air_density_kg_m3", -1.2, "-1.2", "(0, inf)"),
            ("environment.gravity_m_s2", 0.0, "0", "(0, inf)"),
            ("kinematics.frequency_hz", 0.0, "0", "(0, inf)"),
            ("kinematics.stroke_amplitude_deg", 95.0, "95", "(0, 90]"),
            ("kinematics.stroke_amplitude_deg", 0.0, "0", "(0, 90]"),
            ("kinematics.stroke_plane_deg", 100.0, "100", "[-90, 90]"),
            ("kinematics.stroke_offset_deg", -100.0, "-100", "[-90, 90]"),
            ("kinematics.pitch_asymmetry_deg", 50.0, "50", "[-45, 45]"),
            ("kinematics.pitch.amplitude_deg", 100.0, "100", "[0, 90]"),
            ("kinematics.pitch.phase_deg", 400.0, "400", "[-360, 360]"),
            ("haltere.pitch_rate_to_stroke_offset", 2.0, "2", "[-1, 1]"),
            ("haltere.pitch_rate_to_stroke_plane", -2.0, "-2", "[-1, 1]"),
            (
                "haltere.roll_rate_to_differential_amplitude",
                3.0,
                "3",
                "[-1, 1]",
            ),
            (
                "haltere.yaw_rate_to_differential_stroke_plane",
                nan,
                "NaN",
                "[-1, 1]",
            ),
            ("haltere.band_low_hz", -1.0, "-1", "[0, inf]"),
            ("haltere.band_high_hz", 0.05, "0.05", "(0.1, 100)"),
            ("haltere.band_high_hz", 150.0, "150", "(0.1, 100)"),
        ];
        for &(key, bad, shown, allowed) in cases {
            let e = rejected(&with_value(key, Float(bad)));
            assert!(e.starts_with("vehicles/test.toml: "), "{key}: {e}");
            assert!(e.contains(&format!("{key} = {shown} ")), "{key}: {e}");
            assert!(e.contains(allowed), "{key}: {e} should say {allowed}");
        }
        for order in [0, 5] {
            let e = rejected(&with_value(
                "haltere.filter_order",
                toml::Value::Integer(order),
            ));
            assert!(
                e.contains(&format!("haltere.filter_order = {order} ")) && e.contains("[1, 4]"),
                "{e}"
            );
        }
        // The other programs' parameters.
        let mut stretched = toml::Table::new();
        stretched.insert("program".into(), "stretched".into());
        stretched.insert("psi1_deg".into(), Float(0.0));
        stretched.insert("d".into(), Float(20.0));
        stretched.insert("psi2_deg".into(), Float(0.0));
        let e = rejected(&with_value("kinematics.stroke", Table(stretched)));
        assert!(
            e.contains("kinematics.stroke.d = 20 ") && e.contains("[-1, 10]"),
            "{e}"
        );
        let mut combined = toml::Table::new();
        for (k, v) in [
            ("a1_deg", 40.0),
            ("b1", -2.0),
            ("psi_e_deg", 0.0),
            ("psi_deg", 0.0),
            ("a2_deg", 40.0),
            ("b2", 2.0),
            ("psi_c_deg", 0.0),
            ("d_deg", 0.0),
        ] {
            combined.insert(k.into(), Float(v));
        }
        combined.insert("program".into(), "combined".into());
        let e = rejected(&with_value("kinematics.pitch", Table(combined)));
        assert!(
            e.contains("kinematics.pitch.b1 = -2 ") && e.contains("[0, 100]"),
            "{e}"
        );
    }

    /// Moments small enough that the tensor's determinant underflows to zero, or large
    /// enough that its eigenvalues overflow, are refused by name, not a panic.
    #[test]
    fn uninvertible_inertia_is_refused_by_name() {
        use toml::Value::Float;
        let mut text = male_text().to_string();
        for key in [
            "body.inertia_xx_kg_m2",
            "body.inertia_yy_kg_m2",
            "body.inertia_zz_kg_m2",
        ] {
            text = {
                let doc = text.clone();
                let mut t: toml::Table = toml::from_str(&doc).unwrap();
                t["body"]
                    .as_table_mut()
                    .unwrap()
                    .insert(key[5..].into(), Float(1e-110));
                toml::to_string(&t).unwrap()
            };
        }
        let e = rejected(&text);
        assert!(
            e.starts_with("vehicles/test.toml: body.inertia_xx_kg_m2 = 0.")
                && e.contains("inverse"),
            "{e}"
        );
    }

    #[test]
    fn unknown_and_missing_keys_are_named() {
        let text = male_text().replacen("[wing]", "[wing]\nspan_m = 3.0", 1);
        let e = Vehicle::from_toml_str(&text, "v.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("v.toml: "), "{e}");
        assert!(e.contains("unknown field `span_m`"), "{e}");
        let male: VehicleFile = toml::from_str(male_text()).unwrap();
        let area = format!("area_m2 = {:e}", male.wing.area_m2);
        let text = male_text().replacen(&area, "", 1);
        let e = Vehicle::from_toml_str(&text, "v.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("missing field `area_m2`"), "{e}");
        let e = Vehicle::load("no-such-fly").unwrap_err().to_string();
        assert!(
            e.contains("drosophila-male, drosophila-female, calliphora"),
            "{e}"
        );
    }
}
