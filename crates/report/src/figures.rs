//! The report's figures, as SVG text (plotters): the paper's Figs. 5-7 (formations before and
//! after, flown paths, one panel per planner), Fig. 8 (the indices of Eqs. 13-15) and Fig. 9 (TPS
//! with a lambda above its limit).

use plotters::coord::Shift;
use plotters::prelude::*;
use regroup_plan::PlannerKind;

use crate::study::{CaseStudy, Study};

/// A figure could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("drawing a figure failed: {0}")]
pub struct FigureError(String);

fn fail<E: std::fmt::Debug>(e: E) -> FigureError {
    FigureError(format!("{e:?}"))
}

const FAILED: RGBColor = RGBColor(214, 39, 40);
const ACTIVE: RGBColor = RGBColor(31, 119, 180);
const RECONFIGURED: RGBColor = RGBColor(44, 160, 44);
const PATH: RGBColor = RGBColor(90, 90, 90);
const FONT: &str = "sans-serif";

/// Square plotting bounds around the slots with a margin, m.
fn bounds(slots: &[[f64; 2]]) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for [x, y] in slots {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let half = 0.5 * (x1 - x0).max(y1 - y0) + 2.0;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    ((cx - half, cx + half), (cy - half, cy + half))
}

/// Draws one formation panel: failed drones red, survivors blue where they started, their
/// targets green, and the lines they flew (or, for a plan that was not flown, the straight
/// moves, dashed).
fn formation_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    formation: &Formation2d,
    assignment: &[[usize; 2]],
    paths: &[Vec<[f64; 2]>],
    straight: bool,
) -> Result<(), FigureError> {
    let mut extent: Vec<[f64; 2]> = formation.slots.to_vec();
    extent.extend_from_slice(&formation.starts);
    let ((x0, x1), (y0, y1)) = bounds(&extent);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 17))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(44)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(fail)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style((FONT, 12))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(fail)?;
    for path in paths {
        if straight {
            chart
                .draw_series(DashedLineSeries::new(
                    path.iter().map(|p| (p[0], p[1])),
                    6,
                    4,
                    PATH.stroke_width(2),
                ))
                .map_err(fail)?;
        } else {
            chart
                .draw_series(LineSeries::new(
                    path.iter().map(|p| (p[0], p[1])),
                    PATH.stroke_width(2),
                ))
                .map_err(fail)?;
        }
    }
    let at = |points: &[[f64; 2]], k: usize| (points[k - 1][0], points[k - 1][1]);
    let failed: Vec<(f64, f64)> = formation
        .failed
        .iter()
        .map(|&d| at(&formation.starts, d))
        .collect();
    let starts: Vec<(f64, f64)> = assignment
        .iter()
        .map(|&[d, _]| at(&formation.starts, d))
        .collect();
    let targets: Vec<(f64, f64)> = assignment
        .iter()
        .map(|&[_, s]| at(&formation.slots, s))
        .collect();
    chart
        .draw_series(failed.iter().map(|&p| Circle::new(p, 7, FAILED.filled())))
        .map_err(fail)?;
    chart
        .draw_series(starts.iter().map(|&p| Circle::new(p, 7, ACTIVE.filled())))
        .map_err(fail)?;
    chart
        .draw_series(
            targets
                .iter()
                .map(|&p| Circle::new(p, 10, RECONFIGURED.stroke_width(3))),
        )
        .map_err(fail)?;
    // Numbers only where they can be read.
    let labelled: &[[usize; 2]] = if assignment.len() <= 100 {
        assignment
    } else {
        &[]
    };
    chart
        .draw_series(labelled.iter().map(|&[d, _]| {
            let [x, y] = formation.starts[d - 1];
            Text::new(format!("{d}"), (x + 0.35, y + 0.35), (FONT, 12))
        }))
        .map_err(fail)?;
    Ok(())
}

/// Height of a legend strip, px.
const LEGEND_HEIGHT: u32 = 30;

/// What a legend entry's mark looks like.
#[derive(Clone, Copy)]
enum Mark {
    Dot(RGBColor),
    Ring(RGBColor),
    Bar(RGBColor),
    Line(RGBColor),
}

