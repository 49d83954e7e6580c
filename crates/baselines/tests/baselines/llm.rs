//! The LLM baseline against a local HTTP server that answers like an
//! OpenAI-compatible endpoint: right answers, garbage, timeouts, 429s, 5xx, 401.

use consor_baselines::llm::{self, answer, choose_shots, parse_reply, prompt, LlmConfig};
use consor_dataset::{generate, DatasetConfig, Example, GeneratedDataset, SplitName};
use consor_knowledge::Knowledge;
use consor_scene::{scene_edit_distance, Scene};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

fn k() -> &'static Knowledge {
    Knowledge::builtin()
}

fn data() -> &'static GeneratedDataset {
    static D: OnceLock<GeneratedDataset> = OnceLock::new();
    D.get_or_init(|| {
        let c = DatasetConfig {
            seed: 9,
            goal_scenes_per_schema: 40,
            unseen_goal_scenes_per_schema: 0,
            ..DatasetConfig::default()
        };
        generate(k(), &c, &mut |_| {}).unwrap()
    })
}

fn shots() -> Vec<Example> {
    choose_shots(&data().splits[&SplitName::Train]).unwrap()
}

fn tests() -> Vec<Example> {
    data().splits[&SplitName::Test]
        .iter()
        .take(12)
        .cloned()
        .collect()
}

/// A reply in the chat-completions format.
fn completion(content: &str) -> String {
    serde_json::json!({"choices": [{"index": 0, "message": {"role": "assistant", "content": content}}]})
        .to_string()
}

/// What the server does with the n-th request (0-based) and its prompt.
type Behaviour = dyn Fn(usize, &str) -> (u16, String, Duration) + Send + Sync;

struct Endpoint {
    url: String,
    server: Arc<tiny_http::Server>,
    thread: Option<std::thread::JoinHandle<()>>,
    requests: Arc<AtomicUsize>,
}

impl Endpoint {
    fn start(behaviour: Box<Behaviour>) -> Endpoint {
        let server = Arc::new(tiny_http::Server::http("127.0.0.1:0").unwrap());
        let port = server.server_addr().to_ip().unwrap().port();
        let requests = Arc::new(AtomicUsize::new(0));
        let (s, r) = (server.clone(), requests.clone());
        let behaviour: Arc<Behaviour> = Arc::from(behaviour);
        let thread = std::thread::spawn(move || {
            for mut req in s.incoming_requests() {
                let n = r.fetch_add(1, Ordering::SeqCst);
                let mut body = String::new();
                let _ = req.as_reader().read_to_string(&mut body);
                let v: serde_json::Value = serde_json::from_str(&body).unwrap_or_default();
                let text = v["messages"][0]["content"]
                    .as_str()
                    .unwrap_or("")
                    .to_string();
                let b = behaviour.clone();
                // Answer on a thread of its own so that a slow answer does not block others.
                std::thread::spawn(move || {
                    let (status, reply, delay) = b(n, &text);
                    std::thread::sleep(delay);
                    let header =
                        tiny_http::Header::from_bytes(&b"Retry-After"[..], &b"0"[..]).unwrap();
                    let _ = req.respond(
                        tiny_http::Response::from_string(reply)
                            .with_status_code(status)
                            .with_header(header),
                    );
                });
            }
        });
        Endpoint {
            url: format!("http://127.0.0.1:{port}/v1"),
            server,
            thread: Some(thread),
            requests,
        }
    }

    fn config(&self) -> LlmConfig {
        let mut c = LlmConfig::new(&self.url, "test-model");
        c.timeout = Duration::from_millis(400);
        c.backoff = Duration::from_millis(5);
        c.max_retries = 3;
        c.concurrency = 3;
        c
    }
}

