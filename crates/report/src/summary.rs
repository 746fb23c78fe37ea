//! What the study shows against the paper: counts, error statistics, and the findings that
//! differ from the paper's text.

use regroup_plan::PlannerKind;
use serde::Serialize;

use crate::study::{CaseStudy, MethodStudy, Study};

/// Table 6 prints four decimals: a D_T within half a unit of the last one is reproduced exactly.
pub const D_T_TOLERANCE: f64 = 0.5e-4;

/// Relative errors of one quantity over the entries compared.
#[derive(Debug, Clone, Serialize)]
pub struct ErrorStats {
    /// How many entries.
    pub count: usize,
    /// Median of |ours / paper - 1|.
    pub median_relative_error: f64,
    /// Largest |ours / paper - 1|.
    pub worst_relative_error: f64,
    /// Which entry that was (`paper-s6-c1 tps`).
    pub worst_entry: String,
}

/// A lambda for the report's text: four decimals, or three significant digits in scientific
/// notation below 10^-3 (Table 7's smallest limits are ~1e-6, which four decimals show as 0).
pub(crate) fn format_lambda(lambda: f64) -> String {
    if lambda > 0.0 && lambda < 1e-3 {
        format!("{lambda:.3e}")
    } else {
        format!("{lambda:.4}")
    }
}

fn error_stats(entries: &[(String, f64, f64)]) -> ErrorStats {
    let mut errors: Vec<(f64, &str)> = entries
        .iter()
        .map(|(name, ours, paper)| ((ours / paper - 1.0).abs(), name.as_str()))
        .collect();
    errors.sort_by(|a, b| a.0.total_cmp(&b.0));
    let count = errors.len();
    let median = match count {
        0 => 0.0,
        n if n % 2 == 1 => errors[n / 2].0,
        n => 0.5 * (errors[n / 2 - 1].0 + errors[n / 2].0),
    };
    let worst = errors.last().copied().unwrap_or((0.0, ""));
    ErrorStats {
        count,
        median_relative_error: median,
        worst_relative_error: worst.0,
        worst_entry: worst.1.to_owned(),
    }
}

/// The headline numbers.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// DOA and TOA D_T equal to Table 6's to four decimals.
    pub d_t_searches_reproduced: usize,
    /// DOA and TOA entries compared.
    pub d_t_searches_total: usize,
    /// TPS D_T equal to Table 6's to four decimals.
    pub d_t_tps_reproduced: usize,
    /// TPS entries compared.
    pub d_t_tps_total: usize,
    /// KE against Table 6, all three methods.
    pub kinetic_energy: ErrorStats,
    /// E against Table 6, all three methods except the calibration entry (predictions).
    pub energy: ErrorStats,
    /// KE against Table 6, the TPS rows alone.
    pub tps_kinetic_energy: ErrorStats,
    /// E against Table 6, the TPS rows alone.
    pub tps_energy: ErrorStats,
    /// D_C entries of Tables 3-5 for TPS, and how many of them are within 0.05 m.
    pub tps_d_c: (usize, usize),
    /// E of the calibration entry (swarm 1 case 1, DOA), relative error.
    pub energy_calibration_error: Option<f64>,
    /// D_C entries of Tables 3-5 compared.
    pub d_c_total: usize,
    /// ... within 0.05 m of the paper's.
    pub d_c_within_0_05: usize,
    /// ... within 0.15 m.
    pub d_c_within_0_15: usize,
    /// Cases whose TPS lambda limit was searched (Table 7).
    pub lambda_cases: usize,
    /// ... of which TPS failed at some lambda of the sweep, so that a finite limit was found.
    pub lambda_found: usize,
}

/// The paper's methods of a case, with the case's name.
fn paper_methods(study: &Study) -> impl Iterator<Item = (&str, &MethodStudy)> {
    study.cases.iter().flat_map(|c| {
        c.methods
            .iter()
            .filter(|m| m.from_paper)
            .map(move |m| (c.name.as_str(), m))
    })
}

