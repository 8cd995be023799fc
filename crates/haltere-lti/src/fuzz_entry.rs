//! Entry points of the fuzz targets (`fuzz/fuzz_targets/`) and of the tests that replay their
//! committed corpus (`tests/fuzz_corpus.rs`), shared so the two cannot drift.
//!
//! Each function takes arbitrary bytes and must return without panicking whatever they are.
//! It panics only when a parser accepts an input that breaks the parser's own promise: that
//! is the bug the fuzzer looks for.

use crate::model::StateSpace;
use crate::table::state_space_from_toml;

/// Checks the promises of an accepted model: shapes that fit the names, finite entries.
fn check_model(ss: &StateSpace, what: &str) {
    let (n, m, p) = (ss.n_states(), ss.n_inputs(), ss.n_outputs());
    let shapes = [
        (ss.a.nrows(), ss.a.ncols(), n, n),
        (ss.b.nrows(), ss.b.ncols(), n, m),
        (ss.c.nrows(), ss.c.ncols(), p, n),
        (ss.d.nrows(), ss.d.ncols(), p, m),
    ];
    for (r, c, er, ec) in shapes {
        assert_eq!((r, c), (er, ec), "{what}: a matrix does not fit the names");
    }
    for mat in [&ss.a, &ss.b, &ss.c, &ss.d] {
        for j in 0..mat.ncols() {
            for i in 0..mat.nrows() {
                assert!(
                    mat[(i, j)].is_finite(),
                    "{what}: entry ({i}, {j}) not finite"
                );
            }
        }
    }
}

/// Same up to the rounding of a decimal round trip (exact with serde_json's
/// `float_roundtrip`, one unit in the last place without it).
fn close(x: f64, y: f64) -> bool {
    x == y || (x - y).abs() <= 4.0 * f64::EPSILON * x.abs().max(y.abs())
}

/// A model file (JSON): parsed as [`StateSpace::from_json_str`] does; an accepted model
/// is valid, writes, and reads back as the same model.
pub fn model_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(ss) = StateSpace::from_json_str(text) else {
        return;
    };
    check_model(&ss, "model");
    let back = match StateSpace::from_json_str(&ss.to_json_string()) {
        Ok(b) => b,
        Err(e) => panic!("an accepted model does not read back: {e}"),
    };
    assert_eq!(
        (
            &back.states,
            &back.inputs,
            &back.outputs,
            &back.units,
            &back.provenance
        ),
        (
            &ss.states,
            &ss.inputs,
            &ss.outputs,
            &ss.units,
            &ss.provenance
        )
    );
    for (x, y) in [
        (&ss.a, &back.a),
        (&ss.b, &back.b),
        (&ss.c, &back.c),
        (&ss.d, &back.d),
    ] {
        for j in 0..x.ncols() {
            for i in 0..x.nrows() {
                assert!(
                    close(x[(i, j)], y[(i, j)]),
                    "({i}, {j}): {} vs {}",
                    x[(i, j)],
                    y[(i, j)]
                );
            }
        }
    }
}

/// A TOML document of published models: every table `[s]` is read as the model `s`, and
/// every key `p_states` in it as the model `s.p`, as [`state_space_from_toml`] does; each
/// accepted model is valid.
pub fn table_toml(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(doc) = toml::from_str::<toml::Table>(text) else {
        return;
    };
    let mut names = Vec::new();
    for (section, v) in &doc {
        names.push(section.clone());
        if let Some(t) = v.as_table() {
            for key in t.keys() {
                if let Some(prefix) = key.strip_suffix("_states") {
                    names.push(format!("{section}.{prefix}"));
                }
            }
        }
    }
    names.push("no-such-table".into());
    for name in names {
        if let Ok(ss) = state_space_from_toml(&doc, &name) {
            check_model(&ss, &name);
        }
    }
}

/// Replays a committed fuzz corpus, `fuzz/corpus/<target>/` of the repository whose crate
/// lies at `manifest_dir`, through `entry`: the corpus replay tests of every crate call this
/// (a panic fails the test; each file's path is printed first, so a failure names it).
///
/// # Panics
/// When the folder is missing or empty, or `entry` panics.
pub fn replay_corpus(manifest_dir: &str, target: &str, entry: fn(&[u8])) {
    let dir = std::path::Path::new(manifest_dir)
        .join("../../fuzz/corpus")
        .join(target);
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{}: no corpus files", dir.display());
    for f in files {
        println!("{}", f.display());
        entry(&std::fs::read(&f).expect("readable corpus file"));
    }
}
