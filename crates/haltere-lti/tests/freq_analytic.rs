//! Margins, ADS-33 bandwidth and phase delay against hand-derived results.

use haltere_lti::freq::{frequency_response, handling_qualities, log_grid, unwrap_deg};
use haltere_lti::{AnalysisError, StateSpace};
use num_complex::Complex64;
use std::f64::consts::PI;

fn grid() -> Vec<f64> {
    log_grid(1e-2, 1e4, 3001).expect("grid")
}

/// Crossings are refined by bisection to f64 resolution; the closed forms are exact, so
/// agreement is limited by round-off in evaluating G: 1e-9 relative.
const REL: f64 = 1e-9;

/// G(s) = K e^(-tau s) / s: phase -90 - tau w (deg from rad), |G| = K / w.
/// w_180 = pi / (2 tau); GM = 20 log10(w_180 / K); w_c = K; PM = 90 - tau K (deg);
/// phase bandwidth where tau w = pi/4; gain bandwidth where K/w = 2 K / w_180 (6 dB, factor
/// 10^(6/20)); phase delay (phi(w_180) - phi(2 w_180)) / (2 w_180) = tau / 2.
#[test]
fn integrator_with_delay() {
    let (k, tau) = (3.0, 0.1);
    let g = |w: f64| -> Result<Complex64, AnalysisError> {
        Ok(k * Complex64::new(0.0, -w * tau).exp() / Complex64::new(0.0, w))
    };
    let hq = handling_qualities(&g, &grid()).expect("hq");
    let w180 = PI / (2.0 * tau);
    let close = |a: f64, b: f64| (a - b).abs() <= REL * b.abs().max(1.0);
    assert!(close(hq.omega_180_rad_s.expect("w180"), w180));
    let m = &hq.margins;
    assert!(close(m.phase_crossover_rad_s.expect("crossing"), w180));
    assert!(close(
        m.gain_margin_db.expect("gm"),
        20.0 * (w180 / k).log10()
    ));
    assert!(close(m.gain_crossover_rad_s.expect("crossing"), k));
    assert!(close(
        m.phase_margin_deg.expect("pm"),
        90.0 - (tau * k).to_degrees()
    ));
    let bw_phase = PI / (4.0 * tau);
    let bw_gain = w180 / 10f64.powf(6.0 / 20.0);
    assert!(close(hq.bandwidth_phase_rad_s.expect("bw"), bw_phase));
    assert!(close(hq.bandwidth_gain_rad_s.expect("bw"), bw_gain));
    assert!(close(
        hq.bandwidth_rad_s.expect("bw"),
        bw_phase.min(bw_gain)
    ));
    assert!(close(hq.phase_delay_s.expect("tau_p"), tau / 2.0));
}

/// G(s) = K / (s + a): phase in (-90, 0), never -180 or -135, so gain margin, phase and gain
/// bandwidth and phase delay are all infinite (None); w_c = sqrt(K^2 - a^2),
/// PM = 180 - atan(w_c / a).
#[test]
fn first_order_lag_has_infinite_margins() {
    let (k, a) = (10.0, 2.0);
    let g = |w: f64| -> Result<Complex64, AnalysisError> { Ok(k / Complex64::new(a, w)) };
    let hq = handling_qualities(&g, &grid()).expect("hq");
    assert_eq!(hq.margins.gain_margin_db, None);
    assert!(hq.margins.phase_crossovers.is_empty());
    assert_eq!(hq.bandwidth_phase_rad_s, None);
    assert_eq!(hq.bandwidth_gain_rad_s, None);
    assert_eq!(hq.bandwidth_rad_s, None);
    assert_eq!(hq.phase_delay_s, None);
    let wc = (k * k - a * a).sqrt();
    let got = hq.margins.gain_crossover_rad_s.expect("crossing");
    assert!((got - wc).abs() < REL * wc);
    let pm = 180.0 - (wc / a).atan().to_degrees();
    assert!((hq.margins.phase_margin_deg.expect("pm") - pm).abs() < 1e-7);
}