/// A legend as one row of marks and labels, drawn in its own strip above the plots: a legend
/// inside a plot covers data (it hid slot (8, 8) of swarm 5 case 2 and drone (4, 12) of swarm 6
/// case 1 in the upper-right corner).
fn legend_strip(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    entries: &[(Mark, &str)],
) -> Result<(), FigureError> {
    let y = (LEGEND_HEIGHT / 2) as i32;
    let mut x = 60;
    for &(mark, label) in entries {
        match mark {
            Mark::Dot(c) => area.draw(&Circle::new((x, y), 5, c.filled())),
            Mark::Ring(c) => area.draw(&Circle::new((x, y), 6, c.stroke_width(2))),
            Mark::Bar(c) => area.draw(&Rectangle::new(
                [(x - 6, y - 6), (x + 6, y + 6)],
                c.filled(),
            )),
            Mark::Line(c) => area.draw(&PathElement::new(
                vec![(x - 10, y), (x + 10, y)],
                c.stroke_width(2),
            )),
        }
        .map_err(fail)?;
        area.draw(&Text::new(label.to_owned(), (x + 14, y - 7), (FONT, 14)))
            .map_err(fail)?;
        x += 40 + 8 * label.len() as i32;
    }
    Ok(())
}

/// The legend of the formation figures (5-7 and 9).
fn formation_legend(flown: bool) -> [(Mark, &'static str); 4] {
    [
        (Mark::Dot(FAILED), "failed"),
        (Mark::Dot(ACTIVE), "active (start)"),
        (Mark::Ring(RECONFIGURED), "reconfigured (slot taken)"),
        (
            Mark::Line(PATH),
            if flown {
                "flown path"
            } else {
                "planned straight move (dashed)"
            },
        ),
    ]
}

/// Figs. 5-7 for one case: one panel per planner, three to a row (as many rows as the registry
/// needs, so a new planner gets its panel).
pub fn formation_figure(case: &CaseStudy) -> Result<String, FigureError> {
    formation_figure_of(
        &format!(
            "{}: swarm {} failure case {}, flown with the LQR-I (step reference)",
            case.name, case.swarm, case.case
        ),
        &Formation2d::of(&case.scenario),
        &case.methods,
    )
}

/// A formation as the figures draw it (x, y), drones and slots 1-based.
pub struct Formation2d {
    /// Slot positions, by slot.
    pub slots: Vec<[f64; 2]>,
    /// Where each drone started, by drone (failed ones included).
    pub starts: Vec<[f64; 2]>,
    /// The failed drones, 1-based.
    pub failed: Vec<usize>,
}

impl Formation2d {
    /// `scenario` seen from above.
    pub fn of(scenario: &regroup_core::Scenario) -> Formation2d {
        let xy = |p: &regroup_core::Point| [p.x, p.y];
        Formation2d {
            slots: scenario.formation().slots().iter().map(xy).collect(),
            starts: scenario.positions().iter().map(xy).collect(),
            failed: scenario
                .failed()
                .iter()
                .map(|&d| regroup_core::number(d))
                .collect(),
        }
    }
}

/// One panel per planner of `methods` on `formation`: where the drones started, their slots,
/// the flown paths; titled `title`.
pub fn formation_figure_of(
    title: &str,
    formation: &Formation2d,
    methods: &[crate::study::MethodStudy],
) -> Result<String, FigureError> {
    let mut svg = String::new();
    {
        let rows = methods.len().div_ceil(3).max(1);
        let columns = methods.len().clamp(1, 3) as u32;
        let height = 20 + LEGEND_HEIGHT + 420 * rows as u32;
        let root = SVGBackend::with_string(&mut svg, (420 * columns, height)).into_drawing_area();
        root.fill(&WHITE).map_err(fail)?;
        let root = root.titled(title, (FONT, 22)).map_err(fail)?;
        let (legend, root) = root.split_vertically(LEGEND_HEIGHT);
        legend_strip(&legend, &formation_legend(true))?;
        for (area, method) in root
            .split_evenly((rows, columns as usize))
            .iter()
            .zip(methods)
        {
            let paths: Vec<Vec<[f64; 2]>> = method.paths.iter().map(|p| p.xy.clone()).collect();
            let title = format!(
                "{}: D_T {:.3} m, min D_C {:.3} m",
                method.planner.name().to_uppercase(),
                method.total_distance,
                method.min_separation.unwrap_or(f64::NAN)
            )
            .replace("NaN", "-");
            formation_panel(area, &title, formation, &method.assignment, &paths, false)?;
        }
        root.present().map_err(fail)?;
    }
    Ok(svg)
}

/// Fig. 9: the TPS plan at `lambda` on `case`, which is not valid; its straight moves are
/// drawn dashed, since an invalid plan is not flown.
pub fn stiff_tps_figure(
    case: &CaseStudy,
    lambda: f64,
    assignment: &[[usize; 2]],
    problems: &str,
) -> Result<String, FigureError> {
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (720, 720 + LEGEND_HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(fail)?;
        let (legend, root) = root.split_vertically(LEGEND_HEIGHT);
        legend_strip(&legend, &formation_legend(false))?;
        let formation = Formation2d::of(&case.scenario);
        let moves: Vec<Vec<[f64; 2]>> = assignment
            .iter()
            .map(|&[d, s]| vec![formation.slots[d - 1], formation.slots[s - 1]])
            .collect();
        let title = format!(
            "{}: TPS with lambda = {} (invalid)",
            case.name,
            crate::summary::format_lambda(lambda)
        );
        let (upper, lower) = root.split_vertically(660);
        formation_panel(&upper, &title, &formation, assignment, &moves, true)?;
        lower
            .draw(&Text::new(problems.to_owned(), (20, 20), (FONT, 13)))
            .map_err(fail)?;
        root.present().map_err(fail)?;
    }
    Ok(svg)
}

/// Reads one index of Eqs. 13-15 off a row.
type IndexOf = fn(&crate::study::IndicesRow) -> f64;

/// Fig. 8: D_C%, D_T% and E% (Eqs. 13-15) per case for the paper's three methods.
pub fn indices_figure(study: &Study) -> Result<String, FigureError> {
    let mut svg = String::new();
    let colours = [ACTIVE, FAILED, RECONFIGURED];
    {
        let root =
            SVGBackend::with_string(&mut svg, (1260, 960 + LEGEND_HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(fail)?;
        let root = root
            .titled(
                "Performance indices of the paper's methods (Eqs. 13-15), per case",
                (FONT, 22),
            )
            .map_err(fail)?;
        let paper_planners: Vec<PlannerKind> = PlannerKind::ALL
            .iter()
            .copied()
            .filter(|k| k.is_from_paper())
            .collect();
        let labels: Vec<String> = paper_planners
            .iter()
            .map(|k| k.name().to_uppercase())
            .collect();
        let entries: Vec<(Mark, &str)> = labels
            .iter()
            .enumerate()
            .map(|(j, l)| (Mark::Bar(colours[j]), l.as_str()))
            .collect();
        let (legend, root) = root.split_vertically(LEGEND_HEIGHT);
        legend_strip(&legend, &entries)?;
        let names: Vec<String> = study
            .cases
            .iter()
            .map(|c| format!("s{}c{}", c.swarm, c.case))
            .collect();
        let n = names.len();
        let panels = root.split_evenly((3, 1));
        let quantities: [(&str, IndexOf); 3] = [
            ("D_C% (collision margin)", |i| i.collision),
            ("D_T% (distance)", |i| i.distance),
            ("E% (energy)", |i| i.energy),
        ];
        for (area, (label, value)) in panels.iter().zip(quantities) {
            let mut chart = ChartBuilder::on(area)
                .caption(label, (FONT, 16))
                .margin(8)
                .x_label_area_size(34)
                .y_label_area_size(50)
                // The indices are percentages of the best method, 0-100; below 0 the case names.
                .build_cartesian_2d(0.0..n as f64, -12.0..105.0)
                .map_err(fail)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .x_desc("case (swarm, failure case)")
                .y_desc("%")
                .label_style((FONT, 12))
                .draw()
                .map_err(fail)?;
            // Case names under each group of bars, inside the plot (below 0 %).
            chart
                .draw_series(
                    names.iter().enumerate().map(|(k, name)| {
                        Text::new(name.clone(), (k as f64 + 0.3, -3.0), (FONT, 12))
                    }),
                )
                .map_err(fail)?;
            for (j, method) in paper_planners.iter().enumerate() {
                let colour = colours[j];
                let bars: Vec<(f64, f64)> = study
                    .cases
                    .iter()
                    .enumerate()
                    .filter_map(|(k, c)| {
                        let m = c.methods.iter().find(|m| m.planner == *method)?;
                        Some((
                            k as f64 + 0.15 + 0.24 * j as f64,
                            value(m.indices.as_ref()?),
                        ))
                    })
                    .collect();
                chart
                    .draw_series(
                        bars.iter().map(|&(x, y)| {
                            Rectangle::new([(x, 0.0), (x + 0.22, y)], colour.filled())
                        }),
                    )
                    .map_err(fail)?;
            }
        }
        root.present().map_err(fail)?;
    }
    Ok(svg)
}
