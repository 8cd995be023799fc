//! Static state feedback `u = -K x`: closed loops, root loci over a scalar gain, and the gain
//! that places the least stable pole at a target real part (Faruque 2011, eq 6.3 and
//! Chapter 6: haltere rate feedback as `A_on = A - B K`).

use faer::Mat;
use num_complex::Complex64;
use serde::Serialize;

use crate::error::AnalysisError;
use crate::model::StateSpace;
use crate::modes::eigenvalues;

/// A feedback gain matrix K (inputs x states) from `(input, state, gain)` entries, so that
/// `u_input = -gain * x_state` for each entry.
///
/// # Errors
/// [`crate::ModelError::UnknownName`] for names the model lacks;
/// [`AnalysisError::OutOfRange`] for a non-finite gain.
pub fn gain_matrix(
    ss: &StateSpace,
    entries: &[(&str, &str, f64)],
) -> Result<Mat<f64>, AnalysisError> {
    let mut k = Mat::zeros(ss.n_inputs(), ss.n_states());
    for &(input, state, g) in entries {
        if !g.is_finite() {
            return Err(AnalysisError::OutOfRange {
                name: "gain",
                value: g,
                allowed: "finite",
            });
        }
        k[(ss.input_index(input)?, ss.state_index(state)?)] += g;
    }
    Ok(k)
}

fn check_k(ss: &StateSpace, k: &Mat<f64>) -> Result<(), AnalysisError> {
    if k.nrows() != ss.n_inputs() || k.ncols() != ss.n_states() {
        return Err(AnalysisError::BadArgument {
            name: "K",
            message: format!(
                "must be {} x {} (inputs x states), is {} x {}",
                ss.n_inputs(),
                ss.n_states(),
                k.nrows(),
                k.ncols()
            ),
        });
    }
    Ok(())
}

/// The closed-loop state matrix `A - g B K`.
///
/// # Errors
/// [`AnalysisError::BadArgument`] if K is not inputs x states.
pub fn closed_loop_a(ss: &StateSpace, k: &Mat<f64>, g: f64) -> Result<Mat<f64>, AnalysisError> {
    check_k(ss, k)?;
    let bk = &ss.b * k;
    Ok(Mat::from_fn(ss.n_states(), ss.n_states(), |i, j| {
        ss.a[(i, j)] - g * bk[(i, j)]
    }))
}

/// The model under `u = -K x + v`: A becomes `A - B K` and D is unchanged (`C - D K` for the
/// outputs), the new input `v` keeping the old names.
///
/// # Errors
/// As [`closed_loop_a`].
pub fn close_loop(ss: &StateSpace, k: &Mat<f64>) -> Result<StateSpace, AnalysisError> {
    let a = closed_loop_a(ss, k, 1.0)?;
    let dk = &ss.d * k;
    let c = Mat::from_fn(ss.n_outputs(), ss.n_states(), |i, j| {
        ss.c[(i, j)] - dk[(i, j)]
    });
    let mut out = StateSpace::with_outputs(
        a,
        ss.b.clone(),
        c,
        ss.d.clone(),
        ss.states.clone(),
        ss.inputs.clone(),
        ss.outputs.clone(),
    )?;
    out.units = ss.units.clone();
    out.provenance = ss.provenance.clone();
    out.provenance
        .insert("feedback".into(), "static state feedback u = -K x".into());
    out.trim = ss.trim.clone();
    Ok(out)
}

/// Poles of `A - g B K` at one gain.
#[derive(Debug, Clone, Serialize)]
pub struct LocusPoint {
    /// The scalar gain g.
    pub gain: f64,
    /// The poles, least stable first, as (re, im).
    pub poles: Vec<(f64, f64)>,
}

/// The root locus of `A - g B K` over the given gains.
///
/// # Errors
/// As [`closed_loop_a`] and [`eigenvalues`].
pub fn root_locus(
    ss: &StateSpace,
    k: &Mat<f64>,
    gains: &[f64],
) -> Result<Vec<LocusPoint>, AnalysisError> {
    gains
        .iter()
        .map(|&g| {
            let poles = eigenvalues(&closed_loop_a(ss, k, g)?)?
                .into_iter()
                .map(|z| (z.re, z.im))
                .collect();
            Ok(LocusPoint { gain: g, poles })
        })
        .collect()
}

/// Largest real part of the poles of `A - g B K`.
fn least_stable(ss: &StateSpace, k: &Mat<f64>, g: f64) -> Result<Complex64, AnalysisError> {
    let ev = eigenvalues(&closed_loop_a(ss, k, g)?)?;
    Ok(ev
        .first()
        .copied()
        .unwrap_or(Complex64::new(f64::NEG_INFINITY, 0.0)))
}

/// The gain found by [`gain_for_real_part`].
#[derive(Debug, Clone, Serialize)]
pub struct GainSolution {
    /// The scalar gain g.
    pub gain: f64,
    /// The least stable pole there, (re, im).
    pub least_stable: (f64, f64),
    /// All poles there, least stable first.
    pub poles: Vec<(f64, f64)>,
}

