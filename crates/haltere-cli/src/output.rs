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

pub use haltere::io::write_new_file;

use anyhow::{Context, Result};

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
