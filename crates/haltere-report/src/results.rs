//! `results.json`: every number of a run, under stable keys, so two runs can be diffed.
//!
//! The schema is documented in the crate docs ([`crate`]) and bumps
//! [`SCHEMA_VERSION`] on any change that renames or removes a field.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::compare::{Comparison, PoleComparison, Status};

/// The `schema` field of every results file.
pub const SCHEMA: &str = "haltere-results";
/// Version of the schema; bumped when a field is renamed or removed.
pub const SCHEMA_VERSION: u32 = 1;

/// Why a results file does not read back.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReadError {
    /// Not JSON, or not of the results schema (a field missing or of the wrong type).
    #[error("{source_name}: {message}")]
    Parse {
        /// The file (or `<string>`).
        source_name: String,
        /// What the parser said, with line and column.
        message: String,
    },
    /// The `schema` field names another schema.
    #[error("{source_name}: schema = {found:?}, expected {SCHEMA:?}")]
    Schema {
        /// The file.
        source_name: String,
        /// The schema found.
        found: String,
    },
    /// The file was written under a schema version this program does not read.
    #[error("{source_name}: schema_version = {found}, this program reads {SCHEMA_VERSION}")]
    Version {
        /// The file.
        source_name: String,
        /// The version found.
        found: u32,
    },
}

/// A figure of a study: an SVG document and what it shows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// File name beside `index.html` (`<study>-<name>.svg`).
    pub file: String,
    /// Caption.
    pub caption: String,
    /// The SVG text (not written to `results.json`).
    #[serde(skip)]
    pub svg: String,
}

/// Whether a study ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StudyStatus {
    /// Ran to the end.
    Ok,
    /// Stopped with an error (see `error`).
    Failed,
}

/// Everything one study produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyResult {
    /// Study name (the TOML file's stem).
    pub name: String,
    /// Title.
    pub title: String,
    /// Chapter of the dissertation.
    pub chapter: u32,
    /// Ran or failed.
    pub status: StudyStatus,
    /// The error chain of a failed study.
    pub error: Option<String>,
    /// Published numbers against ours.
    pub comparisons: Vec<Comparison>,
    /// Published pole sets against ours.
    pub poles: Vec<PoleComparison>,
    /// Further numbers of ours without a published counterpart, by key. A non-finite
    /// value (a Cramer-Rao bound of an unidentifiable parameter) is left out of the file:
    /// the map holds numbers only, so `null` would not read back.
    #[serde(serialize_with = "finite_numbers")]
    pub numbers: BTreeMap<String, f64>,
    /// Figures.
    pub figures: Vec<Figure>,
    /// Notes for the reader: method, settings, caveats.
    pub notes: Vec<String>,
}

impl StudyResult {
    /// An empty, successful result.
    pub fn new(name: &str, title: &str, chapter: u32) -> Self {
        Self {
            name: name.into(),
            title: title.into(),
            chapter,
            status: StudyStatus::Ok,
            error: None,
            comparisons: Vec::new(),
            poles: Vec::new(),
            numbers: BTreeMap::new(),
            figures: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// A failed study and its error.
    pub fn failed(name: &str, title: &str, chapter: u32, error: String) -> Self {
        Self {
            status: StudyStatus::Failed,
            error: Some(error),
            ..Self::new(name, title, chapter)
        }
    }

    /// Records a number under `study/key`; a non-finite value is not recorded (a number
    /// that does not exist is absent from `results.json`, not `null`).
    pub fn number(&mut self, key: &str, value: f64) {
        if value.is_finite() {
            self.numbers.insert(format!("{}/{key}", self.name), value);
        }
    }

    /// Adds a comparison; its key is prefixed with the study name.
    pub fn compare(&mut self, mut c: Comparison) {
        c.key = format!("{}/{}", self.name, c.key);
        self.comparisons.push(c);
    }

    /// Adds a pole comparison; its key is prefixed with the study name.
    pub fn compare_poles(&mut self, mut p: PoleComparison) {
        p.key = format!("{}/{}", self.name, p.key);
        self.poles.push(p);
    }

    /// Adds a figure named `<study>-<name>.svg`.
    pub fn figure(&mut self, name: &str, caption: &str, svg: String) {
        self.figures.push(Figure {
            file: format!("{}-{name}.svg", self.name),
            caption: caption.into(),
            svg,
        });
    }
}

/// Writes the finite entries of a number map (JSON has no NaN or infinity).
fn finite_numbers<S: serde::Serializer>(
    numbers: &BTreeMap<String, f64>,
    serializer: S,
) -> Result<S::Ok, S::Error> {
    serializer.collect_map(numbers.iter().filter(|(_, v)| v.is_finite()))
}

/// Counts of statuses over every comparison and pole comparison.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Summary {
    /// Studies that ran.
    pub studies_ok: usize,
    /// Studies that failed.
    pub studies_failed: usize,
    /// Comparisons (numbers and pole sets) by status label.
    pub by_status: BTreeMap<String, usize>,
}

/// A whole run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// [`SCHEMA_VERSION`].
    pub schema_version: u32,
    /// Version of the program that wrote the file.
    pub haltere_version: String,
    /// The published-numbers file compared against.
    pub published_file: String,
    /// Status counts.
    pub summary: Summary,
    /// The studies, in run order.
    pub studies: Vec<StudyResult>,
}

impl Results {
    /// Gathers studies and counts their statuses.
    pub fn new(haltere_version: &str, published_file: &str, studies: Vec<StudyResult>) -> Self {
        let mut summary = Summary::default();
        for s in Status::ALL {
            summary.by_status.insert(s.label().into(), 0);
        }
        for st in &studies {
            match st.status {
                StudyStatus::Ok => summary.studies_ok += 1,
                StudyStatus::Failed => summary.studies_failed += 1,
            }
            let statuses = st
                .comparisons
                .iter()
                .map(|c| c.status)
                .chain(st.poles.iter().map(|p| p.status));
            for s in statuses {
                *summary.by_status.entry(s.label().into()).or_default() += 1;
            }
        }
        Self {
            schema: SCHEMA.into(),
            schema_version: SCHEMA_VERSION,
            haltere_version: haltere_version.into(),
            published_file: published_file.into(),
            summary,
            studies,
        }
    }

    /// Reads a results file written by [`Results::to_json_string`]; `source` names it in
    /// errors. Figures come back without their SVG text, which the file does not hold, and
    /// a number written as `null` (not finite) comes back as NaN.
    ///
    /// # Errors
    /// [`ReadError::Parse`] for malformed JSON or a field of the wrong type,
    /// [`ReadError::Schema`] and [`ReadError::Version`] for a file of another schema.
    pub fn from_json_str(text: &str, source: &str) -> Result<Self, ReadError> {
        let r: Self = serde_json::from_str(text).map_err(|e| ReadError::Parse {
            source_name: source.to_string(),
            message: e.to_string(),
        })?;
        if r.schema != SCHEMA {
            return Err(ReadError::Schema {
                source_name: source.to_string(),
                found: r.schema,
            });
        }
        if r.schema_version != SCHEMA_VERSION {
            return Err(ReadError::Version {
                source_name: source.to_string(),
                found: r.schema_version,
            });
        }
        Ok(r)
    }

    /// Pretty JSON with a trailing newline.
    pub fn to_json_string(&self) -> String {
        let mut s = serde_json::to_string_pretty(self)
            .expect("results hold only strings, numbers and maps with string keys");
        s.push('\n');
        s
    }
}
