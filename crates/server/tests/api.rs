//! Every status code of the API, over real connections to a running server.

mod common;

use common::{error_of, request, start};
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
    assert_eq!(
        coffee["principle"],
        "things that say \u{201c}coffee\u{201d}"
    );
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
    for path in [
        "/v1/arrange",
        "/v1/knowledge",
        "/v1/schemas",
        "/v1/health",
        "/v1/draw",
    ] {
        assert!(doc["paths"].get(path).is_some(), "{path} missing");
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
