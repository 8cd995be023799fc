//! The sign convention of the comparison: our stroke-plane inputs against the
//! dissertation's.

use anyhow::Result;
use haltere_lti::StateSpace;

/// The note every study that compares stroke-plane derivatives carries.
pub const BETA_CONVENTION: &str = "Stroke-plane inputs (beta, beta_d) of our models are shown in the \
     dissertation's sense, the opposite of haltere's (our positive beta tilts the mean lift backward, \
     X_beta = -g; the dissertation's M_beta = -4660 is our +4661): their B columns are negated before \
     comparison.";

/// Our model with the stroke-plane inputs negated into the dissertation's sense (see
/// [`BETA_CONVENTION`]); inputs it lacks are left alone.
pub fn dissertation_convention(mut ss: StateSpace) -> Result<StateSpace> {
    for u in ["beta", "beta_d"] {
        if ss.input_index(u).is_ok() {
            let unit = ss.unit(u).to_string();
            ss.scale_input(u, -1.0, &unit)?;
        }
    }
    Ok(ss)
}

/// +1, or -1 for stroke-plane columns, whose sense the dissertation reverses (see
/// `common::BETA_CONVENTION`).
pub fn dissertation_sign(col: &str) -> f64 {
    if col == "beta" || col == "beta_d" {
        -1.0
    } else {
        1.0
    }
}
