//! `regroup paper` on a subset (swarm 1, both cases): the D_T values against the paper's Table 6,
//! every file of the report present and parseable, and `index.html` rendered by a real headless
//! browser (Chromium). Without a browser the rendering check is skipped with a message locally;
//! under CI (`CI` set) a missing browser fails the test, and `.ci/run` installs one.

use std::path::Path;
use std::process::Command;

mod common;
use common::chromium;

fn render(browser: &Path, page: &Path, profile: &Path) -> (String, String) {
    common::dump_dom(browser, &format!("file://{}", page.display()), profile)
}

#[test]
fn paper_on_swarm_1_writes_a_report_that_a_browser_renders() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let output = Command::new(env!("CARGO_BIN_EXE_regroup"))
        .args([
            "paper",
            "--cases",
            "paper-s1-c1,paper-s1-c2",
            "--json",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );

    // D_T of DOA and TOA against Table 6, read from the project's copy of the paper's numbers.
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let tables: serde_json::Value =
        serde_json::from_str(include_str!("../../../data/paper_tables.json")).unwrap();
    let cases = json["study"]["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2);
    let mut checked = 0;
    for case in cases {
        for method in case["methods"].as_array().unwrap() {
            let name = method["planner"].as_str().unwrap().to_uppercase();
            if name != "DOA" && name != "TOA" {
                continue;
            }
            let published = tables["table6"]
                .as_array()
                .unwrap()
                .iter()
                .find(|r| {
                    r["swarm"] == case["swarm"]
                        && r["case"] == case["case"]
                        && r["method"] == name.as_str()
                })
                .unwrap();
            let ours = method["total_distance"].as_f64().unwrap();
            assert!((ours - published["D_T_m"].as_f64().unwrap()).abs() < 0.5e-4);
            checked += 1;
        }
    }
    assert_eq!(checked, 4);

    // Every file named in the report, parseable.
    let results: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    assert!(results["summary"]["d_t_searches_total"].as_u64() == Some(4));
    for csv in [
        "table6.csv",
        "tables3_5_d_c.csv",
        "table7.csv",
        "certificates.csv",
    ] {
        let text = std::fs::read_to_string(out.join(csv)).unwrap();
        let mut lines = text.lines();
        let columns = lines.next().unwrap().split(',').count();
        let rows: Vec<&str> = lines.collect();
        assert!(!rows.is_empty(), "{csv} has rows");
        assert!(
            rows.iter().all(|r| r.split(',').count() == columns),
            "{csv}"
        );
    }
    for svg in [
        "figures/paper-s1-c1.svg",
        "figures/paper-s1-c2.svg",
        "figures/fig8-indices.svg",
    ] {
        let text = std::fs::read_to_string(out.join(svg)).unwrap();
        assert!(
            text.trim_start().starts_with("<svg") && text.trim_end().ends_with("</svg>"),
            "{svg}"
        );
    }
    // A player per case and planner, linked from the report.
    let index = std::fs::read_to_string(out.join("index.html")).unwrap();
    for case in ["paper-s1-c1", "paper-s1-c2"] {
        for planner in common::PLANNERS {
            let file = format!("players/{case}-{planner}.html");
            let page = std::fs::read_to_string(out.join(&file)).unwrap();
            assert!(page.contains("window.regroupPlayer"), "{file}");
            assert!(
                index.contains(&format!("href=\"{file}\"")),
                "{file} is linked"
            );
        }
    }
    // The certificates: swarm 1 case 2's DOA plan passes 1.2649 m between drones 3 and 5 under
    // synchronized straight moves (by hand: drone 5 flies from (4, 4) to slot 2 at (-2, 2) and
    // passes 8 / sqrt 40 m from drone 3 hovering at (2, 2), 40 % of the way), above
    // 2 r_d + margin = 1.25 m.
    let certificates = std::fs::read_to_string(out.join("certificates.csv")).unwrap();
    assert!(
        certificates
            .lines()
            .any(|l| l.starts_with("1,2,doa,true,3,5,1.26491106")),
        "{certificates}"
    );
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    // Self-contained: nothing loaded from anywhere (SVG's xmlns is a name, not a load).
    for load in [
        "src=\"http",
        "href=\"http",
        "<link",
        "<script src",
        "@import",
    ] {
        assert!(!html.contains(load), "index.html loads something: {load}");
    }
    assert!(
        html.contains("regroup paper --cases paper-s1-c1,paper-s1-c2"),
        "the command"
    );
    // Swarm 1 case 1 keeps drones 2, 3 and 4, at (-2, 2), (2, 2) and (-4, 4): not on one line,
    // so the Table 7 finding names it (and only it: case 2 keeps four drones).
    assert!(
        html.contains("three survivors not on one line remain (paper-s1-c1, the paper"),
        "the three-survivor Table 7 finding"
    );
    // Table 7. Swarm 1 case 1's three survivors are mapped exactly by an affine map, which Eq. 1's
    // lambda does not penalise: TPS cannot fail there at any lambda, since it is valid at 0 (its
    // D_T is the paper's, checked above for DOA/TOA and equal to them in Table 6). The summary
    // counts exactly the cases with a failure, and table7.csv leaves their limit empty.
    let cases = results["study"]["cases"].as_array().unwrap();
    let limits: Vec<&serde_json::Value> = cases.iter().map(|c| &c["lambda_limit"]).collect();
    let s1c1 = cases.iter().find(|c| c["name"] == "paper-s1-c1").unwrap();
    assert!(
        s1c1["lambda_limit"]["first_failure"].is_null(),
        "{}",
        s1c1["lambda_limit"]
    );
    let found = limits
        .iter()
        .filter(|l| !l["first_failure"].is_null())
        .count();
    assert_eq!(
        results["summary"]["lambda_found"].as_u64(),
        Some(found as u64)
    );
    let table7 = std::fs::read_to_string(out.join("table7.csv")).unwrap();
    assert!(
        table7
            .lines()
            .any(|l| l.starts_with("1,1,,") && l.ends_with(",,8.8748")),
        "{table7}"
    );
    assert!(
        html.contains(&format!("a finite TPS lambda limit in {found} of 2")),
        "the Table 7 summary"
    );
    // Issue 14: no number in the report prints as a negative zero (a D_T difference below the
    // table's 4 decimals showed as -0.0 in 21 cells of the full report).
    let negative_zero = negative_zeros(&html);
    assert!(
        negative_zero.is_empty(),
        "negative zeros: {negative_zero:?}"
    );
    // No staging folder left beside the report.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(".regroup-report")
        })
        .collect();
    assert!(leftovers.is_empty());

    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have a browser: .ci/run installs Debian's chromium"
        );
        eprintln!("SKIPPED the browser check: no chromium on PATH (apt-get install chromium)");
        return;
    };
    let (dom, log) = render(
        &browser,
        &out.join("index.html"),
        &dir.path().join("profile"),
    );
    assert!(dom.contains("<table"), "the tables render");
    assert!(dom.contains("<svg"), "an SVG renders");
    assert!(dom.contains("Table 6"), "the Table 6 heading renders");
    assert!(!log.contains("Uncaught"), "no script errors: {log}");
    assert!(!log.contains(":CONSOLE"), "no console errors: {log}");
}

