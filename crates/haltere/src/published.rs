//! The dissertation's published numbers (Faruque 2011), and typed access to them.
//!
//! The repository's `reference/published.toml` is embedded in the library ([`EMBEDDED`]), so
//! a fresh clone or an installed binary needs nothing beside it. [`Published::from_file`]
//! reads another copy; a report names the copy it compared against ([`Published::source`]:
//! "embedded", or the path). Every entry of the file names its source (equation, table or
//! figure), and the signs that had to be inferred are listed under `signs_inferred`.
//!
//! The accessors ([`num`], [`nums`], [`poles`], [`model`], ...) take the parsed document and
//! fail with an error naming the section and key, never a panic.

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use haltere_lti::StateSpace;
use num_complex::Complex64;

/// The environment variable that front ends read for another published-numbers file.
pub const ENV_VAR: &str = "HALTERE_PUBLISHED";

/// The repository's published numbers, embedded.
pub const EMBEDDED: &str = include_str!("../../../reference/published.toml");

/// The published numbers, parsed, with the name of the copy they came from.
#[derive(Debug, Clone)]
pub struct Published {
    /// "embedded", or the file's path.
    pub source: String,
    /// The parsed document.
    pub doc: toml::Table,
}

impl Published {
    /// The embedded copy.
    ///
    /// ```
    /// let p = haltere::published::Published::embedded();
    /// assert_eq!(p.source, "embedded");
    /// let xu = haltere::published::num(&p.doc, "hover_longitudinal_haltere_on", "table_3_5.Xu");
    /// assert!(xu.is_err(), "a [value, CR %, insensitivity %] entry is not one number");
    /// ```
    pub fn embedded() -> Self {
        Self {
            source: "embedded".into(),
            doc: toml::from_str(EMBEDDED).expect("the embedded published.toml is valid TOML"),
        }
    }

    /// Another copy, read from a file.
    ///
    /// # Errors
    /// A missing, unreadable or malformed file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading published numbers {}", path.display()))?;
        let doc = toml::from_str(&text)
            .with_context(|| format!("parsing published numbers {}", path.display()))?;
        Ok(Self {
            source: path.display().to_string(),
            doc,
        })
    }

    /// The file at `path` when given, else the embedded copy.
    ///
    /// # Errors
    /// As [`Published::from_file`].
    pub fn load(path: Option<&Path>) -> Result<Self> {
        path.map_or_else(|| Ok(Self::embedded()), Self::from_file)
    }
}

/// Loads `published:<section>[.<prefix>]` from `published`, or a model file by path.
///
/// ```
/// use haltere::published::{Published, load_model};
/// let ss = load_model("published:hover_longitudinal_haltere_on", &Published::embedded())?;
/// assert_eq!(ss.states, ["u", "w", "q", "theta"]);
/// # Ok::<(), anyhow::Error>(())
/// ```
///
/// # Errors
/// Unreadable or malformed files, unknown sections, shape and name errors.
pub fn load_model(spec: &str, published: &Published) -> Result<StateSpace> {
    if let Some(name) = spec.strip_prefix("published:") {
        return model(&published.doc, name)
            .with_context(|| format!("published numbers ({})", published.source));
    }
    Ok(StateSpace::read(Path::new(spec))?)
}

fn section<'a>(doc: &'a toml::Table, sec: &str) -> Result<&'a toml::Table> {
    doc.get(sec)
        .and_then(toml::Value::as_table)
        .with_context(|| format!("published.toml has no [{sec}]"))
}

fn as_f64(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// A value `doc[sec][key]` (dotted keys descend into inline tables).
pub fn value<'a>(doc: &'a toml::Table, sec: &str, key: &str) -> Result<&'a toml::Value> {
    let mut t = section(doc, sec)?;
    let mut parts = key.split('.').peekable();
    loop {
        let k = parts.next().ok_or_else(|| anyhow!("empty key"))?;
        let v = t
            .get(k)
            .with_context(|| format!("published.toml [{sec}] has no {key}"))?;
        if parts.peek().is_none() {
            return Ok(v);
        }
        t = v
            .as_table()
            .with_context(|| format!("[{sec}] {key}: {k} is not a table"))?;
    }
}

/// A number `doc[sec][key]`.
pub fn num(doc: &toml::Table, sec: &str, key: &str) -> Result<f64> {
    as_f64(value(doc, sec, key)?).with_context(|| format!("[{sec}] {key} is not a number"))
}

