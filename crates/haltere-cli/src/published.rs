//! The published numbers of the dissertation, and loading a model from a file or from them.
//!
//! The repository's `reference/published.toml` is embedded in the binary, so a fresh clone
//! (or an installed binary) needs nothing beside it. `--published FILE`, or the
//! `HALTERE_PUBLISHED` variable, names another copy to use instead; the report names the copy
//! it used ("embedded", or the path).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use haltere_lti::StateSpace;

/// The environment variable that names another published-numbers file.
pub const ENV_VAR: &str = "HALTERE_PUBLISHED";

/// The repository's published numbers, embedded.
pub const EMBEDDED: &str = include_str!("../../../reference/published.toml");

/// Where the published numbers come from: `--published FILE`, else `$HALTERE_PUBLISHED`,
/// else the embedded copy.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct Source {
    /// Published-numbers TOML to compare against instead of the embedded copy
    /// (default: the environment variable HALTERE_PUBLISHED, else the embedded copy).
    #[arg(long = "published", value_name = "FILE", env = ENV_VAR)]
    pub file: Option<PathBuf>,
}

/// The published numbers, parsed, with the name of the copy they came from.
#[derive(Debug, Clone)]
pub struct Published {
    /// "embedded", or the file's path.
    pub source: String,
    /// The parsed document.
    pub doc: toml::Table,
}

impl Source {
    /// Reads and parses the chosen copy.
    ///
    /// # Errors
    /// A named file that is missing, unreadable or malformed.
    pub fn load(&self) -> Result<Published> {
        match &self.file {
            None => Ok(Published {
                source: "embedded".into(),
                doc: toml::from_str(EMBEDDED).context("parsing the embedded published.toml")?,
            }),
            Some(p) => read(p),
        }
    }
}

/// Reads a published-numbers file.
fn read(path: &Path) -> Result<Published> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading published numbers {}", path.display()))?;
    let doc = toml::from_str(&text)
        .with_context(|| format!("parsing published numbers {}", path.display()))?;
    Ok(Published {
        source: path.display().to_string(),
        doc,
    })
}

/// Loads `published:<section>[.<prefix>]` (from `source`) or a model file.
///
/// # Errors
/// Unreadable or malformed files, unknown sections, shape and name errors.
pub fn load_model(spec: &str, source: &Source) -> Result<StateSpace> {
    if let Some(name) = spec.strip_prefix("published:") {
        let published = source.load()?;
        let ss = haltere_lti::table::state_space_from_toml(&published.doc, name)
            .with_context(|| format!("published numbers ({})", published.source))?;
        return Ok(ss);
    }
    Ok(StateSpace::read(Path::new(spec))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_copy_parses_and_names_itself() {
        let p = Source::default().load().expect("embedded copy parses");
        assert_eq!(p.source, "embedded");
        assert!(p.doc.contains_key("hover_longitudinal_haltere_on"));
    }

    #[test]
    fn a_named_file_overrides_the_embedded_copy() {
        let dir = std::env::temp_dir().join(format!("haltere-published-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let file = dir.join("p.toml");
        std::fs::write(&file, "[only]\nx = 1.0\n").expect("temp file");
        let p = Source {
            file: Some(file.clone()),
        }
        .load()
        .expect("file parses");
        assert_eq!(p.source, file.display().to_string());
        assert!(p.doc.contains_key("only"));
        let missing = Source {
            file: Some(dir.join("missing.toml")),
        }
        .load()
        .expect_err("a missing file is an error");
        assert!(format!("{missing:#}").contains("missing.toml"));
        std::fs::remove_dir_all(&dir).expect("cleanup");
    }
}
