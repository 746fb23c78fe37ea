//! `regroup paper`: reproduce the paper end to end and write the report.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use regroup_report::{StudyOptions, run, write_report};

use super::{print_json, print_text};
use crate::UsageError;
use crate::table::Table;

/// Arguments of `regroup paper`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The folder to write the report into (replaced whole when the run succeeds).
    #[arg(long, value_name = "DIR", default_value = "regroup-report")]
    out: PathBuf,
    /// Only these built-in cases, comma-separated (default: all twelve).
    #[arg(long, value_name = "NAMES", value_delimiter = ',')]
    cases: Vec<String>,
    /// Print results.json on stdout as well.
    #[arg(long)]
    json: bool,
}

/// Runs the study, writes the report and prints a summary.
pub fn run_paper(args: &Args) -> anyhow::Result<ExitCode> {
    for name in &args.cases {
        if regroup_core::find_builtin(name).is_none() || !name.starts_with("paper-") {
            return Err(UsageError(format!(
                "--cases: {name} is not one of the paper's cases (paper-s1-c1 ... paper-s6-c2); \
                 for any other scenario, `regroup report {name}` writes the same kind of report"
            ))
            .into());
        }
    }
    check_report_folder(&args.out)?;
    let command = std::iter::once("regroup".to_owned())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let options = StudyOptions {
        cases: args.cases.clone(),
        command,
        ..StudyOptions::default()
    };
    let cases = if args.cases.is_empty() {
        regroup_core::BUILTINS.len()
    } else {
        args.cases.len()
    };
    let bar = crate::progress::bar(
        regroup_report::study::progress_steps(cases) as u64,
        "{elapsed_precise} [{bar:40}] {pos}/{len} {msg}",
    );
    let started = Instant::now();
    let study = run(&options, &|step| {
        bar.set_message(step.to_owned());
        bar.inc(1);
    })?;
    let summary = write_report(&study, options.sim.dt * 1e3, &args.out)?;
    bar.finish_and_clear();

    let mut table = Table::new(&[
        "case", "planner", "D_T (m)", "paper", "KE (J)", "paper", "E (J)", "paper",
    ]);
    for c in &study.cases {
        for m in c.methods.iter().filter(|m| m.from_paper) {
            let paper = m.paper;
            let cell = |x: Option<f64>| x.map_or("-".to_owned(), |v| format!("{v:.4}"));
            table.row(vec![
                c.name.clone(),
                m.planner.name().to_owned(),
                format!("{:.4}", m.total_distance),
                cell(paper.map(|p| p.total_distance)),
                format!("{:.4}", m.kinetic_energy),
                cell(paper.map(|p| p.kinetic_energy)),
                format!("{:.4}", m.energy),
                cell(paper.map(|p| p.energy)),
            ]);
        }
    }
    if args.json {
        let text = std::fs::read_to_string(args.out.join("results.json"))?;
        let value: serde_json::Value = serde_json::from_str(&text)?;
        print_json(&value)?;
    } else {
        print_text(&table.render())?;
    }
    eprintln!(
        "D_T: {}/{} DOA/TOA values of Table 6 reproduced exactly, TPS {}/{}; KE median error {:.2} %, \
         E median error {:.2} % ({} predictions; TPS alone: KE {:.2} %, E {:.2} %); D_C {}/{} within \
         0.05 m (TPS {}/{}), {}/{} within 0.15 m; Table 7: a finite TPS lambda limit in {} of {} \
         cases (the paper: all).",
        summary.d_t_searches_reproduced,
        summary.d_t_searches_total,
        summary.d_t_tps_reproduced,
        summary.d_t_tps_total,
        100.0 * summary.kinetic_energy.median_relative_error,
        100.0 * summary.energy.median_relative_error,
        summary.energy.count,
        100.0 * summary.tps_kinetic_energy.median_relative_error,
        100.0 * summary.tps_energy.median_relative_error,
        summary.d_c_within_0_05,
        summary.d_c_total,
        summary.tps_d_c.1,
        summary.tps_d_c.0,
        summary.d_c_within_0_15,
        summary.d_c_total,
        summary.lambda_found,
        summary.lambda_cases,
    );
    crate::note!(
        "report written to {} in {:.1} s; open {}",
        args.out.display(),
        started.elapsed().as_secs_f64(),
        args.out.join("index.html").display()
    );
    Ok(ExitCode::SUCCESS)
}

/// The report replaces `out` whole, so `out` must be new, empty, or an earlier report (it has
/// `results.json` and `index.html`): never a file, stdout, or a folder of the user's own.
pub fn check_report_folder(out: &std::path::Path) -> anyhow::Result<()> {
    let refuse =
        |reason: &str| Err(UsageError(format!("--out {}: {reason}", out.display())).into());
    if out.as_os_str() == regroup_core::STDIN {
        return refuse(
            "the report is a folder of files; give a folder name (--json prints results.json on stdout)",
        );
    }
    if !out.exists() {
        // The folder is made at the end (missing parents too), from a sibling temporary one: a
        // path under a file, or under a folder that cannot be written, is the user's to mend
        // (exit 2), found before the work is done.
        let mut ancestor = out.parent();
        while let Some(a) = ancestor
            && !a.as_os_str().is_empty()
            && !a.exists()
        {
            ancestor = a.parent();
        }
        let existing = match ancestor {
            Some(a) if !a.as_os_str().is_empty() => a,
            _ => std::path::Path::new("."),
        };
        if !existing.is_dir() {
            return refuse(&format!("{} is a file, not a folder", existing.display()));
        }
        if let Err(error) = tempfile::tempdir_in(existing) {
            return refuse(&format!("cannot write in {}: {error}", existing.display()));
        }
        return Ok(());
    }
    if !out.is_dir() {
        return refuse("is a file; the report is written as a folder");
    }
    let empty = std::fs::read_dir(out).is_ok_and(|mut entries| entries.next().is_none());
    let earlier_report = out.join("results.json").is_file() && out.join("index.html").is_file();
    if empty || earlier_report {
        Ok(())
    } else {
        refuse(
            "is a folder that is not a regroup report; the report replaces its folder whole, so \
             give a new or empty folder (or an earlier report's)",
        )
    }
}
