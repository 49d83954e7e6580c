//! `consor train`, `eval`, `arrange` end to end on a tiny dataset: the flags and the
//! JSON shapes other programs rely on.

use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn consor(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_consor"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(args: &[&str]) -> String {
    let o = consor(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

/// A small generated dataset in `dir/data`.
fn dataset(dir: &Path, goal_scenes: &str, unseen: &str) -> std::path::PathBuf {
    let data = dir.join("data");
    ok(&[
        "dataset",
        "--out",
        &s(&data),
        "--goal-scenes-per-schema",
        goal_scenes,
        "--unseen-goal-scenes-per-schema",
        unseen,
    ]);
    data
}

/// A tiny model trained for one epoch on `data`, into `run`.
fn tiny_run(data: &Path, run: &Path) -> Vec<String> {
    [
        "train",
        "--data",
        &s(data),
        "--out",
        &s(run),
        "--epochs",
        "1",
        "--limit",
        "300",
        "--d-model",
        "32",
        "--layers",
        "1",
        "--d-ff",
        "64",
    ]
    .iter()
    .map(|x| x.to_string())
    .collect()
}

#[test]
fn train_eval_arrange() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "40", "0");
    let run = dir.path().join("run");
    let owned = tiny_run(&data, &run);
    let train_args: Vec<&str> = owned.iter().map(String::as_str).collect();
    let out = ok(&train_args);
    assert!(out.contains("best validation success rate"), "{out}");
    for f in [
        "best.ckpt",
        "last.ckpt",
        "optimizer.bpk",
        "log.csv",
        "state.json",
        "config.json",
    ] {
        assert!(run.join(f).exists(), "{f}");
    }
    // A second run into the same folder needs --resume.
    let again = consor(&train_args);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));

    let model = run.join("best.ckpt");
    let test = data.join("test.jsonl");
    let v: Value = serde_json::from_str(&ok(&[
        "eval",
        "--data",
        &s(&test),
        "--model",
        &s(&model),
        "--json",
    ]))
    .unwrap();
    assert_eq!(v["method"], "consor-benchmark");
    let n = v["examples"].as_u64().unwrap();
    assert!(n > 0);
    let mut total = 0;
    for (schema, g) in v["by_schema"].as_object().unwrap() {
        assert!(["class", "utility", "affordance", "ooe"].contains(&schema.as_str()));
        for key in [
            "n",
            "success_rate",
            "nsed_mean",
            "nsed_sd",
            "ceiling",
            "bayes_bound",
            "bayes_bound_error",
        ] {
            assert!(g.get(key).is_some(), "{schema} lacks {key}");
        }
        let c = g["ceiling"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&c));
        let b = g["bayes_bound"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&b));
        total += g["n"].as_u64().unwrap();
    }
    assert_eq!(total, n);
    assert_eq!(v["overall"]["n"].as_u64().unwrap(), n);
    let table = ok(&["eval", "--data", &s(&test), "--model", &s(&model)]);
    assert!(
        table.contains("uniform-prior")
            && table.contains("Bayes bound")
            && table.contains("overall"),
        "{table}"
    );

    let scene = dir.path().join("scene.json");
    std::fs::write(
        &scene,
        r#"{"scene": {"1": ["Apple", "Potato"], "2": ["Cup"], "table": ["Tomato", "Bowl"]}}"#,
    )
    .unwrap();
    let v: Value = serde_json::from_str(&ok(&[
        "arrange",
        &s(&scene),
        "--model",
        &s(&model),
        "--json",
    ]))
    .unwrap();
    assert_eq!(v["scene"]["table"], serde_json::json!([]));
    assert_eq!(v["placements"].as_array().unwrap().len(), 2);
    // The output reads back as a scene.
    let placed = dir.path().join("placed.json");
    std::fs::write(&placed, v.to_string()).unwrap();
    assert!(ok(&["sed", &s(&placed), &s(&placed)]).trim() == "0");
    let text = ok(&["arrange", &s(&scene), "--model", &s(&model)]);
    assert!(
        text.contains("+Tomato") && text.contains("container 2"),
        "{text}"
    );

    // Bad checkpoints and scenes are input errors, not panics.
    let garbage = dir.path().join("garbage.ckpt");
    std::fs::write(&garbage, "not a model").unwrap();
    let o = consor(&["arrange", &s(&scene), "--model", &s(&garbage)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a consor checkpoint"));
    let empty_table = dir.path().join("done.json");
    std::fs::write(&empty_table, r#"{"scene": {"1": ["Apple"], "table": []}}"#).unwrap();
    let o = consor(&["arrange", &s(&empty_table), "--model", &s(&model)]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn baselines_oracle_and_compare() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "40", "10");
    let abdo = dir.path().join("abdo.json");
    let out = ok(&[
        "train-baseline",
        "abdo-cf",
        "--data",
        &s(&data),
        "--out",
        &s(&abdo),
    ]);
    assert!(out.contains("known ratings"), "{out}");
    let test = data.join("test.jsonl");
    let unseen = data.join("unseen-test.jsonl");
    let eval = |method: &str| -> Value {
        serde_json::from_str(&ok(&[
            "eval",
            "--method",
            method,
            "--model",
            &s(&abdo),
            "--data",
            &s(&test),
            "--json",
        ]))
        .unwrap()
    };
    let a = eval("abdo-cf");
    assert_eq!(a["method"], "abdo-cf");
    assert!(a["by_schema"]["ooe"]["success_rate"].as_f64().unwrap() < 0.1);
    assert_eq!(eval("abdo-cf-context")["method"], "abdo-cf-context");
    // Abdo-CF refuses unseen objects by name.
    let o = consor(&[
        "eval",
        "--method",
        "abdo-cf",
        "--model",
        &s(&abdo),
        "--data",
        &s(&unseen),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unseen objects"));
    // The oracle's success rate is the ceiling's (up to how ties fall).
    let v: Value = serde_json::from_str(&ok(&[
        "eval",
        "--method",
        "oracle",
        "--data",
        &s(&test),
        "--json",
    ]))
    .unwrap();
    let (sr, c) = (
        v["overall"]["success_rate"].as_f64().unwrap(),
        v["overall"]["ceiling"].as_f64().unwrap(),
    );
    assert!((sr - c).abs() < 0.05, "oracle {sr} vs ceiling {c}");
    // The Bayes oracle scores its bound within the stated error, and at least as well
    // as the uniform-prior oracle.
    let v: Value = serde_json::from_str(&ok(&[
        "eval",
        "--method",
        "bayes-oracle",
        "--data",
        &s(&test),
        "--json",
    ]))
    .unwrap();
    let o = &v["overall"];
    let (bayes, bound, error) = (
        o["success_rate"].as_f64().unwrap(),
        o["bayes_bound"].as_f64().unwrap(),
        o["bayes_bound_error"].as_f64().unwrap(),
    );
    assert!(
        (bayes - bound).abs() <= error,
        "{bayes} vs {bound} ± {error}"
    );
    assert!(
        sr <= bound + error,
        "uniform-prior oracle {sr} above {bound} ± {error}"
    );
    // The LLM without an endpoint or log is a usage error naming what is missing.
    let o = consor(&["eval", "--method", "llm", "--data", &s(&test)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--endpoint"));

    let v: Value = serde_json::from_str(&ok(&[
        "compare",
        "--data-dir",
        &s(&data),
        "--methods",
        "abdo-cf,oracle,llm",
        "--abdo-cf",
        &s(&abdo),
        "--llm-log-dir",
        &s(&dir.path().join("no-logs")),
        "--json",
    ]))
    .unwrap();
    let seen = &v["seen"]["methods"];
    assert_eq!(seen["abdo-cf"], a);
    assert!(seen["llm"]["not_run"]
        .as_str()
        .unwrap()
        .contains("no LLM endpoint"));
    assert!(v["unseen"]["methods"]["abdo-cf"]["not_run"].is_string());
    assert!(v["unseen"]["methods"]["oracle"]["overall"]["success_rate"].is_number());
    assert_eq!(
        v["published"]["seen"]["Abdo-CF (paper)"]["ooe"]["success_rate"],
        0.0
    );
    let text = ok(&[
        "compare",
        "--data-dir",
        &s(&data),
        "--methods",
        "oracle",
        "--llm-log-dir",
        &s(dir.path()),
    ]);
    assert!(
        text.contains("Table I")
            && text.contains("Table II")
            && text.contains("uniform-prior consistency bound")
            && text.contains("Bayes bound"),
        "{text}"
    );
}

#[test]
fn report_quick_makes_every_file_and_matches_eval() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path(), "40", "10");
    let run = dir.path().join("run");
    let args = tiny_run(&data, &run);
    ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let models = dir.path().join("models");
    std::fs::create_dir_all(&models).unwrap();
    std::fs::copy(run.join("best.ckpt"), models.join("consor.ckpt")).unwrap();
    let out = dir.path().join("report");
    let o = consor(&[
        "report",
        "--data-dir",
        &s(&data),
        "--models",
        &s(&models),
        "--out",
        &s(&out),
        "--quick",
        "--runs",
        &s(&dir.path().join("runs")),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    // Every referenced file exists; every PNG decodes.
    let mut referenced = 0;
    for part in md.split("](").skip(1) {
        let target = &part[..part.find(')').unwrap()];
        let path = out.join(target);
        assert!(path.exists(), "REPORT.md references missing {target}");
        referenced += 1;
        if target.ends_with(".png") {
            let decoder = png::Decoder::new(std::fs::File::open(&path).unwrap());
            let mut reader = decoder.read_info().unwrap();
            let mut buf = vec![0; reader.output_buffer_size()];
            let info = reader.next_frame(&mut buf).unwrap();
            assert!(info.width > 100 && info.height > 100, "{target}");
        }
    }
    for section in [
        "Table I",
        "Table II",
        "Where the context runs out",
        "leaks the goal",
        "four schemas",
        "amount of training data",
        "Run times",
    ] {
        assert!(md.contains(section), "missing section {section}");
    }
    assert!(referenced >= 2 * (4 + 12 + 2), "{referenced} references");
    // The tables' numbers are those of `consor eval --json` on the same data.
    let results: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap();
    let test = data.join("test.jsonl");
    let eval: Value = serde_json::from_str(&ok(&[
        "eval",
        "--data",
        &s(&test),
        "--model",
        &s(&models.join("consor.ckpt")),
        "--json",
    ]))
    .unwrap();
    assert_eq!(results["test"]["consor-benchmark"], eval);
    let oracle: Value = serde_json::from_str(&ok(&[
        "eval",
        "--method",
        "oracle",
        "--data",
        &s(&test),
        "--json",
    ]))
    .unwrap();
    assert_eq!(results["test"]["oracle"], oracle);
    let sr = eval["by_schema"]["class"]["success_rate"].as_f64().unwrap();
    assert!(md.contains(&format!("{:.1} %", 100.0 * sr)));
}
