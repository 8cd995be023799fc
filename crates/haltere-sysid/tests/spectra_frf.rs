//! Spectra against SciPy and conditioned multi-input responses against known filters.

use std::f64::consts::PI;

use haltere_sysid::frf;
use haltere_sysid::spectra::{FreqGrid, Welch, spectral_matrix};
use num_complex::Complex64;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

fn fixture() -> serde_json::Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/scipy_csd.json");
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("{path}: {e}; regenerate with make_scipy_csd.py"));
    serde_json::from_str(&text).expect("fixture is JSON written by make_scipy_csd.py")
}

fn floats(v: &serde_json::Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("fixture lacks {key}"))
        .iter()
        .map(|x| x.as_f64().expect("fixture numbers"))
        .collect()
}

/// Same signals, same window, overlap, detrending and scaling as SciPy 1.17
/// `signal.csd`/`signal.coherence`: agreement to rounding (relative 1e-10 of the local
/// auto-spectral scale; both sum the same 15 segments in double precision).
#[test]
fn spectra_and_coherence_match_scipy() {
    let fx = fixture();
    let (x, y) = (floats(&fx, "x"), floats(&fx, "y"));
    let fs = fx["fs_hz"].as_f64().expect("fs");
    let welch = Welch {
        segment_len: fx["nperseg"].as_u64().expect("nperseg") as usize,
        overlap_len: fx["noverlap"].as_u64().expect("noverlap") as usize,
    };
    let sm = spectral_matrix(&[&x, &y], fs, welch, &FreqGrid::Fft).expect("spectra");
    let f = floats(&fx, "freq_hz");
    let (pxx, pyy) = (floats(&fx, "pxx"), floats(&fx, "pyy"));
    let (pre, pim) = (floats(&fx, "pxy_re"), floats(&fx, "pxy_im"));
    let coh = floats(&fx, "coherence");
    assert_eq!(sm.freq_hz.len(), f.len());
    for k in 0..f.len() {
        assert!((sm.freq_hz[k] - f[k]).abs() < 1e-12);
        let scale = (pxx[k] * pyy[k]).sqrt();
        assert!(
            (sm.at(k, 0, 0).re - pxx[k]).abs() < 1e-10 * pxx[k],
            "Pxx {k}"
        );
        assert!(
            (sm.at(k, 1, 1).re - pyy[k]).abs() < 1e-10 * pyy[k],
            "Pyy {k}"
        );
        let want = Complex64::new(pre[k], pim[k]);
        assert!((sm.at(k, 0, 1) - want).norm() < 1e-10 * scale, "Pxy {k}");
        assert!(
            (sm.coherence(k, 0, 1) - coh[k]).abs() < 1e-9,
            "coherence {k}"
        );
    }
}

fn fir(h: &[f64], x: &[f64]) -> Vec<f64> {
    (0..x.len())
        .map(|n| {
            h.iter()
                .enumerate()
                .filter(|(m, _)| *m <= n)
                .map(|(m, hm)| hm * x[n - m])
                .sum()
        })
        .collect()
}

fn fir_response(h: &[f64], f_hz: f64, fs_hz: f64) -> Complex64 {
    h.iter()
        .enumerate()
        .map(|(m, hm)| Complex64::from_polar(*hm, -2.0 * PI * f_hz * m as f64 / fs_hz))
        .sum()
}

/// Two inputs correlated (x2 = 0.8 x1 + independent noise, as feedback would make them)
/// drive one output through known FIR filters: the conditioned estimate recovers each
/// filter's response within 5 of its own random-error estimates (plus a leakage allowance
/// of 1 % for 4-tap filters in 256-sample Hann segments), while the SISO estimate for
/// input 1 is biased by the part of x2 correlated with x1, far beyond its random error.
#[test]
fn conditioned_mimo_recovers_each_input() {
    let mut rng = rand::rngs::StdRng::seed_from_u64(5);
    let n = 1 << 15;
    let fs = 100.0;
    let mut white = || -> Vec<f64> { (0..n).map(|_| StandardNormal.sample(&mut rng)).collect() };
    let x1 = white();
    let e2 = white();
    let noise = white();
    let x2: Vec<f64> = x1.iter().zip(&e2).map(|(a, b)| 0.8 * a + b).collect();
    let (h1, h2) = ([0.5, 1.0, -0.3, 0.1], [-0.7, 0.2, 0.4, 0.0]);
    let y: Vec<f64> = fir(&h1, &x1)
        .iter()
        .zip(fir(&h2, &x2))
        .zip(&noise)
        .map(|((a, b), e)| a + b + 0.2 * e)
        .collect();
    let welch = Welch {
        segment_len: 256,
        overlap_len: 128,
    };
    let sm = spectral_matrix(&[&x1, &x2, &y], fs, welch, &FreqGrid::Fft).expect("spectra");
    let est = frf::mimo(&sm, 2).expect("inputs not collinear");
    let mut siso_bias_seen = false;
    let single = frf::siso(&sm, 0, 2);
    for k in 1..sm.freq_hz.len() - 1 {
        let f = sm.freq_hz[k];
        for (i, h) in [h1.as_slice(), h2.as_slice()].iter().enumerate() {
            let truth = fir_response(h, f, fs);
            let got = est.h_at(0, i, k);
            let tol = 5.0 * est.random_error_at(0, i, k) * truth.norm() + 0.01;
            assert!(
                (got - truth).norm() < tol,
                "input {i} at {f} Hz: {got} vs {truth}"
            );
        }
        let truth = fir_response(&h1, f, fs);
        let s = single.h_at(0, 0, k);
        if (s - truth).norm() > 10.0 * single.random_error_at(0, 0, k) * truth.norm() {
            siso_bias_seen = true;
        }
        assert!(est.multiple_coherence[k] > 0.9);
    }
    assert!(
        siso_bias_seen,
        "the SISO estimate should be biased by the correlated input"
    );
}
