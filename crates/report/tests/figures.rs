//! Issue 14: the figures' legends covered data (slot (8, 8) of swarm 5 case 2, in the upper
//! right corner where the legend sat), and Fig. 8's axis ran to 140 % for quantities of 0-100 %.

use regroup_report::figures::{formation_figure, indices_figure};
use regroup_report::study::{self, Study, StudyOptions};

fn study_of(case: &str) -> Study {
    let options = StudyOptions {
        cases: vec![case.to_owned()],
        ..StudyOptions::default()
    };
    study::run(&options, &|_| {}).expect("study")
}

/// Every `<text>` of an SVG written by plotters: its y attribute and its content.
fn texts(svg: &str) -> Vec<(f64, String)> {
    svg.split("<text ")
        .skip(1)
        .map(|element| {
            let y = element
                .split("y=\"")
                .nth(1)
                .and_then(|rest| rest.split('"').next())
                .and_then(|v| v.parse().ok())
                .expect("a y attribute");
            let content = element
                .split_once('>')
                .map(|(_, rest)| rest.split("</text>").next().unwrap_or("").trim().to_owned())
                .unwrap_or_default();
            (y, content)
        })
        .collect()
}

#[test]
fn the_legend_sits_in_its_own_strip_above_the_panels() {
    let study = study_of("paper-s5-c2");
    let svg = formation_figure(&study.cases[0]).unwrap();
    let texts = texts(&svg);
    // One legend for the figure, not one per panel.
    let legend: Vec<&(f64, String)> = texts.iter().filter(|(_, t)| t == "failed").collect();
    assert_eq!(legend.len(), 1, "{legend:?}");
    // Above every panel's caption (the panels begin below the title and the strip).
    let legend_y = legend[0].0;
    let captions: Vec<f64> = texts
        .iter()
        .filter(|(_, t)| t.contains("D_T"))
        .map(|(y, _)| *y)
        .collect();
    assert_eq!(captions.len(), study.cases[0].methods.len());
    assert!(
        captions.iter().all(|&y| y > legend_y + 10.0),
        "legend at {legend_y}, captions at {captions:?}"
    );
}

#[test]
fn fig_8_runs_from_0_to_100_percent() {
    let study = study_of("paper-s1-c2");
    let svg = indices_figure(&study).unwrap();
    let ticks: Vec<f64> = texts(&svg)
        .iter()
        .filter_map(|(_, t)| t.parse::<f64>().ok())
        .collect();
    assert!(ticks.contains(&100.0) && ticks.contains(&0.0), "{ticks:?}");
    assert!(ticks.iter().all(|&t| t <= 100.0), "{ticks:?}");
    // The legend is drawn once, above the three panels.
    assert_eq!(texts(&svg).iter().filter(|(_, t)| t == "TPS").count(), 1);
}
