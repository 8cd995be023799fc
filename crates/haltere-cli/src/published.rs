//! Where the published numbers live, and loading a model from a file or from them.
//!
//! `--model published:<section>[.<prefix>]` reads a model from `published.toml`: the file
//! named by `HALTERE_PUBLISHED`, else `shared/reference/published.toml` next to an ancestor
//! of the current directory or of this crate's source (the repository sits beside
//! `shared/`, so this is `../shared/reference/published.toml` from its root).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use haltere_lti::StateSpace;

/// The environment variable that names the published-numbers file.
pub const ENV_VAR: &str = "HALTERE_PUBLISHED";

/// The file's place relative to an ancestor directory.
const RELATIVE: &str = "shared/reference/published.toml";

/// The first `shared/reference/published.toml` found beside `start` or one of its ancestors.
pub fn find_from(start: &Path) -> Option<PathBuf> {
    start
        .ancestors()
        .map(|d| d.join(RELATIVE))
        .find(|p| p.is_file())
}

/// The published-numbers file: `$HALTERE_PUBLISHED`, else found from the current directory,
/// else from this crate's source directory.
///
/// # Errors
/// When `HALTERE_PUBLISHED` names a missing file, or no file is found.
pub fn published_path() -> Result<PathBuf> {
    if let Some(p) = std::env::var_os(ENV_VAR) {
        let p = PathBuf::from(p);
        if !p.is_file() {
            bail!("{ENV_VAR}={} is not a file", p.display());
        }
        return Ok(p);
    }
    let cwd = std::env::current_dir().ok();
    cwd.as_deref()
        .and_then(find_from)
        .or_else(|| find_from(Path::new(env!("CARGO_MANIFEST_DIR"))))
        .with_context(|| {
            format!("no {RELATIVE} beside the current directory or its ancestors; set {ENV_VAR}")
        })
}

/// Loads `published:<section>[.<prefix>]` or a model file.
///
/// # Errors
/// Unreadable or malformed files, unknown sections, shape and name errors.
pub fn load_model(spec: &str) -> Result<StateSpace> {
    if let Some(name) = spec.strip_prefix("published:") {
        let path = published_path()?;
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let doc: toml::Table =
            toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        let ss = haltere_lti::table::state_space_from_toml(&doc, name)
            .with_context(|| format!("{}", path.display()))?;
        return Ok(ss);
    }
    Ok(StateSpace::read(Path::new(spec))?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_file_from_a_nested_directory() {
        let root = std::env::temp_dir().join(format!("haltere-published-{}", std::process::id()));
        let nested = root.join("repo/crates/x");
        std::fs::create_dir_all(&nested).expect("temp dir");
        std::fs::create_dir_all(root.join("shared/reference")).expect("temp dir");
        let file = root.join(RELATIVE);
        std::fs::write(&file, "").expect("temp file");
        assert_eq!(find_from(&nested), Some(file));
        std::fs::remove_dir_all(&root).expect("cleanup");
    }
}
