//! Entry points of the fuzz targets (`fuzz/fuzz_targets/`) and of the tests that replay their
//! committed corpus (`tests/fuzz_corpus.rs`), shared so the two cannot drift.
//!
//! Each function takes arbitrary bytes and must return without panicking whatever they are.
//! It panics only when a parser accepts an input that breaks the parser's own promise (a
//! vehicle that validates but has a non-finite derived quantity, a signal with a NaN value):
//! that is the bug the fuzzer looks for.

use crate::input::{InputFile, Series};
use crate::vehicle::Vehicle;

/// The CSV every `kind = "csv"` signal of [`input_toml`] reads.
const SERIES_CSV: &[u8] = b"t_s,x,y\n0,0,1\n0.5,2,-1\n2,-2,0\n";

/// Times at which signals are evaluated: before, inside and after the usual spans.
fn sample_times() -> impl Iterator<Item = f64> {
    (-4..400)
        .map(|k| f64::from(k) * 0.0371)
        .chain([1e3, 1e6, 1e12, -1e12])
}

/// A vehicle file: parsed and validated as [`Vehicle::from_toml_str`] does; a vehicle it
/// accepts has a finite, invertible inertia tensor, finite planform exponents and finite
/// blade elements.
pub fn vehicle_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(v) = Vehicle::from_toml_str(text, "fuzz.toml") else {
        return;
    };
    assert!(
        v.inertia_s
            .iter()
            .chain(v.inertia_s_inv.iter())
            .all(|x| x.is_finite()),
        "accepted vehicle has a non-finite inertia tensor or inverse: {:?}",
        v.spec.body
    );
    let (p, q) = v.chord_beta_exponents();
    assert!(
        p.is_finite() && q.is_finite() && p > 0.0 && q > 0.0,
        "accepted vehicle has beta exponents {p}, {q}: {:?}",
        v.spec.wing
    );
    assert!(
        v.r3_hat().is_finite(),
        "r3_hat not finite: {:?}",
        v.spec.wing
    );
    let w = v.nominal_inputs().collective;
    assert!(
        [
            w.f_hz,
            w.stroke_amplitude_rad,
            w.stroke_plane_rad,
            w.stroke_offset_rad,
            w.pitch_asymmetry_rad
        ]
        .iter()
        .all(|x| x.is_finite()),
        "nominal inputs not finite: {w:?}"
    );
    match v.blade_elements(8) {
        Ok(el) => assert!(
            el.iter()
                .all(|e| e.r_m.is_finite() && e.area_m2.is_finite() && e.area_m2 >= 0.0),
            "accepted vehicle has blade elements {el:?}: {:?}",
            v.spec.wing
        ),
        Err(e) => panic!("8 blade elements refused for an accepted vehicle: {e}"),
    }
}

/// An input-signal file: parsed, turned into excitations (CSV signals read from a fixed
/// in-memory series), and every signal evaluated: each value must be finite.
pub fn input_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(file) = InputFile::from_toml_str(text, "fuzz.toml") else {
        return;
    };
    let Ok(ex) = file
        .excitations_with(|path, column, scale| Series::from_csv(SERIES_CSV, path, column, scale))
    else {
        return;
    };
    for (k, e) in ex.iter().enumerate() {
        for t in sample_times() {
            let v = e.signal.value(t);
            assert!(
                v.is_finite(),
                "signal {k} ({:?}) is {v} at t = {t} s: {:?}",
                e.channel,
                file.signal[k]
            );
        }
    }
}

/// A CSV time series of an input signal (column `x`), read unscaled, or scaled by 1e300
/// when the input has an odd length (one read per input: building the CSV reader is most
/// of the cost): an accepted series has finite, strictly increasing times and finite
/// values, also between its samples.
pub fn input_csv(data: &[u8]) {
    let scale = if data.len() % 2 == 0 { 1.0 } else { 1e300 };
    let Ok(s) = Series::from_csv(data, "fuzz.csv", "x", scale) else {
        return;
    };
    assert_eq!(s.t_s.len(), s.values.len());
    assert!(s.t_s.windows(2).all(|w| w[0] < w[1]), "times {:?}", s.t_s);
    assert!(
        s.t_s.iter().chain(&s.values).all(|x| x.is_finite()),
        "series {s:?}"
    );
    let inner = s.t_s.windows(2).map(|w| 0.5 * w[0] + 0.5 * w[1]);
    for t in s.t_s.iter().copied().chain(inner).chain(sample_times()) {
        let v = crate::input::InputSignal::value(&s, t);
        assert!(v.is_finite(), "series is {v} at t = {t}: {s:?}");
    }
}
