//! One module per subcommand: its arguments and its `run`.

pub mod bench;
pub mod generate;
pub mod paper;
pub mod plan;
pub mod scenarios;
pub mod show;
pub mod simulate;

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

/// Writes a file through `write` so that it appears whole or not at all: into a temporary file
/// beside it, renamed over the target only when everything was written.
pub fn write_atomically(
    path: &std::path::Path,
    write: impl FnOnce(&mut dyn Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    use anyhow::Context;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    };
    let mut file = tempfile::NamedTempFile::new_in(dir)
        .with_context(|| format!("cannot create a file in {}", dir.display()))?;
    {
        let mut out = std::io::BufWriter::new(file.as_file_mut());
        write(&mut out)?;
        out.flush()?;
    }
    file.persist(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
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