/// Computes the summary of a study.
pub fn summarise(study: &Study) -> Summary {
    let mut searches = (0, 0);
    let mut tps = (0, 0);
    let mut ke = Vec::new();
    let mut e = Vec::new();
    let mut calibration = None;
    let mut d_c = (0, 0, 0);
    let (mut tps_ke, mut tps_e, mut tps_d_c) = (Vec::new(), Vec::new(), (0, 0));
    for (case, m) in paper_methods(study) {
        let Some(paper) = m.paper else { continue };
        let exact = (m.total_distance - paper.total_distance).abs() < D_T_TOLERANCE;
        let counter = if m.planner == PlannerKind::Tps {
            &mut tps
        } else {
            &mut searches
        };
        counter.1 += 1;
        counter.0 += usize::from(exact);
        let label = format!("{case} {}", m.planner);
        let is_tps = m.planner == PlannerKind::Tps;
        if is_tps {
            tps_ke.push((label.clone(), m.kinetic_energy, paper.kinetic_energy));
            tps_e.push((label.clone(), m.energy, paper.energy));
        }
        ke.push((label.clone(), m.kinetic_energy, paper.kinetic_energy));
        if case == "paper-s1-c1" && m.planner == PlannerKind::Doa {
            calibration = Some((m.energy / paper.energy - 1.0).abs());
        } else {
            e.push((label, m.energy, paper.energy));
        }
        for pair in &m.pairs {
            if let Some(p) = pair.paper {
                d_c.0 += 1;
                let error = (pair.ours - p).abs();
                d_c.1 += usize::from(error <= 0.05);
                d_c.2 += usize::from(error <= 0.15);
                if is_tps {
                    tps_d_c.0 += 1;
                    tps_d_c.1 += usize::from(error <= 0.05);
                }
            }
        }
    }
    Summary {
        d_t_searches_reproduced: searches.0,
        d_t_searches_total: searches.1,
        d_t_tps_reproduced: tps.0,
        d_t_tps_total: tps.1,
        kinetic_energy: error_stats(&ke),
        energy: error_stats(&e),
        tps_kinetic_energy: error_stats(&tps_ke),
        tps_energy: error_stats(&tps_e),
        tps_d_c,
        energy_calibration_error: calibration,
        d_c_total: d_c.0,
        d_c_within_0_05: d_c.1,
        d_c_within_0_15: d_c.2,
        lambda_cases: study.cases.len(),
        lambda_found: study
            .cases
            .iter()
            .filter(|c| c.lambda_limit.first_failure.is_some())
            .count(),
    }
}

/// A place where our careful reading disagrees with the paper, with the evidence.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// One line.
    pub title: String,
    /// The evidence.
    pub text: String,
}

/// The finding templates: the first line is the title, the rest the text (its whitespace folded
/// to single spaces, so the prose can be wrapped freely). The functions below compute what each
/// finding says; the templates say it.
const FINDING_TEMPLATES: [(&str, &str); 8] = [
    ("typo", include_str!("../templates/findings/typo.txt")),
    (
        "crossings",
        include_str!("../templates/findings/crossings.txt"),
    ),
    (
        "line_of_sight",
        include_str!("../templates/findings/line_of_sight.txt"),
    ),
    (
        "tps_differs",
        include_str!("../templates/findings/tps_differs.txt"),
    ),
    ("table7", include_str!("../templates/findings/table7.txt")),
    ("eq13", include_str!("../templates/findings/eq13.txt")),
    (
        "energy_constant",
        include_str!("../templates/findings/energy_constant.txt"),
    ),
    (
        "toa_energy",
        include_str!("../templates/findings/toa_energy.txt"),
    ),
];

/// One finding before it is put into words: which template, and what it is to say.
struct FindingData {
    template: &'static str,
    context: minijinja::Value,
}

