//! The vehicle file: one struct per TOML table, every key in SI units or as its name says.

use serde::{Deserialize, Serialize};

use crate::kinematics::Programs;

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