/// Attitude-like second order with delay, G(s) = wn^2 e^(-tau s) / (s (s + 2 zeta wn)), from
/// a state-space model times the delay. Phase -90 - atan(w / (2 zeta wn)) - tau w; the
/// crossing equations are solved here by Newton's method on the closed-form phase and gain.
#[test]
fn second_order_with_delay_from_state_space() {
    let (wn, zeta, tau) = (8.0, 0.5, 0.02);
    let a = [[0.0, 1.0], [0.0, -2.0 * zeta * wn]];
    let b = [[0.0], [wn * wn]];
    let am = faer::Mat::from_fn(2, 2, |i, j| a[i][j]);
    let bm = faer::Mat::from_fn(2, 1, |i, j| b[i][j]);
    let ss =
        StateSpace::new(am, bm, vec!["theta".into(), "q".into()], vec!["d".into()]).expect("valid");
    let g = |w: f64| -> Result<Complex64, AnalysisError> {
        let i = ss.input_index("d")?;
        let o = ss.output_index("theta")?;
        let h = ss.transfer_at(Complex64::new(0.0, w))?[(o, i)];
        Ok(h * Complex64::new(0.0, -w * tau).exp())
    };
    let hq = handling_qualities(&g, &grid()).expect("hq");
    let c = 2.0 * zeta * wn;
    let phase = |w: f64| -PI / 2.0 - (w / c).atan() - tau * w;
    let dphase = |w: f64| -(1.0 / c) / (1.0 + (w / c).powi(2)) - tau;
    let mag = |w: f64| wn * wn / (w * (w * w + c * c).sqrt());
    let solve_phase = |target: f64| {
        let mut w = 10.0;
        for _ in 0..100 {
            w -= (phase(w) - target) / dphase(w);
        }
        w
    };
    let w180 = solve_phase(-PI);
    let w135 = solve_phase(-0.75 * PI);
    let close = |x: f64, y: f64| (x - y).abs() <= REL * y.abs().max(1.0);
    assert!(close(hq.omega_180_rad_s.expect("w180"), w180));
    assert!(close(hq.bandwidth_phase_rad_s.expect("bw"), w135));
    assert!(close(
        hq.margins.gain_margin_db.expect("gm"),
        -20.0 * mag(w180).log10()
    ));
    // Gain bandwidth: |G| = 10^(6/20) |G(w_180)|, by bisection on the monotonic magnitude.
    let level = 10f64.powf(0.3) * mag(w180);
    let (mut lo, mut hi) = (1e-3, w180);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mag(mid) > level { lo = mid } else { hi = mid }
    }
    assert!(close(hq.bandwidth_gain_rad_s.expect("bw"), lo));
    let tau_p = (phase(w180) - phase(2.0 * w180)) / (2.0 * w180);
    assert!(close(hq.phase_delay_s.expect("tau_p"), tau_p));
    // The Bode data of the same model: magnitude and unwrapped phase in deg.
    let fr = frequency_response(&ss, "d", "theta", &[1.0, 10.0, 100.0]).expect("fr");
    for (k, &w) in fr.omega_rad_s.iter().enumerate() {
        let no_delay = -90.0 - (w / c).atan().to_degrees();
        assert!((fr.phase_deg[k] - no_delay).abs() < 1e-9);
        assert!((fr.magnitude_db[k] - 20.0 * mag(w).log10()).abs() < 1e-9);
        assert!((fr.freq_hz[k] - w / (2.0 * PI)).abs() < 1e-15 * w);
    }
}

#[test]
fn unwrap_removes_jumps() {
    let p = unwrap_deg(&[170.0, -170.0, -150.0, 170.0]);
    assert_eq!(p, vec![170.0, 190.0, 210.0, 170.0]);
}
