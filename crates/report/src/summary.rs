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

/// The findings the study supports. Each is computed from the study, not written in by hand,
/// except for the Table 2 typo, whose evidence is that the corrected case reproduces Table 6.
pub fn findings(study: &Study) -> Vec<Finding> {
    let mut out = Vec::new();
    if let Some(c) = study.cases.iter().find(|c| c.name == "paper-s5-c2") {
        let reproduced = c
            .methods
            .iter()
            .filter(|m| m.planner.is_from_paper() && m.planner != PlannerKind::Tps)
            .all(|m| {
                m.paper
                    .is_some_and(|p| (m.total_distance - p.total_distance).abs() < D_T_TOLERANCE)
            });
        out.push(Finding {
            title: "Table 2 has a typo in swarm 5, failure case 2".into(),
            text: format!(
                "Table 2 lists drones {{1, 2, 3, 7, 8, 9}} as failed, but Table 4(e) lists pairs with \
                 drone 9 (4-9, 5-9, 6-9), which needs it to survive. With {{1, 2, 3, 7, 8}} failed, \
                 DOA and TOA give Table 6's D_T for this case {}.",
                if reproduced {
                    "exactly"
                } else {
                    "only approximately (see Table 6 below)"
                }
            ),
        });
    }

    // The claim that crossing paths are never distance- or time-optimal.
    let crossings: Vec<String> = study
        .cases
        .iter()
        .flat_map(|c| {
            c.methods
                .iter()
                .filter(|m| m.planner.is_from_paper() && m.planner != PlannerKind::Tps)
                .filter(|m| !m.crossing_paths.is_empty())
                .map(move |m| {
                    let pairs: Vec<String> = m
                        .crossing_paths
                        .iter()
                        .map(|[p, q]| format!("{p} and {q}"))
                        .collect();
                    format!(
                        "{} {} (drones {})",
                        c.name,
                        m.planner.name().to_uppercase(),
                        pairs.join(", ")
                    )
                })
        })
        .collect();
    out.push(Finding {
        title: "Crossing paths can be time- or distance-optimal".into(),
        text: if crossings.is_empty() {
            "Section IV.B argues that two moves with crossing paths are never distance- or \
             time-optimal. No DOA or TOA plan in these cases has crossing straight paths, so the \
             claim is not contradicted here."
                .into()
        } else {
            format!(
                "Section IV.B argues that two moves with crossing paths are never distance- or \
                 time-optimal, so optimal moves cannot collide. The paper's own chain searches \
                 choose crossing straight paths in: {}. The argument holds for an unrestricted \
                 assignment minimising D_T (uncrossing two paths shortens their sum), but DOA \
                 and TOA only choose among chains of higher-to-lower moves with line of sight, \
                 and TOA's D_M objective does not penalise crossings at all.",
                crossings.join("; ")
            )
        },
    });

    // Near misses of the paper's searches with hovering drones.
    let mut closest: Option<(f64, String)> = None;
    for c in &study.cases {
        for m in c
            .methods
            .iter()
            .filter(|m| m.planner.is_from_paper() && m.planner != PlannerKind::Tps)
        {
            if let (Some(d), Some([p, q])) = (m.min_separation, m.min_separation_pair)
                && closest.as_ref().is_none_or(|(best, _)| d < *best)
            {
                closest = Some((
                    d,
                    format!(
                        "{} {} (drones {p} and {q})",
                        c.name,
                        m.planner.name().to_uppercase()
                    ),
                ));
            }
        }
    }
    if let Some((d, at)) = closest {
        out.push(Finding {
            title: "Line of sight is not a safety margin".into(),
            text: format!(
                "Algorithms 1 and 2 avoid collisions only through line of sight. The closest \
                 approach of any DOA or TOA flight is {d:.4} m, in {at}: safe for drones of radius \
                 up to {:.3} m, but a move that passes that close to a hovering drone is allowed \
                 by the rule however large the drones are. The exact planners report a separation \
                 certificate instead (capt).",
                d / 2.0
            ),
        });
    }

    // TPS plans that differ from the paper's.
    let tps_differs: Vec<String> = study
        .cases
        .iter()
        .filter_map(|c| {
            let m = c.methods.iter().find(|m| m.planner == PlannerKind::Tps)?;
            let p = m.paper?;
            ((m.total_distance - p.total_distance).abs() >= D_T_TOLERANCE).then(|| {
                format!(
                    "{} (ours {:.4} m, the paper's {:.4} m)",
                    c.name, m.total_distance, p.total_distance
                )
            })
        })
        .collect();
    if !tps_differs.is_empty() {
        out.push(Finding {
            title: "TPS is under-specified".into(),
            text: format!(
                "The paper gives Eq. 1 but not how correspondences are found or how a drone's slot \
                 is read off the spline. regroup's TPS-RPM reading reproduces the paper's TPS D_T in \
                 the other cases but differs in: {}. These differences, and the KE and E that follow \
                 from them, are a different TPS plan, not a different simulation.",
                tps_differs.join("; ")
            ),
        });
    }

    // Table 7.
    let limits: Vec<String> = study
        .cases
        .iter()
        .filter_map(|c| {
            let paper = c.lambda_limit.paper?;
            let ours = match c.lambda_limit.first_failure {
                Some(_) => format_lambda(c.lambda_limit.limit),
                None => format!("none up to {:.0e}", c.lambda_limit.limit),
            };
            Some(format!("{} ours {ours}, the paper's {paper}", c.name))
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
    // Three survivors not on one line determine a planar affine map exactly: the spline's
    // bending part is zero, so lambda (which weighs only the bending energy in Eq. 1) cannot
    // change the fit. (The drones start at their slots.)
    let affine_exact = |c: &CaseStudy| {
        let survivors: Vec<[f64; 2]> = (1..=c.drones)
            .filter(|d| !c.failed.contains(d))
            .filter_map(|d| c.slots.get(d - 1).copied())
            .collect();
        let [a, b, p] = survivors[..] else {
            return false;
        };
        let twice_area = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
        twice_area.abs() > 1e-9
    };
    let three: Vec<String> = study
        .cases
        .iter()
        .filter(|c| affine_exact(c))
        .filter_map(|c| {
            Some(format!(
                "{}, the paper's limit {}",
                c.name, c.lambda_limit.paper?
            ))
        })
        .collect();
    let three = if three.is_empty() {
        String::new()
    } else {
        format!(
            " Where three survivors not on one line remain ({}), an affine map takes them \
             exactly onto their slots, so a spline fitted to a fixed correspondence has no \
             bending and Eq. 1's lambda has no effect at any value (in every fit of an annealing \
             too: each fits three points): a finite limit there means the paper's lambda acts on \
             something else, on the affine part (as in Chui and Rangarajan's TPS-RPM, whose \
             second regulariser pulls the affine map towards the identity) or on a spline with \
             more control points than the survivors.",
            three.join(", ")
        )
    };
    out.push(Finding {
        title: format!(
            "Table 7 is not reproduced ({near} of {} limits within a factor of 2)",
            study.cases.len()
        ),
        text: format!(
            "The paper's lambda limits depend on its TPS implementation and coordinate scale, \
             neither of which it states. In regroup's TPS-RPM (lambda weighs Eq. 1's bending \
             energy in metres), the spline stays valid and collision-free for much larger lambdas \
             in most cases, because the nearly affine map still sends each drone nearest to a \
             distinct slot; in others the plan changes already at tiny lambdas, a sign of how \
             sensitive the annealed correspondence is (the paper: TPS is 'sometimes \
             unpredictable').{three} Per case: {}.",
            limits.join("; ")
        ),
    });

    out.push(Finding {
        title: "Eq. 13 as printed gives every method the same D_C%".into(),
        text: "Eq. 13 has the minimum over the methods in its numerator, which makes D_C% one \
               number per case; Fig. 8 shows one bar per method. regroup uses each method's own \
               smallest separation over the largest among the methods."
            .into(),
    });
    out.push(Finding {
        title: "The energy constant is not given".into(),
        text: format!(
            "Section VI says only P^2 ∝ T^3. regroup uses P = k_P T^1.5 per rotor with k_P = {} \
             W/N^1.5, calibrated on one entry (swarm 1 case 1, DOA); the other 35 energies are \
             predictions.",
            study.power_constant
        ),
    });
    out
}

#[cfg(test)]
mod tests {
    use super::format_lambda;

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