/// An array of numbers.
pub fn nums(doc: &toml::Table, sec: &str, key: &str) -> Result<Vec<f64>> {
    value(doc, sec, key)?
        .as_array()
        .with_context(|| format!("[{sec}] {key} is not an array"))?
        .iter()
        .map(|v| as_f64(v).with_context(|| format!("[{sec}] {key}: {v} is not a number")))
        .collect()
}

/// The `i`-th of a per-speed array `[sec] key`, which must hold one number per entry of
/// `[sec] speeds` (`n_speeds`).
pub fn per_speed(
    doc: &toml::Table,
    sec: &str,
    key: &str,
    n_speeds: usize,
    i: usize,
) -> Result<f64> {
    let v = nums(doc, sec, key)?;
    if v.len() != n_speeds {
        bail!(
            "[{sec}] {key} has {} values; it needs one per entry of [{sec}] speeds ({n_speeds})",
            v.len()
        );
    }
    v.get(i)
        .copied()
        .with_context(|| format!("[{sec}] {key}: no value for speed index {i}"))
}

/// An array of strings.
pub fn strings(doc: &toml::Table, sec: &str, key: &str) -> Result<Vec<String>> {
    value(doc, sec, key)?
        .as_array()
        .with_context(|| format!("[{sec}] {key} is not an array"))?
        .iter()
        .map(|v| {
            v.as_str()
                .map(str::to_string)
                .with_context(|| format!("[{sec}] {key}: {v} is not a string"))
        })
        .collect()
}

/// Poles `[[re, im], ...]`.
pub fn poles(doc: &toml::Table, sec: &str, key: &str) -> Result<Vec<Complex64>> {
    value(doc, sec, key)?
        .as_array()
        .with_context(|| format!("[{sec}] {key} is not an array"))?
        .iter()
        .map(|p| {
            let xs: Vec<f64> = p
                .as_array()
                .map(|a| a.iter().filter_map(as_f64).collect())
                .unwrap_or_default();
            match xs.as_slice() {
                [re, im] => Ok(Complex64::new(*re, *im)),
                _ => Err(anyhow!("[{sec}] {key}: {p} is not [re, im]")),
            }
        })
        .collect()
}

/// A published model.
pub fn model(doc: &toml::Table, name: &str) -> Result<StateSpace> {
    Ok(haltere_lti::table::state_space_from_toml(doc, name)?)
}

/// `(value, Cramer-Rao %)` of a Table 3.5 / 4.2 / 6.1 style entry.
pub fn cr_entry(doc: &toml::Table, sec: &str, table: &str, name: &str) -> Result<(f64, f64)> {
    let v = nums(doc, sec, &format!("{table}.{name}"))?;
    match v.as_slice() {
        [x, cr, ..] => Ok((*x, *cr)),
        _ => bail!("[{sec}] {table}.{name} needs [value, CR %, ...]"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_copy_parses_and_names_itself() {
        let p = Published::embedded();
        assert_eq!(p.source, "embedded");
        let printed = poles(&p.doc, "hover_longitudinal_haltere_on", "eigenvalues").expect("poles");
        assert_eq!(printed.len(), 4);
    }

    #[test]
    fn a_named_file_overrides_the_embedded_copy() {
        let dir = std::env::temp_dir().join(format!("haltere-published-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let file = dir.join("p.toml");
        std::fs::write(&file, "[only]\nx = 1.0\n").expect("temp file");
        let p = Published::load(Some(&file)).expect("file parses");
        assert_eq!(p.source, file.display().to_string());
        assert_eq!(num(&p.doc, "only", "x").expect("x"), 1.0);
        let missing = Published::load(Some(&dir.join("missing.toml")))
            .expect_err("a missing file is an error");
        assert!(format!("{missing:#}").contains("missing.toml"));
        std::fs::remove_dir_all(&dir).expect("cleanup");
    }

    #[test]
    fn accessors_name_the_section_and_key() {
        let doc: toml::Table =
            toml::from_str("[s]\nspeeds = [0.0, 1.0]\nk = [1.0]\nt = \"x\"\n").expect("toml");
        let e = per_speed(&doc, "s", "k", 2, 1).expect_err("short table");
        assert!(format!("{e}").contains("[s] k has 1 values"), "{e}");
        let e = num(&doc, "s", "t").expect_err("not a number");
        assert!(format!("{e}").contains("[s] t"), "{e}");
        assert!(format!("{}", num(&doc, "nope", "t").expect_err("no section")).contains("[nope]"));
    }
}
