//! Writing results safely: never a partial file, never a silent overwrite, no panic on a
//! closed pipe.

/// Appends a formatted line to a `String` buffer.
macro_rules! outln {
    ($o:expr) => {
        $o.push('\n')
    };
    ($o:expr, $($t:tt)*) => {{
        use std::fmt::Write as _;
        writeln!($o, $($t)*).expect("writing to a String cannot fail");
    }};
}

/// Appends formatted text to a `String` buffer.
macro_rules! out {
    ($o:expr, $($t:tt)*) => {{
        use std::fmt::Write as _;
        write!($o, $($t)*).expect("writing to a String cannot fail");
    }};
}

pub(crate) use {out, outln};

use std::path::Path;

use anyhow::{Context, Result, bail};

/// Writes `contents` to `path` through a temporary file in the same folder and a rename, so a
/// failure leaves no partial file. An existing file is replaced only when `force` is set.
pub fn write_new_file(path: &Path, contents: &str, force: bool) -> Result<()> {
    if path.exists() && !force {
        bail!(
            "{} already exists; pass --force to overwrite it",
            path.display()
        );
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    let name = path
        .file_name()
        .with_context(|| format!("{} is not a file path", path.display()))?;
    let tmp = dir.join(format!(".{}.partial", name.to_string_lossy()));
    std::fs::write(&tmp, contents).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("moving into {}", path.display()))?;
    Ok(())
}

/// Prints text to standard output; a closed pipe (`haltere ... | head`) ends the output
/// quietly instead of aborting the program.
pub fn print(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => other.context("writing to standard output"),
    }
}