fn finding(template: &'static str, context: minijinja::Value) -> Option<FindingData> {
    Some(FindingData { template, context })
}

/// The DOA and TOA rows of a case: the paper's two searches.
fn searches(c: &CaseStudy) -> impl Iterator<Item = &MethodStudy> {
    c.methods
        .iter()
        .filter(|m| m.planner.is_from_paper() && m.planner != PlannerKind::Tps)
}

/// Table 2's typo in swarm 5 case 2, and whether the corrected case reproduces Table 6.
fn typo(study: &Study) -> Option<FindingData> {
    let c = study.cases.iter().find(|c| c.name == "paper-s5-c2")?;
    let reproduced = searches(c).all(|m| {
        m.paper
            .is_some_and(|p| (m.total_distance - p.total_distance).abs() < D_T_TOLERANCE)
    });
    finding("typo", minijinja::context! { reproduced })
}

/// Section IV.B's claim that crossing paths are never distance- or time-optimal, against the
/// DOA and TOA plans that do cross.
fn crossings(study: &Study) -> Option<FindingData> {
    let crossings: Vec<minijinja::Value> = study
        .cases
        .iter()
        .flat_map(|c| {
            searches(c)
                .filter(|m| !m.crossing_paths.is_empty())
                .map(move |m| {
                    minijinja::context! {
                        case => &c.name,
                        planner => m.planner.name().to_uppercase(),
                        pairs => &m.crossing_paths,
                    }
                })
        })
        .collect();
    finding("crossings", minijinja::context! { crossings })
}

/// The closest approach of any DOA or TOA flight.
fn line_of_sight(study: &Study) -> Option<FindingData> {
    let mut closest: Option<(f64, &str, &MethodStudy, [usize; 2])> = None;
    for c in &study.cases {
        for m in searches(c) {
            if let (Some(d), Some(pair)) = (m.min_separation, m.min_separation_pair)
                && closest.as_ref().is_none_or(|(best, ..)| d < *best)
            {
                closest = Some((d, &c.name, m, pair));
            }
        }
    }
    let (d, case, m, [p, q]) = closest?;
    finding(
        "line_of_sight",
        minijinja::context! {
            distance => format!("{d:.4}"),
            case,
            planner => m.planner.name().to_uppercase(),
            p,
            q,
            radius => format!("{:.3}", d / 2.0),
        },
    )
}

/// How TPS is read, and the cases where our TPS plan's D_T differs from Table 6's.
fn tps_differs(study: &Study) -> Option<FindingData> {
    let cases: Vec<minijinja::Value> = study
        .cases
        .iter()
        .filter_map(|c| {
            let m = c.methods.iter().find(|m| m.planner == PlannerKind::Tps)?;
            let p = m.paper?;
            ((m.total_distance - p.total_distance).abs() >= D_T_TOLERANCE).then(|| {
                minijinja::context! {
                    case => &c.name,
                    ours => format!("{:.4}", m.total_distance),
                    paper => format!("{:.4}", p.total_distance),
                }
            })
        })
        .collect();
    finding("tps_differs", minijinja::context! { cases })
}

/// Three survivors not on one line determine a planar affine map exactly: the spline's bending
/// part is zero, so lambda (which weighs only the bending energy in Eq. 1) cannot change the
/// fit. (The drones start at their slots.)
fn affine_exact(c: &CaseStudy) -> bool {
    let survivors: Vec<[f64; 2]> = (1..=c.drones)
        .filter(|d| !c.failed.contains(d))
        .filter_map(|d| {
            c.scenario
                .formation()
                .slots()
                .get(d - 1)
                .map(|p| [p.x, p.y])
        })
        .collect();
    let [a, b, p] = survivors[..] else {
        return false;
    };
    let twice_area = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    twice_area.abs() > 1e-9
}

