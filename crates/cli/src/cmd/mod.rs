//! One module per subcommand: its arguments and its `run`.

pub mod bench;
pub mod generate;
pub mod live;
pub mod paper;
pub mod plan;
pub mod report;
pub mod scenarios;
pub mod show;
pub mod simulate;
pub mod view;

use std::io::Write;

/// Writes `value` as pretty JSON and a newline to stdout; refuses (writing nothing) if any
/// number in it is NaN or infinite, naming which.
pub fn print_json<T: serde::Serialize>(value: &T) -> anyhow::Result<()> {
    regroup_core::check_finite(value)?;
    let mut out = std::io::stdout().lock();
    serde_json::to_writer_pretty(&mut out, value)?;
    writeln!(out)?;
    Ok(())
}

/// Writes an output file through `write` so that it appears whole or not at all: into a
/// temporary file beside it, renamed over the target only when everything was written. `-`
/// writes to stdout instead. The file gets the mode a plain `create` would (0666 less the
/// umask), not the temporary file's private 0600.
///
/// A path that cannot be written is the user's to fix (exit 2), and the error names it as they
/// typed it, not the temporary file.
pub fn write_atomically(
    path: &std::path::Path,
    write: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    if path.as_os_str() == regroup_core::STDIN {
        let mut out = std::io::BufWriter::new(std::io::stdout().lock());
        write(&mut out)?;
        out.flush()?;
        return Ok(());
    }
    let refuse = |reason: String| {
        anyhow::Error::from(crate::UsageError(format!(
            "cannot write {}: {reason}",
            path.display()
        )))
    };
    check_output_path(path)?;
    let dir = output_folder(path);
    let mut builder = tempfile::Builder::new();
    builder.prefix(".regroup-");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        // The mode given to open(2), which the kernel reduces by the umask.
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut file = builder
        .tempfile_in(dir)
        .map_err(|e| refuse(io_reason(&e)))?;
    // Removed by the signal handler if the run is stopped while writing (see `main`).
    let _pending = regroup_core::pending::pending(file.path());
    {
        let mut out = std::io::BufWriter::new(file.as_file_mut());
        write(&mut out)?;
        out.flush().map_err(|e| refuse(io_reason(&e)))?;
    }
    file.persist(path)
        .map_err(|e| refuse(io_reason(&e.error)))?;
    Ok(())
}

/// The folder an output file goes into.
fn output_folder(path: &std::path::Path) -> &std::path::Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    }
}

/// Refuses, before any long work, an output path that cannot be written: a folder, or a file
/// in a folder that does not exist (exit 2, naming the path as typed). `-` (stdout) passes.
pub fn check_output_path(path: &std::path::Path) -> anyhow::Result<()> {
    if path.as_os_str() == regroup_core::STDIN {
        return Ok(());
    }
    let refuse = |reason: String| {
        anyhow::Error::from(crate::UsageError(format!(
            "cannot write {}: {reason}",
            path.display()
        )))
    };
    if path.is_dir() {
        return Err(refuse("it is a directory".into()));
    }
    let dir = output_folder(path);
    if dir.exists() && !dir.is_dir() {
        return Err(refuse(format!(
            "{} is a file, not a directory",
            dir.display()
        )));
    }
    if !dir.is_dir() {
        return Err(refuse(format!("there is no directory {}", dir.display())));
    }
    Ok(())
}

/// What the operating system said, without the path tempfile adds (which is not the user's).
fn io_reason(error: &std::io::Error) -> String {
    match error.raw_os_error() {
        Some(code) => {
            let text = std::io::Error::from_raw_os_error(code).to_string();
            // "Permission denied (os error 13)" -> "permission denied"
            let text = text.split(" (os error").next().unwrap_or(&text);
            text.to_lowercase()
        }
        None => error.kind().to_string(),
    }
}

/// Writes text to stdout; unlike `print!`, a closed pipe is an error to return, not a panic.
pub fn print_text(text: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())?;
    out.flush()?;
    Ok(())
}

/// Drone or slot numbers (1-based) as `1, 2, 5`, or `none`.
pub fn number_list(indices: &[usize]) -> String {
    if indices.is_empty() {
        return "none".to_owned();
    }
    indices
        .iter()
        .map(|&i| regroup_core::number(i).to_string())
        .collect::<Vec<_>>()
        .join(", ")
}
