//! `regroup generate`: a test formation of any size, written as a scenario file.

use std::path::PathBuf;
use std::process::ExitCode;

use regroup_core::generate::{GenerateError, GenerateOptions, Shape, generate, least_spacing};
use regroup_core::spec::DEFAULT_DRONE_RADIUS;
use regroup_core::{Format, Scenario};

use super::write_atomically;
use crate::UsageError;

fn parse_shape(name: &str) -> Result<Shape, String> {
    Shape::from_name(name)
        .ok_or_else(|| format!("unknown shape {name:?}: grid, ring, random, sphere or lattice"))
}

/// Where the failures are, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Failure {
    /// Drones anywhere in the formation.
    Random,
    /// One contiguous region of the formation.
    Cluster,
}

/// Arguments of `regroup generate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// grid, ring, random (a jittered grid), sphere or lattice (a cube; both 3D).
    #[arg(value_parser = parse_shape)]
    shape: Shape,
    /// Number of drones (slots).
    #[arg(long, short, allow_hyphen_values = true)]
    n: usize,
    /// Distance between the closest two slots, m (random: the width of the jittered grid's
    /// cells; its slots keep at least 0.4 of it).
    #[arg(long, short, default_value_t = 4.0, allow_hyphen_values = true)]
    spacing: f64,
    /// Fraction of the drones that fail, in [0, 1).
    #[arg(long, default_value_t = 0.1, allow_hyphen_values = true)]
    fail_fraction: f64,
    /// Which drones fail: `random` (anywhere) or `cluster` (one contiguous region: the slots
    /// nearest to one drawn at random).
    #[arg(long, value_enum, default_value = "random")]
    failure: Failure,
    /// Seed of the random choices.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The scenario file to write (.toml or .json; `-` for TOML on stdout).
    #[arg(long, short)]
    output: PathBuf,
}

/// Generates and writes a scenario.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let to_stdout = args.output.as_os_str() == regroup_core::STDIN;
    let format = if to_stdout {
        Format::Toml
    } else {
        // The write would refuse a folder too, but only after the extension's check, which
        // would say "unknown file extension" of a folder's name.
        super::check_output_path(&args.output)?;
        Format::of_path(&args.output)?
    };
    // The slots must be more than 2 r_d apart; said in terms of the flag rather than of the
    // keys of a file the user never wrote.
    let least = least_spacing(args.shape, DEFAULT_DRONE_RADIUS);
    if args.spacing.is_finite() && args.spacing > 0.0 && args.spacing <= least {
        return Err(UsageError(format!(
            "--spacing must be more than {least} m for {}: slots must stay more than 2 r_d = {} m \
             apart{}, not {}",
            args.shape.name(),
            2.0 * DEFAULT_DRONE_RADIUS,
            if args.shape == Shape::Random {
                ", and a jittered grid keeps only 0.4 of its spacing"
            } else {
                ""
            },
            args.spacing
        ))
        .into());
    }
    if let Some(path) = (!to_stdout).then_some(&args.output) {
        super::check_output_path(path)?;
    }
    let spec = generate(&GenerateOptions {
        shape: args.shape,
        drones: args.n,
        spacing: args.spacing,
        fail_fraction: args.fail_fraction,
        seed: args.seed,
    })
    .map_err(|e| {
        // The library names its option fields; the user typed flags.
        let flag = match e.option() {
            "drones" => "--n",
            "spacing" => "--spacing",
            "fail_fraction" => "--fail-fraction",
            other => other,
        };
        match e {
            GenerateError::InvalidOption { reason, .. } => UsageError(format!("{flag} {reason}")),
            other => UsageError(other.to_string()),
        }
    })?;
    let mut spec = spec;
    if args.failure == Failure::Cluster {
        regroup_core::generate::cluster_failures(&mut spec, args.seed);
    }
    // The same validation as any file gets, before anything is written.
    let name = spec.name.clone().unwrap_or_default();
    let scenario = Scenario::from_spec(spec.clone(), "generate", &name)?;
    regroup_core::check_finite(&spec)?;
    let text = match format {
        Format::Toml => toml::to_string(&spec)?,
        Format::Json => serde_json::to_string_pretty(&spec)?,
    };
    write_atomically(&args.output, |out| Ok(out.write_all(text.as_bytes())?))?;
    crate::note!(
        "regroup: wrote {} ({} drone{}, {} failed) to {}",
        scenario.name(),
        scenario.drone_count(),
        if scenario.drone_count() == 1 { "" } else { "s" },
        scenario.failed().len(),
        if to_stdout {
            "stdout".into()
        } else {
            args.output.display().to_string()
        }
    );
    Ok(ExitCode::SUCCESS)
}