/// Table 7: our lambda limits beside the paper's, how many agree within a factor of 2, and the
/// three-survivor cases where Eq. 1's lambda cannot act.
fn table7(study: &Study) -> Option<FindingData> {
    let limits: Vec<minijinja::Value> = study
        .cases
        .iter()
        .filter_map(|c| {
            let paper = c.lambda_limit.paper?;
            let ours = match c.lambda_limit.first_failure {
                Some(_) => format_lambda(c.lambda_limit.limit),
                None => format!("none up to {:.0e}", c.lambda_limit.limit),
            };
            Some(minijinja::context! { case => &c.name, ours, paper => format!("{paper}") })
        })
        .collect();
    let near = study
        .cases
        .iter()
        .filter(|c| {
            c.lambda_limit.first_failure.is_some()
                && c.lambda_limit.paper.is_some_and(|p| {
                    c.lambda_limit.limit <= 2.0 * p && 2.0 * c.lambda_limit.limit >= p
                })
        })
        .count();
    let three: Vec<minijinja::Value> = study
        .cases
        .iter()
        .filter(|c| affine_exact(c))
        .filter_map(|c| {
            let paper = c.lambda_limit.paper?;
            Some(minijinja::context! { case => &c.name, paper => format!("{paper}") })
        })
        .collect();
    finding(
        "table7",
        minijinja::context! { near, total => study.cases.len(), limits, three },
    )
}

/// The energy constant the paper does not give, and ours: calibrated on one entry, the other
/// published energies of the cases studied are predictions (35 over all twelve cases).
fn energy_constant(study: &Study) -> Option<FindingData> {
    let predictions = paper_methods(study)
        .filter(|(case, m)| {
            m.paper.is_some() && !(*case == "paper-s1-c1" && m.planner == PlannerKind::Doa)
        })
        .count();
    finding(
        "energy_constant",
        minijinja::context! { power_constant => format!("{}", study.power_constant), predictions },
    )
}

/// The paper's claim that TOA is the most energy-efficient, checked against min-energy's flown E
/// (both under the step reference, as `regroup paper` flies every plan): in how many cases TOA is
/// least among the paper's three, and where min-energy uses less. Nothing when no case has both.
fn toa_energy(study: &Study) -> Option<FindingData> {
    let mut cases = 0;
    let mut toa_least = 0;
    let mut below: Vec<(&str, f64)> = Vec::new();
    let mut above = 0;
    for c in &study.cases {
        let e = |kind: PlannerKind| {
            c.methods
                .iter()
                .find(|m| m.planner == kind)
                .map(|m| m.energy)
        };
        let (Some(toa), Some(least)) = (e(PlannerKind::Toa), e(PlannerKind::MinEnergy)) else {
            continue;
        };
        cases += 1;
        let paper_least = [PlannerKind::Tps, PlannerKind::Doa, PlannerKind::Toa]
            .into_iter()
            .filter_map(e)
            .fold(f64::INFINITY, f64::min);
        // Equal to four decimals counts as a tie (the table's precision).
        if toa <= paper_least + 0.5e-4 {
            toa_least += 1;
        }
        if least < toa - 0.5e-4 {
            below.push((c.name.as_str(), 1.0 - least / toa));
        } else if least > toa + 0.5e-4 {
            above += 1;
        }
    }
    let (worst_case, worst) = below.iter().copied().max_by(|a, b| a.1.total_cmp(&b.1))?;
    finding(
        "toa_energy",
        minijinja::context! {
            cases,
            toa_least,
            below => below.len(),
            above,
            worst_case,
            worst_percent => format!("{:.1}", 100.0 * worst),
        },
    )
}

/// The findings the study supports, in the report's order. Each is computed from the study, not
/// written in by hand, except for the Table 2 typo, whose evidence is that the corrected case
/// reproduces Table 6, and Eq. 13's reading.
pub fn findings(study: &Study) -> Result<Vec<Finding>, minijinja::Error> {
    let data = [
        typo(study),
        crossings(study),
        line_of_sight(study),
        tps_differs(study),
        table7(study),
        finding("eq13", minijinja::context! {}),
        energy_constant(study),
        toa_energy(study),
    ];
    let env = finding_templates()?;
    data.into_iter()
        .flatten()
        .map(|FindingData { template, context }| render_finding(&env, template, context))
        .collect()
}

