//! Every status code of the API, over real connections to a running server.

mod common;

use common::{error_of, request, request_with, start};
use consor_server::homes::{HomesConfig, Tokens};
use consor_server::ServerConfig;
use serde_json::Value;
use std::time::Duration;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

const KITCHEN: &str = r#"{"scene": {"pantry": ["rice", "Folgers instant coffee"], "top drawer": ["fork", "soup spoon"], "table": ["ground coffee", "teaspoon"]}}"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn arrange_answers_placements_with_reasons() {
    let server = start(ServerConfig::default()).await;
    let (status, body) = request(server.addr, "POST", "/v1/arrange", KITCHEN).await;
    assert_eq!(status, 200, "{body}");
    let v: Value = serde_json::from_str(&body).unwrap();
    let placements = v["placements"].as_array().unwrap();
    assert_eq!(placements.len(), 2);
    assert!(v["ask"].as_array().unwrap().is_empty());
    assert!(v["scene"]["table"].as_array().unwrap().is_empty());
    for p in placements {
        let container = p["container"].as_str().unwrap();
        // The object is in the arranged scene where the placement says.
        assert!(v["scene"][container]
            .as_array()
            .unwrap()
            .contains(&p["object"]));
        let prob = p["probability"].as_f64().unwrap();
        let runner = p["runner_up"]["probability"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&prob) && runner <= prob);
        assert_ne!(p["runner_up"]["container"], p["container"]);
        // Everything named as the reason is placed in the chosen receptacle.
        for b in p["because"].as_array().unwrap() {
            assert!(v["scene"][container].as_array().unwrap().contains(b));
        }
        assert!(!p["principle"].as_str().unwrap().is_empty());
    }
    let coffee = placements
        .iter()
        .find(|p| p["object"] == "ground coffee")
        .unwrap();
    assert_eq!(coffee["container"], "pantry");
    assert_eq!(coffee["because"][0], "Folgers instant coffee");
    // Each reason is its receptacle's rule, or says which rule it is not.
    for p in placements {
        let rule = v["rules"][p["container"].as_str().unwrap()]
            .as_str()
            .unwrap();
        let principle = p["principle"].as_str().unwrap();
        assert!(
            principle == format!("the container's rule: {rule}")
                || principle.ends_with(&format!(
                    "the container's rule is {rule}, which the name does not tell"
                )),
            "{principle} against the rule {rule}"
        );
    }
    assert_eq!(coffee["principle"], "the container's rule: pantry food");
    // A rule per receptacle that holds something, in the scene's order.
    let rules: Vec<&String> = v["rules"].as_object().unwrap().keys().collect();
    assert_eq!(rules, ["pantry", "top drawer"]);
    assert!(
        v["method"].as_str().unwrap().starts_with("consor-evidence"),
        "{v}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ask_below_leaves_uncertain_objects_on_the_table_with_a_question() {
    let server = start(ServerConfig::default()).await;
    let (_, all) = request(server.addr, "POST", "/v1/arrange", KITCHEN).await;
    let all: Value = serde_json::from_str(&all).unwrap();
    let mut body: Value = serde_json::from_str(KITCHEN).unwrap();
    body["ask_below"] = Value::from(1.0);
    let (status, text) = request(server.addr, "POST", "/v1/arrange", &body.to_string()).await;
    assert_eq!(status, 200, "{text}");
    let v: Value = serde_json::from_str(&text).unwrap();
    // Every probability is under 1, so everything is asked.
    assert!(v["placements"].as_array().unwrap().is_empty());
    let ask = v["ask"].as_array().unwrap();
    assert_eq!(ask.len(), 2);
    assert_eq!(v["scene"]["table"].as_array().unwrap().len(), 2);
    for q in ask {
        let placed = all["placements"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["object"] == q["object"])
            .unwrap();
        // The options are the placement's best and runner-up, named in the question.
        assert_eq!(q["options"][0], placed["container"]);
        assert_eq!(q["options"][1], placed["runner_up"]["container"]);
        let question = q["question"].as_str().unwrap();
        assert!(question.starts_with(&format!(
            "Should the {} go with the ",
            q["object"].as_str().unwrap()
        )));
        for o in q["options"].as_array().unwrap() {
            assert!(
                question.contains(&format!("({})", o.as_str().unwrap())),
                "{question}"
            );
        }
    }
    // A threshold at 0 asks nothing.
    body["ask_below"] = Value::from(0.0);
    let (_, text) = request(server.addr, "POST", "/v1/arrange", &body.to_string()).await;
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["placements"].as_array().unwrap().len(), 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_json_is_400_with_line_and_column() {
    let server = start(ServerConfig::default()).await;
    let (status, body) = request(
        server.addr,
        "POST",
        "/v1/arrange",
        "{\"scene\": {\n  \"a\": [\"x\"],\n  \"table\": [\"y\"",
    )
    .await;
    assert_eq!(status, 400);
    let v: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(v["line"], 3);
    assert!(error_of(&body).contains("line 3"), "{body}");
    let (status, _) = request(server.addr, "POST", "/v1/arrange", "").await;
    assert_eq!(status, 400);
    let (status, _) = request(server.addr, "POST", "/v1/knowledge", "{names: 1}").await;
    assert_eq!(status, 400);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bodies_are_utf8_a_byte_order_mark_is_skipped() {
    let server = start(ServerConfig::default()).await;
    let scene = r#"{"scene": {"pantry": ["rice"], "table": ["pasta"]}}"#;
    let bom = [&b"\xEF\xBB\xBF"[..], scene.as_bytes()].concat();
    let (status, body) = request(server.addr, "POST", "/v1/arrange", &bom).await;
    assert_eq!(status, 200, "{body}");
    let utf16: Vec<u8> = [0xFF, 0xFE]
        .into_iter()
        .chain(scene.encode_utf16().flat_map(u16::to_le_bytes))
        .collect();
    let (status, body) = request(server.addr, "POST", "/v1/arrange", &utf16).await;
    assert_eq!(status, 400, "{body}");
    assert_eq!(
        error_of(&body),
        "the request body is UTF-16 (little-endian); send UTF-8"
    );
    let bad = b"{\"scene\": {\"pantry\": [\"ri\xFFce\"], \"table\": [\"pasta\"]}}";
    let (status, body) = request(server.addr, "POST", "/v1/arrange", bad).await;
    assert_eq!(status, 400, "{body}");
    let v: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(
        (v["line"].as_u64(), v["column"].as_u64()),
        (Some(1), Some(26))
    );
    assert!(error_of(&body).contains("byte 0xff at offset 25"), "{body}");
    // An unknown route of 8 KiB is quoted cut, with its length.
    let long = format!("/{}", "x".repeat(8 << 10));
    let (status, body) = request(server.addr, "GET", &long, "").await;
    assert_eq!(status, 404);
    assert!(
        body.len() < 400 && error_of(&body).contains("(8,193 bytes)"),
        "{body}"
    );
    // and the server still serves
    let (status, _) = request(server.addr, "POST", "/v1/arrange", scene).await;
    assert_eq!(status, 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn valid_json_consor_cannot_take_is_422() {
    let server = start(ServerConfig {
        limits: consor_service::Limits {
            max_objects: 5,
            max_receptacles: 2,
        },
        ..ServerConfig::default()
    })
    .await;
    for (body, says) in [
        (r#"[1, 2]"#, "invalid type: sequence"),
        (
            r#"{"scene": {"a": ["x"], "table": ["y"]}, "colour": 1}"#,
            "unknown field `colour`",
        ),
        (r#"{"scene": {"a": [1], "table": ["y"]}}"#, ""),
        (
            r#"{"scene": {"a": ["x"], "table": []}}"#,
            "nothing is on the table",
        ),
        (r#"{"scene": {"table": ["y"]}}"#, "no receptacles"),
        (
            r#"{"scene": {"a": ["x"], "Table ": ["z"], "table": ["y"]}}"#,
            "table",
        ),
        (
            r#"{"scene": {"a": ["x"], "table": ["y"]}, "ask_below": 1.5}"#,
            "ask_below",
        ),
        (
            r#"{"scene": {"a": ["x", "x", "x"], "table": ["y", "y", "y"]}}"#,
            "the scene holds more than 5 objects; at most 5 are taken",
        ),
        (
            r#"{"scene": {"a": ["x"], "b": [], "c": [], "table": ["y"]}}"#,
            "the scene has more than 2 receptacles; at most 2 are taken",
        ),
        // one rule for null: refused, optional keys too
        (
            r#"{"scene": {"a": ["x"], "table": ["y"]}, "ask_below": null}"#,
            "null for an optional key",
        ),
        (
            r#"{"objects": null, "scene": {"a": ["x"], "table": ["y"]}}"#,
            "null for an optional key",
        ),
        (
            r#"{"scene": {"a": ["x"], "table": null}}"#,
            "null is not a value here",
        ),
        (r#"{"scene": {"a": null, "table": ["y"]}}"#, "null"),
    ] {
        let (status, text) = request(server.addr, "POST", "/v1/arrange", body).await;
        assert_eq!(status, 422, "{body}: {text}");
        assert!(error_of(&text).contains(says), "{body}: {text}");
    }
    let (status, text) = request(
        server.addr,
        "POST",
        "/v1/schemas",
        r#"{"objects": ["Bowel"]}"#,
    )
    .await;
    assert_eq!(status, 422);
    assert!(error_of(&text).contains("Bowl"), "{text}");
    let (status, _) = request(server.addr, "POST", "/v1/knowledge", r#"{"names": [""]}"#).await;
    assert_eq!(status, 422);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn knowledge_schemas_health_metrics_openapi_and_page() {
    let server = start(ServerConfig::default()).await;
    let (status, text) = request(
        server.addr,
        "POST",
        "/v1/knowledge",
        r#"{"names": ["Folgers instant coffee", "Bowl"]}"#,
    )
    .await;
    assert_eq!(status, 200);
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v[0]["name"], "Folgers instant coffee");
    assert_eq!(v[0]["known"], false);
    assert_eq!(v[0]["synset"]["name"], "instant_coffee.n.01");
    assert_eq!(v[1]["known"], true);
    let knowledge_embedding = v[0]["embedding"].clone();
    let (status, text) = request(
        server.addr,
        "POST",
        "/v1/schemas",
        r#"{"objects": ["Bowl", "Cup", "Apple", "Book"]}"#,
    )
    .await;
    assert_eq!(status, 200);
    let v: Value = serde_json::from_str(&text).unwrap();
    assert!(v["class"].is_array() && v.get("aliased").is_some());
    let (status, text) = request(server.addr, "GET", "/v1/health", "").await;
    assert_eq!(status, 200);
    assert!(text.contains("\"status\":\"ok\""));
    // The embedding in use is named, and it is the one the knowledge entries name.
    let health: Value = serde_json::from_str(&text).unwrap();
    let embedding = health["embedding"].as_str().unwrap().to_string();
    assert!(
        ["all-mpnet-base-v2", "all-MiniLM-L6-v2"].contains(&embedding.as_str()),
        "{health}"
    );
    assert!(
        health["model"].as_str().unwrap().contains(&embedding),
        "{health}"
    );
    assert_eq!(knowledge_embedding.as_str(), Some(embedding.as_str()));
    let (status, text) = request(server.addr, "POST", "/v1/draw", KITCHEN).await;
    assert_eq!(status, 200);
    assert!(text.starts_with("<svg") && text.contains("pantry"));
    let (status, text) = request(server.addr, "GET", "/v1/openapi.json", "").await;
    assert_eq!(status, 200);
    let doc: Value = serde_json::from_str(&text).unwrap();
    // Every home route (as the document lists them): the bearer scheme and its errors.
    let home_routes: Vec<(&String, Vec<&String>)> = doc["paths"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(path, _)| path.starts_with("/v1/homes/"))
        .map(|(path, ops)| (path, ops.as_object().unwrap().keys().collect()))
        .collect();
    assert_eq!(home_routes.len(), 5, "{home_routes:?}");
    for (path, methods) in &home_routes {
        for method in methods {
            let op = &doc["paths"][path][method];
            assert!(op["security"][0].get("bearer").is_some(), "{path} {method}");
            for status in ["200", "401", "403", "422", "500"] {
                assert!(
                    op["responses"].get(status).is_some(),
                    "{path} {method} {status}"
                );
            }
            let others: &[&str] = if *method == "post" {
                &["413", "400"]
            } else {
                &["404"]
            };
            for status in others {
                assert!(
                    op["responses"].get(*status).is_some(),
                    "{path} {method} {status}"
                );
            }
        }
    }
    assert_eq!(
        doc["components"]["securitySchemes"]["bearer"]["scheme"],
        "bearer"
    );
    for schema in [
        "HomeView",
        "Updated",
        "Forgotten",
        "Corrections",
        "HomeNote",
    ] {
        assert!(
            doc["components"]["schemas"].get(schema).is_some(),
            "{schema}"
        );
    }
    assert_eq!(
        doc["components"]["schemas"]["SceneJson"]["properties"]["scene"]["additionalProperties"]
            ["type"],
        "array"
    );
    assert!(doc["components"]["schemas"]["Placement"]["properties"]
        .get("principle")
        .is_some());
    let (status, text) = request(server.addr, "GET", "/", "").await;
    assert_eq!(status, 200);
    assert!(text.contains("Put away"));
    let (status, _) = request(server.addr, "GET", "/app.js", "").await;
    assert_eq!(status, 200);
    let (status, text) = request(server.addr, "GET", "/metrics", "").await;
    assert_eq!(status, 200);
    assert!(
        text.contains("consor_http_requests_total{route=\"/v1/knowledge\",status=\"200\"} 1"),
        "{text}"
    );
    assert!(text.contains("consor_http_request_duration_seconds_bucket"));
    let (status, text) = request(server.addr, "GET", "/v1/nothing", "").await;
    assert_eq!(status, 404);
    assert!(error_of(&text).contains("/v1/nothing"));
    let (status, _) = request(server.addr, "DELETE", "/v1/arrange", "").await;
    assert_eq!(status, 405);
    let (_, text) = request(server.addr, "GET", "/metrics", "").await;
    assert!(
        text.contains("consor_http_errors_total{route=\"unmatched\",status=\"404\"} 1"),
        "{text}"
    );
}

/// Writes raw bytes and reads the status line of the answer, if one comes.
async fn raw(addr: std::net::SocketAddr, head: &str, body: &[u8]) -> Option<u16> {
    let mut stream = TcpStream::connect(addr).await.unwrap();
    stream.write_all(head.as_bytes()).await.ok()?;
    let _ = stream.write_all(body).await;
    let mut buf = vec![0u8; 4096];
    let n = stream.read(&mut buf).await.ok()?;
    let text = String::from_utf8_lossy(&buf[..n]);
    text.split_whitespace().nth(1)?.parse().ok()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn big_bodies_are_413_even_without_a_length() {
    let server = start(ServerConfig {
        max_body_bytes: 1000,
        ..ServerConfig::default()
    })
    .await;
    let big = format!(
        "{{\"scene\": {{\"a\": [\"{}\"], \"table\": [\"y\"]}}}}",
        "x".repeat(2000)
    );
    let (status, text) = request(server.addr, "POST", "/v1/arrange", &big).await;
    assert_eq!(status, 413);
    assert!(error_of(&text).contains("1000 bytes"));
    // Chunked, so the length is not declared: cut at the limit while reading.
    let chunk = "x".repeat(1500);
    let head = "POST /v1/arrange HTTP/1.1\r\nhost: x\r\ntransfer-encoding: chunked\r\n\r\n";
    let body = format!("{:x}\r\n{chunk}\r\n0\r\n\r\n", chunk.len());
    assert_eq!(raw(server.addr, head, body.as_bytes()).await, Some(413));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slow_body_is_408_and_the_server_keeps_serving() {
    let server = start(ServerConfig {
        request_timeout: Duration::from_millis(300),
        ..ServerConfig::default()
    })
    .await;
    let head = "POST /v1/arrange HTTP/1.1\r\nhost: x\r\ncontent-length: 100\r\n\r\n";
    assert_eq!(raw(server.addr, head, b"{\"sce").await, Some(408));
    // Still serving (a cheap route: a scene of new names may take longer than this
    // server's 300 ms in a debug build).
    let (status, _) = request(server.addr, "GET", "/v1/health", "").await;
    assert_eq!(status, 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn slow_headers_are_cut() {
    let server = start(ServerConfig {
        header_timeout: Duration::from_millis(300),
        ..ServerConfig::default()
    })
    .await;
    let mut stream = TcpStream::connect(server.addr).await.unwrap();
    stream.write_all(b"POST /v1/arr").await.unwrap();
    let mut buf = [0u8; 512];
    let read = tokio::time::timeout(Duration::from_secs(3), stream.read(&mut buf)).await;
    // Closed by the server (no more bytes), not left hanging.
    let n = read.expect("the server closes the connection").unwrap_or(0);
    let text = String::from_utf8_lossy(&buf[..n]);
    assert!(n == 0 || text.contains("408"), "{text}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn beyond_the_concurrency_limit_is_503() {
    let server = start(ServerConfig {
        concurrency: 1,
        request_timeout: Duration::from_millis(1500),
        ..ServerConfig::default()
    })
    .await;
    // Holds the only slot: its body never completes until the timeout.
    let mut holder = TcpStream::connect(server.addr).await.unwrap();
    holder
        .write_all(b"POST /v1/arrange HTTP/1.1\r\nhost: x\r\ncontent-length: 100\r\n\r\n{")
        .await
        .unwrap();
    tokio::time::sleep(Duration::from_millis(200)).await;
    let (status, text) = request(server.addr, "POST", "/v1/arrange", KITCHEN).await;
    assert_eq!(status, 503, "{text}");
    assert!(error_of(&text).contains("too many"));
    let mut buf = vec![0u8; 1024];
    let n = holder.read(&mut buf).await.unwrap();
    assert!(String::from_utf8_lossy(&buf[..n]).contains("408"));
    // The slot is free again.
    let (status, _) = request(server.addr, "GET", "/v1/health", "").await;
    assert_eq!(status, 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_stops_accepting_and_returns() {
    let mut server = start(ServerConfig::default()).await;
    let (status, _) = request(server.addr, "GET", "/v1/health", "").await;
    assert_eq!(status, 200);
    server.stop.take().unwrap().send(()).unwrap();
    let done = tokio::time::timeout(Duration::from_secs(5), server.done).await;
    done.expect("serve returns after shutdown")
        .unwrap()
        .unwrap();
    assert!(TcpStream::connect(server.addr).await.is_err());
}

/// A server whose homes are kept in a fresh store under `dir`, with `tokens` (a token
/// file's text) if given.
async fn home_server(dir: &tempfile::TempDir, tokens: Option<&str>) -> common::Running {
    let tokens = tokens.map(|text| {
        let path = dir.path().join("tokens");
        std::fs::write(&path, text).unwrap();
        Tokens::read(&path).unwrap()
    });
    start(ServerConfig {
        homes: HomesConfig {
            store: Some(dir.path().join("homes.sqlite").into()),
            tokens,
            ..HomesConfig::default()
        },
        ..ServerConfig::default()
    })
    .await
}

const FRIDGE: &str = r#"{"scene": {"fridge door": ["oat milk", "orange juice"], "pantry": ["rice", "spaghetti"], "table": ["almond milk"]}}"#;
const FRIDGE_EMPTIED: &str = r#"{"scene": {"fridge door": [], "pantry": ["rice", "spaghetti"], "table": ["soy milk", "penne"]}}"#;

fn json(body: &str) -> Value {
    serde_json::from_str(body).unwrap_or_else(|e| panic!("{e}: {body}"))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_home_remembers_an_emptied_receptacle_between_arrangements() {
    let dir = tempfile::tempdir().unwrap();
    let server = home_server(&dir, None).await;
    let (status, body) = request(server.addr, "POST", "/v1/homes/flat-3/arrange", FRIDGE).await;
    assert_eq!(status, 200, "{body}");
    let first = json(&body);
    assert_eq!(first["home"]["name"], "flat-3");
    assert_eq!(first["home"]["recalled"], 0, "{first}");
    assert_eq!(first["placements"][0]["container"], "fridge door");
    // Today the fridge door is empty: what it held is remembered.
    let (status, body) = request(
        server.addr,
        "POST",
        "/v1/homes/flat-3/arrange",
        FRIDGE_EMPTIED,
    )
    .await;
    assert_eq!(status, 200, "{body}");
    let second = json(&body);
    assert!(second["home"]["recalled"].as_u64().unwrap() > 0, "{second}");
    let soy = second["placements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["object"] == "soy milk")
        .unwrap();
    assert_eq!(soy["container"], "fridge door", "{second}");
    let remembered = soy["remembered"].as_str().unwrap();
    assert!(
        remembered.starts_with("remembered: the fridge door held the "),
        "{remembered}"
    );
    // The plain route remembers nothing: the same scene finds the fridge door empty.
    let (status, body) = request(server.addr, "POST", "/v1/arrange", FRIDGE_EMPTIED).await;
    assert_eq!(status, 200, "{body}");
    let plain = json(&body);
    assert!(plain.get("home").is_none_or(Value::is_null), "{plain}");
    // What the home remembers.
    let (status, body) = request(server.addr, "GET", "/v1/homes/flat-3", "").await;
    assert_eq!(status, 200, "{body}");
    let view = json(&body);
    assert_eq!(view["name"], "flat-3");
    let door = view["receptacles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["name"] == "fridge door")
        .unwrap();
    let objects: Vec<&str> = door["objects"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["object"].as_str().unwrap())
        .collect();
    for o in ["oat milk", "orange juice", "almond milk", "soy milk"] {
        assert!(objects.contains(&o), "{o}: {door}");
    }
    // A home never written is 404, as JSON.
    let (status, body) = request(server.addr, "GET", "/v1/homes/elsewhere", "").await;
    assert_eq!(status, 404);
    assert!(error_of(&body).contains("elsewhere"), "{body}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn corrections_show_in_the_home_and_what_is_forgotten_is_404_after() {
    let dir = tempfile::tempdir().unwrap();
    let server = home_server(&dir, None).await;
    let (status, body) = request(server.addr, "POST", "/v1/homes/flat-3/arrange", FRIDGE).await;
    assert_eq!(status, 200, "{body}");
    let (status, body) = request(
        server.addr,
        "POST",
        "/v1/homes/flat-3/corrections",
        r#"{"corrections": {"almond milk": "pantry", "oat milk": "Fridge  Door"}}"#,
    )
    .await;
    assert_eq!(status, 200, "{body}");
    let updated = json(&body);
    assert_eq!(updated["home"], "flat-3");
    assert_eq!(updated["changed"], 2, "{updated}");
    let (_, body) = request(server.addr, "GET", "/v1/homes/flat-3", "").await;
    let view = json(&body);
    let source_of = |view: &Value, receptacle: &str, object: &str| -> Option<String> {
        view["receptacles"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["name"] == receptacle)?["objects"]
            .as_array()
            .unwrap()
            .iter()
            .find(|o| o["object"] == object)
            .map(|o| o["source"].as_str().unwrap().to_string())
    };
    assert_eq!(
        source_of(&view, "pantry", "almond milk").as_deref(),
        Some("corrected"),
        "{view}"
    );
    assert_eq!(
        source_of(&view, "fridge door", "almond milk"),
        None,
        "{view}"
    );
    // What corrections cannot be.
    for (body, want, says) in [
        (r#"{"corrections": {}}"#, 422, "no corrections"),
        (
            r#"{"corrections": {"x": "y"}, "more": 1}"#,
            422,
            "unknown field",
        ),
        (r#"{"corrections": {"x": ""}}"#, 422, "empty"),
        (r#"{"corrections": {"x": "y"}"#, 400, "malformed JSON"),
        (r#"["x"]"#, 422, ""),
    ] {
        let (status, text) =
            request(server.addr, "POST", "/v1/homes/flat-3/corrections", body).await;
        assert_eq!(status, want, "{body}: {text}");
        assert!(error_of(&text).contains(says), "{body}: {text}");
    }
    // Forget an object (percent-decoded), then it is gone.
    let path = "/v1/homes/flat-3/objects/orange%20juice";
    let (status, body) = request(server.addr, "DELETE", path, "").await;
    assert_eq!(status, 200, "{body}");
    let forgotten = json(&body);
    assert_eq!(
        (
            &forgotten["forgot"],
            &forgotten["name"],
            &forgotten["removed"]
        ),
        (
            &Value::from("object"),
            &Value::from("orange juice"),
            &Value::from(1)
        )
    );
    let (status, body) = request(server.addr, "DELETE", path, "").await;
    assert_eq!(status, 404, "{body}");
    assert!(error_of(&body).contains("orange juice"), "{body}");
    // A receptacle, matched whatever its case.
    let path = "/v1/homes/flat-3/receptacles/Fridge%20Door";
    let (status, body) = request(server.addr, "DELETE", path, "").await;
    assert_eq!(status, 200, "{body}");
    assert_eq!(json(&body)["forgot"], "receptacle");
    let (status, _) = request(server.addr, "DELETE", path, "").await;
    assert_eq!(status, 404);
    let (_, body) = request(server.addr, "GET", "/v1/homes/flat-3", "").await;
    let view = json(&body);
    assert!(
        view["receptacles"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["name"] != "fridge door"),
        "{view}"
    );
    // A name the store does not take is 422, not 404.
    let long = format!("/v1/homes/flat-3/objects/{}", "x".repeat(300));
    let (status, body) = request(server.addr, "DELETE", &long, "").await;
    assert_eq!(status, 422, "{body}");
    // The whole home.
    let (status, body) = request(server.addr, "DELETE", "/v1/homes/flat-3", "").await;
    assert_eq!(status, 200, "{body}");
    let forgotten = json(&body);
    assert_eq!(forgotten["forgot"], "home");
    assert!(forgotten["name"].is_null());
    for (method, path) in [
        ("GET", "/v1/homes/flat-3"),
        ("DELETE", "/v1/homes/flat-3"),
        ("DELETE", "/v1/homes/flat-3/objects/rice"),
        ("DELETE", "/v1/homes/flat-3/receptacles/pantry"),
    ] {
        let (status, body) = request(server.addr, method, path, "").await;
        assert_eq!(status, 404, "{method} {path}: {body}");
        assert!(error_of(&body).contains("flat-3"), "{body}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn home_names_are_checked_before_the_body_and_bodies_keep_their_limits() {
    let dir = tempfile::tempdir().unwrap();
    let server = start(ServerConfig {
        max_body_bytes: 1000,
        homes: HomesConfig {
            store: Some(dir.path().join("homes.sqlite").into()),
            ..HomesConfig::default()
        },
        ..ServerConfig::default()
    })
    .await;
    for name in ["-flat", "flat%203", "fl%C3%A4t", &"h".repeat(65), "a%2Fb"] {
        let path = format!("/v1/homes/{name}");
        let (status, body) = request(server.addr, "GET", &path, "").await;
        assert_eq!(status, 422, "{path}: {body}");
        assert!(error_of(&body).contains("home name"), "{body}");
        // before the body is read: a body over the limit is not what is refused
        let path = format!("/v1/homes/{name}/arrange");
        let (status, body) = request(server.addr, "POST", &path, "x".repeat(5000)).await;
        assert_eq!(status, 422, "{path}: {body}");
    }
    // Not UTF-8 once decoded.
    let (status, body) = request(server.addr, "GET", "/v1/homes/%FF", "").await;
    assert_eq!(status, 422, "{body}");
    let big = format!(
        "{{\"scene\": {{\"a\": [\"{}\"], \"table\": [\"y\"]}}}}",
        "x".repeat(2000)
    );
    for path in ["/v1/homes/flat-3/arrange", "/v1/homes/flat-3/corrections"] {
        let (status, body) = request(server.addr, "POST", path, &big).await;
        assert_eq!(status, 413, "{path}: {body}");
    }
    // Scene limits are the plain route's.
    let (status, body) = request(
        server.addr,
        "POST",
        "/v1/homes/flat-3/arrange",
        r#"{"scene": {"1": ["x"], "table": ["y"]}}"#,
    )
    .await;
    assert_eq!(status, 422, "{body}");
    let (status, body) = request(server.addr, "POST", "/v1/homes/flat-3/arrange", KITCHEN).await;
    assert_eq!(status, 200, "{body}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn tokens_let_each_home_see_only_itself_and_an_admin_every_home() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b, admin) = (
        "a-token-of-flat-a-0123456789",
        "b-token-of-flat-b-0123456789",
        "an-admin-token-0123456789abcdef",
    );
    let file = format!(
        "# who may see which home\n\nflat-a {a}\nflat-b   {b}   # the upstairs flat\n* {admin}\n"
    );
    let server = home_server(&dir, Some(&file)).await;
    let bearer = |t: &str| format!("Bearer {t}");
    let send =
        |method: &'static str, path: &'static str, auth: Option<String>, body: &'static str| {
            let addr = server.addr;
            async move {
                let headers: Vec<(&str, &str)> = auth
                    .as_deref()
                    .map(|v| vec![("authorization", v)])
                    .unwrap_or_default();
                request_with(addr, method, path, &headers, body).await
            }
        };
    // Each home's own token writes and reads it.
    for (home, token) in [("flat-a", a), ("flat-b", b)] {
        let path: &'static str = Box::leak(format!("/v1/homes/{home}/arrange").into_boxed_str());
        let (status, _, body) = send("POST", path, Some(bearer(token)), FRIDGE).await;
        assert_eq!(status, 200, "{home}: {body}");
    }
    let routes: [(&str, &str, &str); 6] = [
        ("GET", "/v1/homes/flat-b", ""),
        ("POST", "/v1/homes/flat-b/arrange", FRIDGE),
        (
            "POST",
            "/v1/homes/flat-b/corrections",
            r#"{"corrections": {"x": "y"}}"#,
        ),
        ("DELETE", "/v1/homes/flat-b/objects/rice", ""),
        ("DELETE", "/v1/homes/flat-b/receptacles/pantry", ""),
        ("DELETE", "/v1/homes/flat-b", ""),
    ];
    for (method, path, body) in routes {
        // another home's token: 403
        let (status, _, text) = send(method, path, Some(bearer(a)), body).await;
        assert_eq!(status, 403, "{method} {path}: {text}");
        assert!(error_of(&text).contains("flat-b"), "{text}");
        // none, malformed or unknown: 401 with the challenge
        for auth in [
            None,
            Some(a.to_string()),
            Some("Basic Zm9vOmJhcg==".to_string()),
            Some("Bearer".to_string()),
            Some("Bearer two words".to_string()),
            Some(bearer("not-a-token-of-this-server")),
            Some(bearer(&a.to_uppercase())),
        ] {
            let (status, headers, text) = send(method, path, auth.clone(), body).await;
            assert_eq!(status, 401, "{method} {path} {auth:?}: {text}");
            let challenge = headers["www-authenticate"].to_str().unwrap();
            assert!(challenge.starts_with("Bearer"), "{challenge}");
            error_of(&text);
        }
    }
    // The scheme's case does not matter.
    let (status, _, body) = send("GET", "/v1/homes/flat-a", Some(format!("bearer {a}")), "").await;
    assert_eq!(status, 200, "{body}");
    // 403 before the name is checked and before the body is read.
    let (status, _, _) = send("GET", "/v1/homes/-bad", Some(bearer(a)), "").await;
    assert_eq!(status, 403);
    let (status, _, _) = send("GET", "/v1/homes/-bad", None, "").await;
    assert_eq!(status, 401);
    let (status, _, _) = send("POST", "/v1/homes/flat-b/arrange", Some(bearer(a)), "{").await;
    assert_eq!(status, 403);
    // The admin token sees both homes; a bad name is 422 for it.
    for path in ["/v1/homes/flat-a", "/v1/homes/flat-b"] {
        let (status, _, body) = send("GET", path, Some(bearer(admin)), "").await;
        assert_eq!(status, 200, "{path}: {body}");
    }
    let (status, _, body) = send("GET", "/v1/homes/-bad", Some(bearer(admin)), "").await;
    assert_eq!(status, 422, "{body}");
    let (status, _, body) = send("DELETE", "/v1/homes/flat-b", Some(bearer(admin)), "").await;
    assert_eq!(status, 200, "{body}");
    let (status, _, _) = send("GET", "/v1/homes/flat-b", Some(bearer(b)), "").await;
    assert_eq!(status, 404);
    // Routes beside the homes stay open.
    let (status, _) = request(server.addr, "POST", "/v1/arrange", KITCHEN).await;
    assert_eq!(status, 200);
    // After all that, flat-a still answers, and remembers.
    let (status, _, body) = send(
        "POST",
        "/v1/homes/flat-a/arrange",
        Some(bearer(a)),
        FRIDGE_EMPTIED,
    )
    .await;
    assert_eq!(status, 200, "{body}");
    assert!(
        json(&body)["home"]["recalled"].as_u64().unwrap() > 0,
        "{body}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn home_routes_are_off_beyond_loopback_without_a_token_file() {
    let dir = tempfile::tempdir().unwrap();
    let server = common::start_on(
        ServerConfig {
            homes: HomesConfig {
                store: Some(dir.path().join("homes.sqlite").into()),
                ..HomesConfig::default()
            },
            ..ServerConfig::default()
        },
        "0.0.0.0:0",
    )
    .await;
    for (method, path, body) in [
        ("GET", "/v1/homes/flat-a", ""),
        ("POST", "/v1/homes/flat-a/arrange", FRIDGE),
        ("DELETE", "/v1/homes/flat-a", ""),
    ] {
        let (status, text) = request(server.addr, method, path, body).await;
        assert_eq!(status, 403, "{path}: {text}");
        assert!(error_of(&text).contains("--token-file"), "{text}");
    }
    assert!(
        !dir.path().join("homes.sqlite").exists(),
        "the store is never opened"
    );
    let (status, _) = request(server.addr, "POST", "/v1/arrange", KITCHEN).await;
    assert_eq!(status, 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_store_that_cannot_open_is_500_and_the_server_keeps_serving() {
    let dir = tempfile::tempdir().unwrap();
    // A folder where the store's file should be.
    let server = start(ServerConfig {
        homes: HomesConfig {
            store: Some(dir.path().to_path_buf().into()),
            ..HomesConfig::default()
        },
        ..ServerConfig::default()
    })
    .await;
    let (status, body) = request(server.addr, "POST", "/v1/homes/flat-a/arrange", FRIDGE).await;
    assert_eq!(status, 500, "{body}");
    assert!(error_of(&body).contains("home store"), "{body}");
    let (status, _) = request(server.addr, "GET", "/v1/homes/flat-a", "").await;
    assert_eq!(status, 500);
    let (status, _) = request(server.addr, "POST", "/v1/arrange", KITCHEN).await;
    assert_eq!(status, 200);
}

#[test]
fn token_files_are_read_line_by_line() {
    let tokens =
        Tokens::parse("# comment\n\n  \nflat-a 0123456789abcdef\n* 0123456789abcdef0123 # admin\n")
            .unwrap();
    assert_eq!(tokens.len(), 2);
    use consor_server::homes::Grant;
    assert_eq!(
        tokens.grant(b"0123456789abcdef", Some("flat-a")),
        Grant::Granted
    );
    assert_eq!(
        tokens.grant(b"0123456789abcdef", Some("flat-b")),
        Grant::OtherHomes
    );
    assert_eq!(
        tokens.grant(b"0123456789abcdef0123", Some("any")),
        Grant::Granted
    );
    assert_eq!(
        tokens.grant(b"0123456789abcdeX", Some("flat-a")),
        Grant::Unknown
    );
    // The token never shows in what is printed of the configuration.
    assert!(!format!("{tokens:?}").contains("0123456789abcdef"));
    for (text, says) in [
        (
            "flat-a 0123456789abcdef\nflat-b\n",
            "line 2: expected `HOME TOKEN`",
        ),
        (
            "flat-a 0123456789abcdef extra\n",
            "line 1: expected `HOME TOKEN`",
        ),
        (
            "\n\nflat-a short\n",
            "line 3: the token is 5 characters long; at least 16",
        ),
        (
            "-flat 0123456789abcdef\n",
            "line 1: home name \"-flat\" starts with",
        ),
        (
            "flat-a 0123456789abcdef#x\n",
            "line 1: a token may hold only",
        ),
        (
            "flat-a 0123456789=abcdef\n",
            "line 1: a token may hold only",
        ),
        ("# nothing\n", "no `HOME TOKEN` line"),
        ("", "no `HOME TOKEN` line"),
    ] {
        let e = Tokens::parse(text).unwrap_err();
        assert!(e.contains(says), "{text:?}: {e}");
        assert!(!e.contains("0123456789"), "the token is shown: {e}");
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tokens");
    std::fs::write(
        &path,
        b"flat-a 0123456789abcdef\nflat-b \xFF0123456789abcdef\n",
    )
    .unwrap();
    let e = Tokens::read(&path).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("UTF-8"), "{e}");
    let e = Tokens::read(&dir.path().join("none"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("none"), "{e}");
}

/// The served router and the served OpenAPI document are one: every method of every
/// documented path is answered by a route (not the router's own "no route" 404 or its
/// 405), and every other method of those paths is not.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_router_serves_exactly_the_documented_operations() {
    // With a token file, a home route answers 401 to a request without a token before
    // its store is opened: the route is there, and nothing is written.
    let tokens = Tokens::parse("kitchen 0123456789abcdef0123456789").unwrap();
    let server = start(ServerConfig {
        homes: HomesConfig {
            tokens: Some(tokens),
            ..HomesConfig::default()
        },
        ..ServerConfig::default()
    })
    .await;
    let (status, text) = request(server.addr, "GET", "/v1/openapi.json", "").await;
    assert_eq!(status, 200);
    let doc: Value = serde_json::from_str(&text).unwrap();
    let paths = doc["paths"].as_object().unwrap();
    assert!(paths.len() >= 10, "{paths:?}");
    for (path, operations) in paths {
        let concrete = path
            .replace("{home}", "kitchen")
            .replace("{receptacle}", "pantry")
            .replace("{object}", "rice");
        for method in ["get", "post", "put", "patch", "delete"] {
            let body = if method == "get" { "" } else { "{}" };
            let (status, text) =
                request(server.addr, &method.to_uppercase(), &concrete, body).await;
            let routed = status != 405 && !(status == 404 && text.contains("no route"));
            let documented = operations.get(method).is_some();
            assert_eq!(
                routed, documented,
                "{method} {path}: {status} {text} (documented: {documented})"
            );
        }
    }
}