/// The smallest gain g in `[gain_lo, gain_hi]` for which the least stable pole of
/// `A - g B K` has real part `target_re`.
///
/// The largest real part is a continuous function of g, but not monotonic in general, so the
/// range is scanned on `scan_points` evenly spaced gains for the first sign change of
/// `max Re(lambda) - target_re`, which is then refined by bisection to the f64 resolution of
/// g.
///
/// # Errors
/// [`AnalysisError::TargetUnreachable`] when no scanned gain crosses the target, reporting
/// the most stable point found; [`AnalysisError::OutOfRange`] for a bad range or fewer than
/// 2 scan points.
pub fn gain_for_real_part(
    ss: &StateSpace,
    k: &Mat<f64>,
    target_re: f64,
    gain_lo: f64,
    gain_hi: f64,
    scan_points: usize,
) -> Result<GainSolution, AnalysisError> {
    AnalysisError::check(
        gain_lo.is_finite() && gain_hi.is_finite() && gain_hi > gain_lo,
        "gain_hi",
        gain_hi,
        "finite and greater than gain_lo",
    )?;
    AnalysisError::check(
        scan_points >= 2,
        "scan_points",
        scan_points as f64,
        "[2, inf)",
    )?;
    AnalysisError::check(target_re.is_finite(), "target_re", target_re, "finite")?;
    let f = |g: f64| -> Result<f64, AnalysisError> { Ok(least_stable(ss, k, g)?.re - target_re) };
    let gain_at = |i: usize| gain_lo + (gain_hi - gain_lo) * i as f64 / (scan_points - 1) as f64;
    let mut prev = (gain_lo, f(gain_lo)?);
    let mut best = prev;
    let mut bracket = None;
    if prev.1 == 0.0 {
        bracket = Some((gain_lo, gain_lo));
    }
    for i in 1..scan_points {
        if bracket.is_some() {
            break;
        }
        let g = gain_at(i);
        let v = f(g)?;
        if v < best.1 {
            best = (g, v);
        }
        if v == 0.0 || v.signum() != prev.1.signum() {
            bracket = Some((prev.0, g));
        }
        prev = (g, v);
    }
    let Some((mut lo, mut hi)) = bracket else {
        return Err(AnalysisError::TargetUnreachable {
            target_re,
            gain_lo,
            gain_hi,
            best_re: best.1 + target_re,
            best_gain: best.0,
        });
    };
    let mut f_lo = f(lo)?;
    while hi - lo > 4.0 * f64::EPSILON * hi.abs().max(lo.abs()) {
        let mid = 0.5 * (lo + hi);
        let v = f(mid)?;
        if v == 0.0 {
            lo = mid;
            hi = mid;
            break;
        }
        if v.signum() == f_lo.signum() {
            lo = mid;
            f_lo = v;
        } else {
            hi = mid;
        }
    }
    let gain = 0.5 * (lo + hi);
    let poles: Vec<(f64, f64)> = eigenvalues(&closed_loop_a(ss, k, gain)?)?
        .into_iter()
        .map(|z| (z.re, z.im))
        .collect();
    Ok(GainSolution {
        gain,
        least_stable: poles[0],
        poles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::mat_from_rows;

    /// Double integrator x'' = u under u = -g (kp x + kd v): s^2 + g kd s + g kp = 0. For
    /// g kd <= 2 sqrt(g kp) the pair has real part -g kd / 2.
    #[test]
    fn gain_for_real_part_matches_characteristic_polynomial() {
        let a = mat_from_rows("A", &[vec![0.0, 1.0], vec![0.0, 0.0]], 2, 2).expect("2 x 2");
        let b = mat_from_rows("B", &[vec![0.0], vec![1.0]], 2, 1).expect("2 x 1");
        let ss =
            StateSpace::new(a, b, vec!["x".into(), "v".into()], vec!["u".into()]).expect("valid");
        let k = gain_matrix(&ss, &[("u", "x", 4.0), ("u", "v", 1.0)]).expect("names");
        // Complex for g < 16; Re = -g/2, so Re = -3 at g = 6.
        let sol = gain_for_real_part(&ss, &k, -3.0, 0.0, 10.0, 50).expect("reachable");
        // Bisection to f64 resolution of g; eigenvalue round-off ~1e-15 * |A| ~ 1e-14.
        assert!((sol.gain - 6.0).abs() < 1e-12, "{}", sol.gain);
        let expected = (24.0_f64 - 9.0).sqrt();
        assert!((sol.least_stable.1.abs() - expected).abs() < 1e-9);
        // The best reachable real part on [0, 10] is -5: -6 cannot be reached.
        let e = gain_for_real_part(&ss, &k, -6.0, 0.0, 10.0, 50).unwrap_err();
        assert!(
            matches!(e, AnalysisError::TargetUnreachable { best_gain, .. } if best_gain == 10.0)
        );
        let locus = root_locus(&ss, &k, &[0.0, 2.0]).expect("locus");
        assert!((locus[1].poles[0].0 + 1.0).abs() < 1e-12);
    }

    #[test]
    fn close_loop_subtracts_bk() {
        let a = mat_from_rows("A", &[vec![1.0, 2.0], vec![3.0, 4.0]], 2, 2).expect("2 x 2");
        let b = mat_from_rows("B", &[vec![1.0], vec![2.0]], 2, 1).expect("2 x 1");
        let ss =
            StateSpace::new(a, b, vec!["x".into(), "y".into()], vec!["u".into()]).expect("valid");
        let k = gain_matrix(&ss, &[("u", "y", 0.5)]).expect("names");
        let cl = close_loop(&ss, &k).expect("shapes");
        assert_eq!(
            crate::model::mat_to_rows(&cl.a),
            vec![vec![1.0, 1.5], vec![3.0, 3.0]]
        );
        assert!(gain_matrix(&ss, &[("u", "z", 1.0)]).is_err());
    }
}