fn finding_templates() -> Result<minijinja::Environment<'static>, minijinja::Error> {
    let mut env = minijinja::Environment::new();
    for (name, source) in FINDING_TEMPLATES {
        env.add_template(name, source)?;
    }
    Ok(env)
}

/// A finding's template rendered: its first line the title, the rest the text, folded.
fn render_finding(
    env: &minijinja::Environment<'_>,
    template: &str,
    context: minijinja::Value,
) -> Result<Finding, minijinja::Error> {
    let text = env.get_template(template)?.render(context)?;
    let (title, body) = text.split_once('\n').unwrap_or((&text, ""));
    Ok(Finding {
        title: title.trim().to_owned(),
        text: body.split_whitespace().collect::<Vec<_>>().join(" "),
    })
}

#[cfg(test)]
mod tests {
    use super::{finding_templates, format_lambda, render_finding};

    /// The branches the paper's cases do not take (they are in results.json otherwise): no
    /// crossing plans, a typo case not reproduced, and the crossing list's punctuation.
    #[test]
    fn finding_templates_render_every_branch() {
        let env = finding_templates().unwrap();
        let none = render_finding(
            &env,
            "crossings",
            minijinja::context! { crossings => Vec::<minijinja::Value>::new() },
        )
        .unwrap();
        assert_eq!(none.title, "No crossing paths among the optimal plans here");
        assert!(
            none.text
                .ends_with("so the claim is not contradicted here."),
            "{}",
            none.text
        );
        let two = render_finding(
            &env,
            "crossings",
            minijinja::context! { crossings => vec![
                minijinja::context! { case => "a", planner => "DOA", pairs => vec![[1, 2], [3, 4]] },
                minijinja::context! { case => "b", planner => "TOA", pairs => vec![[5, 6]] },
            ] },
        )
        .unwrap();
        assert_eq!(two.title, "Crossing paths can be time- or distance-optimal");
        assert!(
            two.text
                .contains("paths in: a DOA (drones 1 and 2, 3 and 4); b TOA (drones 5 and 6). The"),
            "{}",
            two.text
        );
        let typo =
            render_finding(&env, "typo", minijinja::context! { reproduced => false }).unwrap();
        assert!(
            typo.text
                .ends_with("for this case only approximately (see Table 6 below)."),
            "{}",
            typo.text
        );
        assert!(!typo.text.contains("  ") && !typo.text.contains('\n'));
        let table7 = |near: usize| {
            render_finding(
                &env,
                "table7",
                minijinja::context! {
                    near,
                    total => 2,
                    limits => vec![minijinja::context! { case => "a", ours => "1.0000", paper => "1" }],
                    three => Vec::<minijinja::Value>::new(),
                },
            )
            .unwrap()
        };
        assert_eq!(
            table7(2).title,
            "Table 7 is reproduced within a factor of 2"
        );
        assert_eq!(
            table7(1).title,
            "Table 7 is not reproduced (1 of 2 limits within a factor of 2)"
        );
        assert!(
            table7(1)
                .text
                .ends_with("'sometimes unpredictable'). Per case: a ours 1.0000, the paper's 1."),
            "{}",
            table7(1).text
        );
    }

    #[test]
    fn lambdas_keep_their_digits_when_small() {
        // Table 7's smallest limits (~1e-6) must not print as 0.0000.
        assert_eq!(format_lambda(1.5124082565307619e-6), "1.512e-6");
        assert_eq!(format_lambda(9.410400390625e-4), "9.410e-4");
        assert_eq!(format_lambda(176.75317225216662), "176.7532");
        assert_eq!(format_lambda(0.001), "0.0010");
        assert_eq!(format_lambda(0.0), "0.0000");
    }
}
