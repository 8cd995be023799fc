//! Models from TOML tables, such as the published matrices of `published.toml`.
//!
//! A table holds `states`, `A` and, optionally, `inputs` and `B` (no inputs when absent);
//! matrices are arrays of rows. A name `section.prefix` reads the keys `prefix_states`,
//! `prefix_inputs`, `prefix_A`, `prefix_B` of `[section]` (e.g.
//! `hover_lateral_haltere_on.roll` reads `roll_A` and `roll_B`).

use faer::Mat;

use crate::error::AnalysisError;
use crate::model::{StateSpace, mat_from_rows};

fn table_err(table: &str, message: String) -> AnalysisError {
    AnalysisError::Table {
        table: table.to_string(),
        message,
    }
}

fn names(where_: &str, v: &toml::Value, key: &str) -> Result<Vec<String>, AnalysisError> {
    let arr = v
        .as_array()
        .ok_or_else(|| table_err(where_, format!("{key} must be an array of strings")))?;
    arr.iter()
        .map(|x| {
            x.as_str()
                .map(str::to_string)
                .ok_or_else(|| table_err(where_, format!("{key}: {x} is not a string")))
        })
        .collect()
}

fn rows(where_: &str, v: &toml::Value, key: &str) -> Result<Vec<Vec<f64>>, AnalysisError> {
    let bad = || {
        table_err(
            where_,
            format!("{key} must be an array of arrays of numbers"),
        )
    };
    v.as_array()
        .ok_or_else(bad)?
        .iter()
        .map(|r| {
            r.as_array()
                .ok_or_else(bad)?
                .iter()
                .map(|x| match x {
                    toml::Value::Float(f) => Ok(*f),
                    toml::Value::Integer(i) => Ok(*i as f64),
                    _ => Err(bad()),
                })
                .collect()
        })
        .collect()
}

/// The model named `section` or `section.prefix` in a parsed TOML document.
///
/// # Errors
/// [`AnalysisError::Table`] for a missing section or key or a value of the wrong type;
/// shape and name errors of [`StateSpace::new`] (naming the matrix).
pub fn state_space_from_toml(doc: &toml::Table, name: &str) -> Result<StateSpace, AnalysisError> {
    let (section, prefix) = match name.split_once('.') {
        Some((s, p)) => (s, format!("{p}_")),
        None => (name, String::new()),
    };
    let table = doc
        .get(section)
        .and_then(toml::Value::as_table)
        .ok_or_else(|| {
            let known: Vec<&str> = doc
                .iter()
                .filter(|(_, v)| v.is_table())
                .map(|(k, _)| k.as_str())
                .collect();
            table_err(
                name,
                format!("no table [{section}]; the file has {known:?}"),
            )
        })?;
    let get = |k: &str| table.get(&format!("{prefix}{k}"));
    let need = |k: &str| get(k).ok_or_else(|| table_err(name, format!("missing key {prefix}{k}")));
    let states = names(name, need("states")?, "states")?;
    let inputs = match get("inputs") {
        Some(v) => names(name, v, "inputs")?,
        None => vec![],
    };
    let (n, m) = (states.len(), inputs.len());
    let a = mat_from_rows("A", &rows(name, need("A")?, "A")?, n, n)?;
    let b = match get("B") {
        Some(v) => mat_from_rows("B", &rows(name, v, "B")?, n, m)?,
        None if m == 0 => Mat::zeros(n, 0),
        None => {
            return Err(table_err(
                name,
                format!("inputs given but {prefix}B missing"),
            ));
        }
    };
    let mut ss = StateSpace::new(a, b, states, inputs)?;
    ss.provenance.insert("condition".into(), name.to_string());
    ss.provenance.insert("method".into(), "published".into());
    if let Some(src) = table.get("source").and_then(toml::Value::as_str) {
        ss.provenance.insert("source".into(), src.to_string());
    }
    Ok(ss)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefixed_and_plain_tables() {
        let doc: toml::Table = toml::from_str(
            r#"[m]
source = "eq 1"
states = ["x", "y"]
inputs = ["d"]
A = [[-1, 0.5], [0.0, -2.0]]
B = [[1.0], [0]]
r_states = ["x"]
r_A = [[-3.0]]
"#,
        )
        .expect("valid toml");
        let ss = state_space_from_toml(&doc, "m").expect("plain");
        assert_eq!(ss.a[(0, 1)], 0.5);
        assert_eq!(ss.provenance["source"], "eq 1");
        let r = state_space_from_toml(&doc, "m.r").expect("prefixed");
        assert_eq!((r.n_states(), r.n_inputs()), (1, 0));
        let e = state_space_from_toml(&doc, "n").unwrap_err().to_string();
        assert!(e.contains("no table [n]"), "{e}");
        let e = state_space_from_toml(&doc, "m.q").unwrap_err().to_string();
        assert!(e.contains("missing key q_states"), "{e}");
    }
}