#[test]
fn paper_output_is_byte_identical_run_to_run_and_with_one_or_two_threads() {
    let run = |threads: &str| {
        let dir = tempfile::tempdir().unwrap();
        let output = Command::new(env!("CARGO_BIN_EXE_regroup"))
            .args(["paper", "--cases", "paper-s3-c1", "--out", "report"])
            .current_dir(dir.path())
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(
            output.status.success(),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
        let read = |name: &str| std::fs::read(dir.path().join("report").join(name)).unwrap();
        (read("results.json"), read("index.html"), read("table6.csv"))
    };
    let one = run("1");
    assert_eq!(one, run("2"), "1 and 2 threads");
    assert_eq!(one, run("2"), "a second run");
}

/// The numbers in `text` that are a minus sign before a zero with only zeros after it
/// (`-0`, `-0.0`, `-0.0000`), found by scanning rather than by pattern crate.
fn negative_zeros(text: &str) -> Vec<String> {
    let bytes = text.as_bytes();
    let mut found = Vec::new();
    for (i, _) in text.match_indices("-0") {
        // A minus that starts a number, not one inside a word or an id ("s1-c2").
        if i > 0 && (bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'.') {
            continue;
        }
        let rest = &text[i + 1..];
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(rest.len());
        let number = &rest[..end];
        if number.chars().all(|c| c == '0' || c == '.') {
            found.push(format!("-{number}"));
        }
    }
    found
}
