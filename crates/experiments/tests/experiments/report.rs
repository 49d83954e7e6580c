//! `docs/report/REPORT.md` is what `consor report` wrote: its two tables, rendered again
//! from the committed `results.json` by the renderer of this build, are the committed
//! ones, prose included (a hand edit of either, or a renderer that drifts from them,
//! fails here). The rows of methods that were not run are not in `results.json`; they
//! are read from the committed table and must sit where the renderer puts them.

use consor_eval::Evaluation;
use consor_experiments::report::table_markdown;
use std::path::Path;

fn repository() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// The section of `report` under the heading `title`, up to the next heading.
fn section<'r>(report: &'r str, title: &str) -> &'r str {
    let start = report
        .find(&format!("## {title}\n"))
        .unwrap_or_else(|| panic!("REPORT.md has no section {title}"));
    let end = report[start + 3..]
        .find("\n## ")
        .map_or(report.len(), |e| start + 3 + e + 1);
    &report[start..end]
}

#[test]
fn the_committed_report_tables_are_what_the_renderer_writes_from_results_json() {
    let read = |p: &str| std::fs::read_to_string(repository().join(p)).unwrap();
    let report = read("docs/report/REPORT.md");
    let results: serde_json::Value =
        serde_json::from_str(&read("docs/report/results.json")).unwrap();
    for (key, title, seen) in [
        ("test", "Table I — seen objects, unseen arrangements", true),
        ("unseen-test", "Table II — unseen objects", false),
    ] {
        let committed = section(&report, title);
        let evaluations: Vec<(String, Evaluation)> = results[key]
            .as_object()
            .unwrap_or_else(|| panic!("results.json has no {key}"))
            .iter()
            .map(|(name, v)| (name.clone(), serde_json::from_value(v.clone()).unwrap()))
            .collect();
        let scored: Vec<(&str, &Evaluation)> =
            evaluations.iter().map(|(n, e)| (n.as_str(), e)).collect();
        let not_run: Vec<(String, String)> = committed
            .lines()
            .filter_map(|l| {
                let (name, rest) = l.strip_prefix("| ")?.split_once(" | not run: ")?;
                let why = rest.strip_suffix(" | | | | |")?;
                Some((name.to_string(), why.to_string()))
            })
            .collect();
        let file = Path::new("out/dataset").join(format!("{key}.jsonl"));
        let rendered = table_markdown(seen, &file, scored[0].1.examples, &scored, &not_run);
        assert_eq!(rendered.trim_end(), committed.trim_end(), "{title}");
    }
}
