//! The JSON that front ends print for results whose library types are not `Serialize`
//! themselves (a trim, a Floquet analysis), so that every front end prints the same keys.

use haltere_flight::Vehicle;
use haltere_flight::floquet::Floquet;
use haltere_flight::trim::Trim;
use serde_json::{Value, json};

/// A trim: every trimmed input and attitude by name, with the vehicle and the iterations.
pub fn trim(vehicle: &Vehicle, trim: &Trim) -> Value {
    let mut obj = haltere_flight::linearize::trim_json(trim);
    obj["vehicle"] = vehicle.name().into();
    obj["iterations"] = trim.iterations.into();
    obj
}

/// A Floquet analysis of the hover orbit beside the averaged model, with the
/// discretisation it used.
pub fn floquet(
    vehicle: &Vehicle,
    fl: &Floquet,
    steps_per_wingbeat: usize,
    blade_elements: usize,
) -> Value {
    json!({
        "vehicle": vehicle.name(),
        "period_s": fl.period_s,
        "multipliers": fl.multipliers,
        "averaged": fl.averaged,
        "averaged_eigenvalues": fl.averaged_eigenvalues,
        "difference": fl.difference,
        "modes": fl.modes,
        "orbit": fl.orbit,
        "newton_iterations": fl.iterations,
        "residual": fl.residual,
        "steps_per_wingbeat": steps_per_wingbeat,
        "blade_elements": blade_elements,
    })
}
