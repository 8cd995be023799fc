//! Helpers shared by the integration tests.
#![allow(dead_code)]

use faer::Mat;
use haltere_lti::StateSpace;
use haltere_lti::table::state_space_from_toml;

/// The published numbers: the repository's `reference/published.toml`.
pub fn published() -> toml::Table {
    let text = include_str!("../../../../reference/published.toml");
    toml::from_str(text).expect("published.toml is valid TOML")
}

/// A published model by name (`section` or `section.prefix`).
pub fn model(name: &str) -> StateSpace {
    state_space_from_toml(&published(), name).expect("published model is well formed")
}

/// A number array from a section of published.toml.
pub fn numbers(section: &str, key: &str) -> Vec<f64> {
    published()[section][key]
        .as_array()
        .expect("array")
        .iter()
        .map(|v| {
            v.as_float()
                .or(v.as_integer().map(|i| i as f64))
                .expect("number")
        })
        .collect()
}

/// `[[re, im], ...]` pairs from a section of published.toml.
pub fn pairs(section: &str, key: &str) -> Vec<(f64, f64)> {
    published()[section][key]
        .as_array()
        .expect("array")
        .iter()
        .map(|p| {
            let p = p.as_array().expect("pair");
            (p[0].as_float().expect("re"), p[1].as_float().expect("im"))
        })
        .collect()
}

/// A matrix from row vectors.
pub fn mat(rows: &[Vec<f64>]) -> Mat<f64> {
    Mat::from_fn(rows.len(), rows.first().map_or(0, Vec::len), |i, j| {
        rows[i][j]
    })
}
