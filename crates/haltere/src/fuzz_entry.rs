//! The bodies of the fuzz targets of this crate's parsers (`fuzz/fuzz_targets/`), shared
//! with the test that replays the committed corpus, so the two cannot drift. Each takes
//! arbitrary bytes and must return without a panic; whatever parses must be usable.

/// A study file: parses or is refused; a parsed one names a study and has sane parameters.
pub fn study_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(study) = crate::studies::StudyFile::parse(text, "fuzz") {
        let _ = (study.name.len(), study.kind, study.parameters.sweep_s);
    }
}

/// A recorded run: the `t_s`, `u` and `y` columns of a CSV parse into finite numbers or are
/// refused by row and column, and the time column gives a sample rate or an error.
pub fn record_csv(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(cols) = crate::pipeline::record::parse_columns(text, "fuzz", &["t_s", "u", "y"]) {
        assert!(
            cols.iter().flatten().all(|v| v.is_finite()),
            "parsed values are finite"
        );
        if let Ok(fs) = crate::pipeline::record::sample_rate(&cols[0]) {
            assert!(
                fs.is_finite() && fs > 0.0,
                "a sample rate is finite and positive: {fs}"
            );
        }
    }
}

/// A calibration file: parses or is refused by field; a parsed one has free keys, something
/// to fit, and every target a positive finite sigma.
pub fn calibration_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(spec) = crate::calibrate::Spec::parse(text, "fuzz") {
        assert!(!spec.free.is_empty(), "a parsed file has a free key");
        assert!(
            !spec.target.is_empty() || !spec.record.is_empty(),
            "a parsed file has something to fit"
        );
        for t in &spec.target {
            let s = t.sigma_abs();
            assert!(s.is_finite() && s > 0.0, "target {}: sigma {s}", t.name);
        }
    }
}
