//! Writing the report folder: index.html, results.json, one CSV per table, the SVG figures.
//! Everything is written into a temporary folder beside the target and renamed into place at the
//! end, so a failed run never leaves a half-written report.

use std::path::{Path, PathBuf};

use minijinja::{Environment, context};
use serde::Serialize;

use crate::figures::{FigureError, formation_figure, indices_figure, stiff_tps_figure};
use crate::study::{PaperRow, StiffTps, Study};
use crate::summary::{D_T_TOLERANCE, Finding, Summary, findings, format_lambda, summarise};

/// Why the report could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReportError {
    /// A file could not be written.
    #[error("{}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },
    /// A figure failed.
    #[error(transparent)]
    Figure(#[from] FigureError),
    /// The template failed.
    #[error("the HTML template failed")]
    Template(#[from] minijinja::Error),
    /// A CSV writer failed.
    #[error("writing a CSV table failed")]
    Csv(#[from] csv::Error),
    /// A number to be written is not finite.
    #[error("{0} is not a finite number; nothing was written")]
    NotFinite(String),
    /// A flight's player page could not be made.
    #[error("the player of {case}: {reason}")]
    Player {
        /// The case.
        case: String,
        /// Why.
        reason: String,
    },
}

/// results.json: the study, its summary and its findings.
#[derive(Serialize)]
pub struct Results<'a> {
    /// Everything measured.
    pub study: &'a Study,
    /// The headline numbers.
    pub summary: &'a Summary,
    /// Where this reading differs from the paper.
    pub findings: &'a [Finding],
}

#[derive(Serialize)]
struct Table6Row {
    case: String,
    method: String,
    d_t: f64,
    paper: Option<PaperRow>,
    d_t_diff: f64,
    d_t_exact: bool,
    ke: f64,
    ke_error: f64,
    e: f64,
    e_error: f64,
    min_separation: f64,
    settle: f64,
}

#[derive(Serialize)]
struct PairCell {
    ours: f64,
    paper: String,
    class: &'static str,
}

#[derive(Serialize)]
struct PairRow {
    case: String,
    p: usize,
    q: usize,
    methods: Vec<PairCell>,
}

#[derive(Serialize)]
struct FigureEntry {
    file: String,
    svg: String,
    caption: String,
    /// The case's players, one per planner.
    players: Vec<PlayerLink>,
}

/// A link to one flight's player page.
#[derive(Serialize)]
struct PlayerLink {
    planner: &'static str,
    file: String,
}

fn table6_rows(study: &Study) -> Vec<Table6Row> {
    let mut rows = Vec::new();
    for c in &study.cases {
        for m in &c.methods {
            let paper = m.paper;
            rows.push(Table6Row {
                case: c.name.clone(),
                method: m.planner.name().to_uppercase(),
                d_t: m.total_distance,
                paper,
                // To the table's 4 decimals, and a difference that rounds to zero is 0, not
                // -0.0 (the paper prints D_T to 4 decimals, so ours differs from it by up to
                // 5e-5 in the fifth).
                d_t_diff: paper.map_or(0.0, |p| {
                    ((m.total_distance - p.total_distance) * 1e4).round() / 1e4 + 0.0
                }),
                d_t_exact: paper
                    .is_some_and(|p| (m.total_distance - p.total_distance).abs() < D_T_TOLERANCE),
                ke: m.kinetic_energy,
                ke_error: paper.map_or(0.0, |p| m.kinetic_energy / p.kinetic_energy - 1.0),
                e: m.energy,
                e_error: paper.map_or(0.0, |p| m.energy / p.energy - 1.0),
                min_separation: m.min_separation.unwrap_or(0.0),
                settle: m.settle_time_s.unwrap_or(-1.0),
            });
        }
    }
    rows
}

fn pair_rows(study: &Study) -> Vec<PairRow> {
    let mut rows = Vec::new();
    for c in &study.cases {
        let paper_methods: Vec<_> = c.methods.iter().filter(|m| m.from_paper).collect();
        let Some(first) = paper_methods.first() else {
            continue;
        };
        for (k, pair) in first.pairs.iter().enumerate() {
            if paper_methods.iter().all(|m| m.pairs[k].paper.is_none()) {
                continue;
            }
            rows.push(PairRow {
                case: c.name.clone(),
                p: pair.p,
                q: pair.q,
                methods: paper_methods
                    .iter()
                    .map(|m| {
                        let cell = &m.pairs[k];
                        let (paper, class) = match cell.paper {
                            Some(p) if (cell.ours - p).abs() <= 0.05 => (format!("{p:.4}"), "ok"),
                            Some(p) if (cell.ours - p).abs() > 0.15 => (format!("{p:.4}"), "off"),
                            Some(p) => (format!("{p:.4}"), ""),
                            None => ("-".to_owned(), ""),
                        };
                        PairCell {
                            ours: cell.ours,
                            paper,
                            class,
                        }
                    })
                    .collect(),
            });
        }
    }
    rows
}

/// A serialisable value as a template value.
fn v<T: Serialize>(value: T) -> minijinja::Value {
    minijinja::Value::from(minijinja::value::Serde(value))
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<(), ReportError> {
    let mut writer = csv::Writer::from_path(path)?;
    writer.write_record(header)?;
    for row in rows {
        writer.write_record(row)?;
    }
    writer.flush().map_err(io_error(path))?;
    Ok(())
}

fn number(value: f64, what: &str) -> Result<String, ReportError> {
    if value.is_finite() {
        Ok(format!("{value}"))
    } else {
        Err(ReportError::NotFinite(what.to_owned()))
    }
}

fn optional(value: Option<f64>, what: &str) -> Result<String, ReportError> {
    value.map_or(Ok(String::new()), |v| number(v, what))
}

/// Writes the CSV tables into `dir`.
fn write_tables(study: &Study, dir: &Path) -> Result<(), ReportError> {
    let mut table6 = Vec::new();
    let mut pairs = Vec::new();
    let mut table7 = Vec::new();
    let mut certificates = Vec::new();
    for c in &study.cases {
        for m in &c.methods {
            certificates.push(vec![
                c.swarm.to_string(),
                c.case.to_string(),
                m.planner.name().to_owned(),
                m.certified.to_string(),
                m.certificate_pair
                    .map_or(String::new(), |p| p[0].to_string()),
                m.certificate_pair
                    .map_or(String::new(), |p| p[1].to_string()),
                optional(
                    m.planned_min_separation,
                    &format!("{} {} certificate", c.name, m.planner),
                )?,
                optional(
                    m.certificate_fraction,
                    &format!("{} {} fraction", c.name, m.planner),
                )?,
            ]);
            let what = |q: &str| format!("{} {} {q}", c.name, m.planner);
            table6.push(vec![
                c.swarm.to_string(),
                c.case.to_string(),
                m.planner.name().to_owned(),
                number(m.total_distance, &what("D_T"))?,
                optional(m.paper.map(|p| p.total_distance), &what("paper D_T"))?,
                number(m.kinetic_energy, &what("KE"))?,
                optional(m.paper.map(|p| p.kinetic_energy), &what("paper KE"))?,
                number(m.energy, &what("E"))?,
                optional(m.paper.map(|p| p.energy), &what("paper E"))?,
                optional(m.min_separation, &what("D_C"))?,
                optional(m.settle_time_s, &what("settle time"))?,
            ]);
            for pair in &m.pairs {
                pairs.push(vec![
                    c.swarm.to_string(),
                    c.case.to_string(),
                    m.planner.name().to_owned(),
                    pair.p.to_string(),
                    pair.q.to_string(),
                    number(pair.ours, &what("pair D_C"))?,
                    optional(pair.paper, &what("paper pair D_C"))?,
                ]);
            }
        }
        table7.push(vec![
            c.swarm.to_string(),
            c.case.to_string(),
            // Empty when TPS never failed: the sweep's end is not a limit.
            optional(
                c.lambda_limit.first_failure.map(|_| c.lambda_limit.limit),
                "lambda limit",
            )?,
            number(c.lambda_limit.limit, "largest valid lambda")?,
            optional(c.lambda_limit.first_failure, "first failure")?,
            optional(c.lambda_limit.paper, "paper lambda limit")?,
        ]);
    }
    write_csv(
        &dir.join("table6.csv"),
        &[
            "swarm",
            "case",
            "planner",
            "d_t_m",
            "paper_d_t_m",
            "ke_j",
            "paper_ke_j",
            "e_j",
            "paper_e_j",
            "min_d_c_m",
            "settle_time_s",
        ],
        &table6,
    )?;
    write_csv(
        &dir.join("tables3_5_d_c.csv"),
        &["swarm", "case", "planner", "p", "q", "d_c_m", "paper_d_c_m"],
        &pairs,
    )?;
    write_csv(
        &dir.join("certificates.csv"),
        &[
            "swarm",
            "case",
            "planner",
            "certified",
            "closest_p",
            "closest_q",
            "closest_distance_m",
            "closest_at_fraction",
        ],
        &certificates,
    )?;
    write_csv(
        &dir.join("table7.csv"),
        &[
            "swarm",
            "case",
            "lambda_limit",
            "valid_up_to",
            "first_failure",
            "paper_lambda_limit",
        ],
        &table7,
    )?;
    Ok(())
}

/// Writes the whole report into `out` (replacing what is there only once everything is
/// written). Returns the summary.
pub fn write_report(study: &Study, dt_ms: f64, out: &Path) -> Result<Summary, ReportError> {
    let summary = summarise(study);
    let findings = findings(study)?;
    let (staging, parent) = staging_for(out)?;
    // Removed by the command-line tool's signal handler if the run is stopped while writing.
    let _pending = regroup_core::pending::pending(staging.path());
    let dir = staging.path();
    let figures_dir = dir.join("figures");
    std::fs::create_dir(&figures_dir).map_err(io_error(&figures_dir))?;

    let mut formation_figures = Vec::new();
    for c in &study.cases {
        let svg = formation_figure(c)?;
        let file = format!("figures/{}.svg", c.name);
        std::fs::write(dir.join(&file), &svg).map_err(io_error(&dir.join(&file)))?;
        formation_figures.push(FigureEntry {
            caption: format!(
                "{}: failed drones red, survivors blue where they started, their new slots green \
                 rings, flown paths grey; one panel per planner.",
                c.name
            ),
            file,
            svg,
            players: Vec::new(),
        });
    }
    // A player per case and planner (linked from the figures: the report page stays small).
    let players_dir = dir.join("players");
    std::fs::create_dir(&players_dir).map_err(io_error(&players_dir))?;
    for (c, figure) in study.cases.iter().zip(&mut formation_figures) {
        for m in &c.methods {
            let file = format!("players/{}-{}.html", c.name, m.planner.name());
            let page = crate::player::player_html(
                &c.scenario,
                &m.flight,
                &crate::player::PlayerOptions {
                    title: Some(format!("{} with {}", c.name, m.planner.name())),
                    ..crate::player::PlayerOptions::default()
                },
            )
            .map_err(|e| ReportError::Player {
                case: c.name.clone(),
                reason: e.to_string(),
            })?;
            std::fs::write(dir.join(&file), page).map_err(io_error(&dir.join(&file)))?;
            figure.players.push(PlayerLink {
                planner: m.planner.name(),
                file,
            });
        }
    }
    let indices = indices_figure(study)?;
    std::fs::write(figures_dir.join("fig8-indices.svg"), &indices)
        .map_err(io_error(&figures_dir))?;

    // Fig. 9: TPS just above its limit, planned by the study.
    let mut stiff = None;
    if let Some(StiffTps {
        case,
        lambda,
        assignment,
    }) = &study.stiff_tps
    {
        let c = &study.cases[*case];
        let why = c.lambda_limit.failure.clone().unwrap_or_default();
        let svg = stiff_tps_figure(c, *lambda, assignment, &why)?;
        std::fs::write(figures_dir.join("fig9-tps-above-limit.svg"), &svg)
            .map_err(io_error(&figures_dir))?;
        stiff = Some((
            svg,
            format!(
                "{}: TPS at lambda = {}, just above the limit {}: {why}. Planned straight \
                 moves dashed (an invalid plan is not flown).",
                c.name,
                format_lambda(*lambda),
                format_lambda(c.lambda_limit.limit)
            ),
        ));
    }

    write_tables(study, dir)?;

    let results = Results {
        study,
        summary: &summary,
        findings: &findings,
    };
    regroup_core::check_finite(&results)
        .map_err(|e| ReportError::NotFinite(format!("results.json: {} ({})", e.path, e.value)))?;
    let json = serde_json::to_string_pretty(&results)
        .map_err(|e| ReportError::NotFinite(format!("results.json ({e})")))?;
    std::fs::write(dir.join("results.json"), json).map_err(io_error(dir))?;

    let mut env = Environment::new();
    env.add_template("report.css", include_str!("../templates/report.css"))?;
    env.add_template("index.html", include_str!("../templates/index.html"))?;
    let html = env.get_template("index.html")?.render(context! {
        study => v(study),
        summary => v(&summary),
        findings => v(&findings),
        table6 => v(table6_rows(study)),
        pairs => v(pair_rows(study)),
        formation_figures => v(&formation_figures),
        indices_figure => indices,
        stiff_figure => stiff.as_ref().map(|s| s.0.clone()),
        stiff_caption => stiff.as_ref().map(|s| s.1.clone()),
        dt_ms => dt_ms,
        flight_margin => regroup_plan::FLIGHT_MARGIN.to_string(),
        planner_names => study
            .cases
            .first()
            .map(|c| c.methods.iter().map(|m| m.planner.name()).collect::<Vec<_>>())
            .unwrap_or_default(),
    })?;
    std::fs::write(dir.join("index.html"), html).map_err(io_error(dir))?;

    into_place(staging, &parent, out)?;
    Ok(summary)
}

/// Moves the finished `staging` folder to `out`: any old report aside, the new one in, then the
/// old one deleted; on failure the old report is put back.
fn into_place(staging: tempfile::TempDir, parent: &Path, out: &Path) -> Result<(), ReportError> {
    let staged = staging.keep();
    let old = if out.exists() {
        let aside = parent.join(format!(".regroup-report-old-{}", std::process::id()));
        std::fs::rename(out, &aside).map_err(io_error(out))?;
        Some(aside)
    } else {
        None
    };
    // The old report, once aside, goes whatever happens next (the signal handler included; a
    // signal between the two renames loses both the old report and the new one).
    let _aside = old.as_deref().map(regroup_core::pending::pending);
    if let Err(source) = std::fs::rename(&staged, out) {
        if let Some(aside) = &old {
            let _ = std::fs::rename(aside, out);
        }
        let _ = std::fs::remove_dir_all(&staged);
        return Err(ReportError::Io {
            path: out.to_path_buf(),
            source,
        });
    }
    if let Some(aside) = old {
        std::fs::remove_dir_all(&aside).map_err(io_error(&aside))?;
    }
    Ok(())
}

/// A staging folder beside `out`, and `out`'s parent (created).
fn staging_for(out: &Path) -> Result<(tempfile::TempDir, PathBuf), ReportError> {
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(io_error(&parent))?;
    let staging = tempfile::Builder::new()
        .prefix(".regroup-report-")
        .tempdir_in(&parent)
        .map_err(io_error(&parent))?;
    Ok((staging, parent))
}

/// One row of `plans.csv` and the report's table.
#[derive(Serialize)]
struct PlanRow {
    planner: &'static str,
    valid: bool,
    /// `--safe`'s repair, "" when none.
    repair: String,
    certified: bool,
    total_distance: String,
    max_distance: String,
    sum_squared_distance: String,
    distance_flown: String,
    min_separation: String,
    min_separation_pair: String,
    kinetic_energy: String,
    energy: String,
    settle_time_s: String,
    player: String,
}

/// `regroup report`'s folder for `study`: index.html (the plans side by side, the formation
/// figure, a player per flight), results.json, plans.csv, pairs.csv (D_C per pair and planner),
/// figures/formation.svg and players/PLANNER.html; written whole or not at all.
pub fn write_scenario_report(
    study: &crate::study::ScenarioStudy,
    out: &Path,
) -> Result<(), ReportError> {
    let (staging, parent) = staging_for(out)?;
    // Removed by the command-line tool's signal handler if the run is stopped while writing.
    let _pending = regroup_core::pending::pending(staging.path());
    let dir = staging.path();
    for sub in ["figures", "players"] {
        std::fs::create_dir(dir.join(sub)).map_err(io_error(&dir.join(sub)))?;
    }
    let figure = crate::figures::formation_figure_of(
        &format!(
            "{}: flown with the LQR-I ({} reference)",
            study.name, study.reference
        ),
        &crate::figures::Formation2d::of(&study.scenario),
        &study.methods,
    )?;
    std::fs::write(dir.join("figures/formation.svg"), &figure)
        .map_err(io_error(&dir.join("figures")))?;
    let mut rows = Vec::new();
    let mut plan_csv = Vec::new();
    let mut pair_csv = Vec::new();
    for m in &study.methods {
        let player = format!("players/{}.html", m.planner.name());
        let page = crate::player::player_html(
            &study.scenario,
            &m.flight,
            &crate::player::PlayerOptions {
                title: Some(format!("{} with {}", study.name, m.planner.name())),
                ..crate::player::PlayerOptions::default()
            },
        )
        .map_err(|e| ReportError::Player {
            case: study.name.clone(),
            reason: e.to_string(),
        })?;
        std::fs::write(dir.join(&player), page).map_err(io_error(&dir.join(&player)))?;
        let what = |field: &str| format!("{} {field}", m.planner.name());
        let pair = m
            .min_separation_pair
            .map(|[p, q]| format!("{p}-{q}"))
            .unwrap_or_default();
        let row = PlanRow {
            planner: m.planner.name(),
            valid: m.valid,
            repair: m.repair.clone().unwrap_or_default(),
            certified: m.certified,
            total_distance: number(m.total_distance, &what("D_T"))?,
            max_distance: number(m.max_distance, &what("D_M"))?,
            sum_squared_distance: number(m.sum_squared_distance, &what("sum of squares"))?,
            distance_flown: number(m.distance_flown, &what("distance flown"))?,
            min_separation: optional(m.min_separation, &what("D_C"))?,
            min_separation_pair: pair,
            kinetic_energy: number(m.kinetic_energy, &what("KE"))?,
            energy: number(m.energy, &what("E"))?,
            settle_time_s: optional(m.settle_time_s, &what("settling time"))?,
            player,
        };
        plan_csv.push(vec![
            row.planner.to_owned(),
            row.valid.to_string(),
            row.certified.to_string(),
            row.repair.clone(),
            row.total_distance.clone(),
            row.max_distance.clone(),
            row.sum_squared_distance.clone(),
            row.distance_flown.clone(),
            row.min_separation.clone(),
            row.min_separation_pair.clone(),
            row.kinetic_energy.clone(),
            row.energy.clone(),
            row.settle_time_s.clone(),
        ]);
        for p in &m.pairs {
            pair_csv.push(vec![
                m.planner.name().to_owned(),
                p.p.to_string(),
                p.q.to_string(),
                number(p.ours, &what("D_C"))?,
            ]);
        }
        rows.push(row);
    }
    write_csv(
        &dir.join("plans.csv"),
        &[
            "planner",
            "valid",
            "certified",
            "repair",
            "total_distance_m",
            "max_distance_m",
            "sum_squared_distance_m2",
            "distance_flown_m",
            "min_separation_m",
            "min_separation_pair",
            "kinetic_energy_j",
            "energy_j",
            "settle_time_s",
        ],
        &plan_csv,
    )?;
    write_csv(
        &dir.join("pairs.csv"),
        &["planner", "p", "q", "d_c_m"],
        &pair_csv,
    )?;
    regroup_core::check_finite(study)
        .map_err(|e| ReportError::NotFinite(format!("results.json: {} ({})", e.path, e.value)))?;
    let json = serde_json::to_string_pretty(study)
        .map_err(|e| ReportError::NotFinite(format!("results.json ({e})")))?;
    std::fs::write(dir.join("results.json"), json).map_err(io_error(dir))?;
    let mut env = Environment::new();
    env.add_template("report.css", include_str!("../templates/report.css"))?;
    env.add_template("scenario.html", include_str!("../templates/scenario.html"))?;
    let html = env.get_template("scenario.html")?.render(context! {
        study => v(study),
        rows => v(&rows),
        figure => figure,
        flight_margin => regroup_plan::FLIGHT_MARGIN.to_string(),
    })?;
    std::fs::write(dir.join("index.html"), html).map_err(io_error(dir))?;
    into_place(staging, &parent, out)
}