impl Drop for Endpoint {
    fn drop(&mut self) {
        self.server.unblock();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The right answer for each prompt of the test examples.
fn oracle_answers() -> HashMap<String, String> {
    let shots = shots();
    tests()
        .iter()
        .map(|e| (prompt(k(), &shots, &e.initial), answer(k(), e)))
        .collect()
}

fn success(predictions: &[Scene], examples: &[Example]) -> usize {
    predictions
        .iter()
        .zip(examples)
        .filter(|(p, e)| scene_edit_distance(p, &e.goal) == Some(0))
        .count()
}

fn run(
    endpoint: &Endpoint,
    log: &std::path::Path,
) -> Result<(Vec<Scene>, llm::RunSummary), consor_baselines::BaselineError> {
    llm::run(k(), &endpoint.config(), &shots(), &tests(), log, &|_| {})
}

#[test]
fn right_answers_are_scored_right_and_replay_without_the_endpoint() {
    let answers = oracle_answers();
    let ep = Endpoint::start(Box::new(move |_, p| {
        (200, completion(&answers[p]), Duration::ZERO)
    }));
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("llm.jsonl");
    let (pred, summary) = run(&ep, &log).unwrap();
    assert_eq!(summary.requested, 12);
    assert_eq!(summary.unanswered, 0);
    assert_eq!(success(&pred, &tests()), 12);
    let text = std::fs::read_to_string(&log).unwrap();
    assert_eq!(text.lines().count(), 12);
    // Replay needs no endpoint and gives the same predictions.
    drop(ep);
    let (again, s) = llm::replay(k(), &log, &tests()).unwrap();
    assert_eq!(again, pred);
    assert_eq!(s.from_log, 12);
    // Resuming asks nothing that the log already answers.
    let ep = Endpoint::start(Box::new(|_, _| (401, "no".into(), Duration::ZERO)));
    let (resumed, s) = run(&ep, &log).unwrap();
    assert_eq!(s.requested, 0);
    assert_eq!(ep.requests.load(Ordering::SeqCst), 0);
    assert_eq!(resumed, pred);
}

#[test]
fn garbage_and_malformed_replies_leave_valid_scenes() {
    let ep = Endpoint::start(Box::new(|n, _| match n % 3 {
        0 => (
            200,
            completion("I would put them somewhere nice.\nContainer: ???\nContainer 99: Bowl-0"),
            Duration::ZERO,
        ),
        1 => (200, "{not json".into(), Duration::ZERO),
        _ => (200, "{\"choices\": []}".into(), Duration::ZERO),
    }));
    let dir = tempfile::tempdir().unwrap();
    let (pred, summary) = run(&ep, &dir.path().join("l.jsonl")).unwrap();
    assert_eq!(pred.len(), 12);
    for (p, e) in pred.iter().zip(tests()) {
        // Nothing parsed: everything stays where it was.
        assert_eq!(p, &e.initial);
    }
    assert_eq!(summary.unanswered, 8, "{summary:?}");
}

#[test]
fn timeouts_and_429s_are_retried() {
    let answers = oracle_answers();
    // Each prompt's first attempt fails (429, a reply slower than the client's
    // timeout, or 503, by example); its second succeeds. Keyed by prompt, so the
    // outcome does not depend on how the client's threads interleave.
    let shots = shots();
    let index: HashMap<String, usize> = tests()
        .iter()
        .enumerate()
        .map(|(i, e)| (prompt(k(), &shots, &e.initial), i))
        .collect();
    let attempts: std::sync::Mutex<HashMap<String, usize>> = Default::default();
    let ep = Endpoint::start(Box::new(move |_, p| {
        let n = {
            let mut a = attempts.lock().unwrap();
            let n = a.entry(p.to_string()).or_default();
            *n += 1;
            *n
        };
        if n > 1 {
            return (200, completion(&answers[p]), Duration::ZERO);
        }
        match index[p] % 3 {
            0 => (429, "slow down".into(), Duration::ZERO),
            1 => (200, completion(&answers[p]), Duration::from_millis(1500)),
            _ => (503, "busy".into(), Duration::ZERO),
        }
    }));
    let dir = tempfile::tempdir().unwrap();
    let (pred, summary) = run(&ep, &dir.path().join("l.jsonl")).unwrap();
    assert_eq!(summary.unanswered, 0, "{summary:?}");
    assert_eq!(summary.retries, 12, "{summary:?}");
    assert_eq!(success(&pred, &tests()), 12);
}

#[test]
fn an_endpoint_that_keeps_failing_leaves_examples_unanswered() {
    let ep = Endpoint::start(Box::new(|_, _| (500, "down".into(), Duration::ZERO)));
    let dir = tempfile::tempdir().unwrap();
    let (pred, summary) = run(&ep, &dir.path().join("l.jsonl")).unwrap();
    assert_eq!(summary.unanswered, 12);
    assert_eq!(
        pred,
        tests()
            .iter()
            .map(|e| e.initial.clone())
            .collect::<Vec<_>>()
    );
    // 1 attempt + 3 retries each.
    assert_eq!(ep.requests.load(Ordering::SeqCst), 48);
}

#[test]
fn a_refused_key_stops_the_run_with_a_clear_error() {
    let ep = Endpoint::start(Box::new(|_, _| {
        (401, "invalid api key".into(), Duration::ZERO)
    }));
    let dir = tempfile::tempdir().unwrap();
    let mut config = ep.config();
    config.api_key = Some("sk-secret-test-key".into());
    let log = dir.path().join("l.jsonl");
    let e = llm::run(k(), &config, &shots(), &tests(), &log, &|_| {}).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("401"), "{msg}");
    assert!(!msg.contains("sk-secret"), "{msg}");
    let logged = std::fs::read_to_string(&log).unwrap_or_default();
    assert!(!logged.contains("sk-secret"));
}

#[test]
fn the_parser_is_tolerant() {
    let e = &tests()[0];
    let truth = answer(k(), e);
    // The right answer, decorated the way chat models like to.
    let decorated: String = truth
        .lines()
        .map(|l| format!("- **{}**.\n", l.replacen(':', "**:", 1)))
        .collect();
    let p = parse_reply(
        k(),
        &e.initial,
        &format!("Sure! Here you go:\n{decorated}Hope this helps."),
    );
    assert_eq!(scene_edit_distance(&p, &e.goal), Some(0), "{decorated}");
    // Unknown names and names not in the scene are ignored; the scene stays valid.
    let p = parse_reply(
        k(),
        &e.initial,
        "Container 1: Unicorn-0, Piano-3\nTable: Bowl-7",
    );
    let mut a = p.objects().to_vec();
    let mut b = e.initial.objects().to_vec();
    a.sort();
    b.sort();
    assert_eq!(a, b);
    assert_eq!(p, e.initial);
}
