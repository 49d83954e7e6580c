//! The LLM few-shot baseline (docs/spec.md §7) on any OpenAI-compatible chat-completions
//! endpoint (OpenAI, llama.cpp's server, vLLM, Ollama …).
//!
//! The prompt holds one solved training example per schema, then the test scene, as
//! text: object names split from CamelCase with instance suffixes (`Soap Bottle-0`).
//! Every request and reply is appended to a JSON Lines log, so a run can be resumed
//! (answered examples are not asked again) and re-scored without the endpoint
//! ([`replay`]). The reply parser is as tolerant as the published one: lines that do
//! not parse leave their objects where they were, unknown names are ignored, and the
//! result is always a valid scene.

use crate::BaselineError;
use consor_dataset::Example;
use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::{Partition, Scene, Schema, TABLE};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::{BufRead, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The order of the solved examples in the prompt (the published one).
pub const SHOT_ORDER: [Schema; 4] = [
    Schema::Class,
    Schema::Utility,
    Schema::Affordance,
    Schema::Ooe,
];

/// A category's name as the prompt writes it: CamelCase split into words.
pub fn prompt_name(name: &str) -> String {
    let mut out = String::with_capacity(name.len() + 4);
    let mut prev: Option<char> = None;
    for c in name.chars() {
        if let Some(p) = prev {
            if c.is_uppercase() && (p.is_lowercase() || p.is_ascii_digit()) {
                out.push(' ');
            }
        }
        out.push(c);
        prev = Some(c);
    }
    out
}

/// Instance labels of a scene's objects (`Bowl-0`, `Bowl-1`), by container (`0` = table).
fn labelled(knowledge: &Knowledge, scene: &Scene) -> Vec<(usize, ObjectId, String)> {
    scene
        .placements()
        .into_iter()
        .map(|p| {
            let label = format!(
                "{}-{}",
                prompt_name(knowledge.name(p.object.category)),
                p.object.instance
            );
            (p.container, p.object.category, label)
        })
        .collect()
}

/// The question text for one scene.
fn question(knowledge: &Knowledge, initial: &Scene) -> String {
    let labels = labelled(knowledge, initial);
    let k = initial.num_containers();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "There are {k} container{} on the table. They contain the following objects:",
        if k == 1 { "" } else { "s" }
    );
    for c in 1..=k {
        let names: Vec<&str> = labels
            .iter()
            .filter(|l| l.0 == c)
            .map(|l| l.2.as_str())
            .collect();
        if names.is_empty() {
            let _ = writeln!(s, "Container {c} is empty.");
        } else {
            let _ = writeln!(s, "Container {c}: {}", names.join(", "));
        }
    }
    let table: Vec<&str> = labels
        .iter()
        .filter(|l| l.0 == TABLE)
        .map(|l| l.2.as_str())
        .collect();
    let _ = writeln!(
        s,
        "The following objects are on the table: {}.",
        table.join(", ")
    );
    let _ = writeln!(
        s,
        "How would you place the objects on the table into the containers?"
    );
    s
}

/// The solved answer of an example, as the prompt writes it: every container with its
/// final contents.
pub fn answer(knowledge: &Knowledge, example: &Example) -> String {
    let labels = labelled(knowledge, &example.initial);
    let targets = Partition::new(example.goal.containers().to_vec()).targets(&example.initial);
    let mut table_i = 0;
    let mut by_container: Vec<Vec<&str>> = vec![Vec::new(); example.initial.num_containers()];
    for (c, _, label) in &labels {
        let dest = if *c == TABLE {
            table_i += 1;
            targets[table_i - 1]
        } else {
            *c
        };
        by_container[dest - 1].push(label);
    }
    let mut s = String::new();
    for (i, names) in by_container.iter().enumerate() {
        if names.is_empty() {
            let _ = writeln!(s, "Container {} is empty.", i + 1);
        } else {
            let _ = writeln!(s, "Container {}: {}", i + 1, names.join(", "));
        }
    }
    s
}

/// Picks one solved training example per schema, in [`SHOT_ORDER`]: the first of the
/// file with objects both in containers and on the table and at most 12 objects.
pub fn choose_shots(train: &[Example]) -> Result<Vec<Example>, BaselineError> {
    SHOT_ORDER
        .iter()
        .map(|&s| {
            train
                .iter()
                .find(|e| {
                    e.schema == s
                        && !e.initial.table().is_empty()
                        && e.initial.table().len() < e.initial.objects().len()
                        && e.initial.objects().len() <= 12
                })
                .cloned()
                .ok_or_else(|| {
                    BaselineError::Data(format!(
                        "the training set has no small {} example for the prompt",
                        s.name()
                    ))
                })
        })
        .collect()
}

/// The whole prompt: the solved examples, then the test scene's question.
pub fn prompt(knowledge: &Knowledge, shots: &[Example], test: &Scene) -> String {
    let mut s = String::from(
        "Put the objects on the table into the containers so that they follow the same \
         organization as the objects already in the containers. Answer with one line per \
         container in the format \"Container i: Object-0, Object-1\".\n\n",
    );
    for (i, e) in shots.iter().enumerate() {
        let _ = writeln!(s, "Example {}:", i + 1);
        s.push_str(&question(knowledge, &e.initial));
        s.push_str("Answer:\n");
        s.push_str(&answer(knowledge, e));
        s.push('\n');
    }
    s.push_str("Now this scene:\n");
    s.push_str(&question(knowledge, test));
    s.push_str("Answer:\n");
    s
}

/// Reads a reply of lines `Container i: A-0, B-1` into a scene with the objects of
/// `initial`. Objects a reply does not place stay where they were; unknown names,
/// names not in the scene, repeated containers and container numbers out of range are
/// ignored; `Table: …` lines keep their objects on the table.
pub fn parse_reply(knowledge: &Knowledge, initial: &Scene, reply: &str) -> Scene {
    let k = initial.num_containers();
    // (category, instance, initial container, taken)
    let mut pool: Vec<(ObjectId, usize, usize, bool)> = initial
        .placements()
        .into_iter()
        .map(|p| (p.object.category, p.object.instance, p.container, false))
        .collect();
    let mut placed: Vec<Option<usize>> = vec![None; pool.len()];
    let mut seen_containers = vec![false; k + 1];
    for line in reply.lines() {
        let line = line
            .trim()
            .trim_start_matches(['-', '*', '#', ' ', '•'])
            .replace("**", "");
        let Some((head, rest)) = line.split_once(':') else {
            continue;
        };
        let head = head.trim();
        let dest = if head.eq_ignore_ascii_case("table") {
            TABLE
        } else {
            let lower = head.to_ascii_lowercase();
            let Some(num) = lower.strip_prefix("container") else {
                continue;
            };
            match num.trim().parse::<usize>() {
                Ok(c) if (1..=k).contains(&c) && !seen_containers[c] => {
                    seen_containers[c] = true;
                    c
                }
                _ => continue,
            }
        };
        for item in rest.split(',') {
            let item = item.trim().trim_end_matches('.').trim();
            if item.is_empty() {
                continue;
            }
            let (name, instance) = match item.rsplit_once('-') {
                Some((n, i)) if !i.is_empty() && i.chars().all(|c| c.is_ascii_digit()) => {
                    (n.trim(), i.parse::<usize>().ok())
                }
                _ => (item, None),
            };
            let Ok(category) = knowledge.lookup(name) else {
                continue;
            };
            let slot = pool
                .iter()
                .position(|p| !p.3 && p.0 == category && Some(p.1) == instance)
                .or_else(|| {
                    // Any free instance of the category, table objects first.
                    pool.iter()
                        .position(|p| !p.3 && p.0 == category && p.2 == TABLE)
                        .or_else(|| pool.iter().position(|p| !p.3 && p.0 == category))
                });
            if let Some(i) = slot {
                pool[i].3 = true;
                placed[i] = Some(dest);
            }
        }
    }
    let mut containers = vec![Vec::new(); k];
    let mut table = Vec::new();
    for (p, dest) in pool.iter().zip(&placed) {
        match dest.unwrap_or(p.2) {
            TABLE => table.push(p.0),
            c => containers[c - 1].push(p.0),
        }
    }
    Scene::with_objects(initial.objects().to_vec(), containers, table)
        .unwrap_or_else(|_| initial.clone())
}

/// How to reach the endpoint.
#[derive(Debug, Clone)]
pub struct LlmConfig {
    /// Base URL (`http://127.0.0.1:8080/v1`) or the full `…/chat/completions` URL.
    pub endpoint: String,
    /// Model name sent with each request.
    pub model: String,
    /// Bearer token, if the endpoint needs one (never logged).
    pub api_key: Option<String>,
    /// Limit on one whole request.
    pub timeout: Duration,
    /// Retries after a timeout, a connection error, 429 or 5xx.
    pub max_retries: u32,
    /// First backoff; doubled after every retry (capped at 30 s).
    pub backoff: Duration,
    /// Requests in flight at once.
    pub concurrency: usize,
    /// `max_tokens` of each request.
    pub max_tokens: u32,
}

impl LlmConfig {
    /// Defaults for an endpoint and model.
    pub fn new(endpoint: &str, model: &str) -> Self {
        LlmConfig {
            endpoint: endpoint.to_string(),
            model: model.to_string(),
            api_key: None,
            timeout: Duration::from_secs(60),
            max_retries: 4,
            backoff: Duration::from_millis(500),
            concurrency: 4,
            max_tokens: 400,
        }
    }

    fn url(&self) -> String {
        let base = self.endpoint.trim_end_matches('/');
        if base.ends_with("/chat/completions") {
            base.to_string()
        } else {
            format!("{base}/chat/completions")
        }
    }
}

/// One line of the log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogEntry {
    /// The example's key.
    pub key: String,
    /// The model asked.
    pub model: String,
    /// The prompt sent.
    pub prompt: String,
    /// HTTP status of the last attempt, if any answer came.
    pub status: Option<u16>,
    /// The reply text (`choices[0].message.content`), when there was one.
    pub reply: Option<String>,
    /// What went wrong, when there was no reply.
    pub error: Option<String>,
    /// Attempts made.
    pub attempts: u32,
    /// Time from the first attempt to the end.
    pub elapsed_ms: u64,
}

/// Reads a log; the last entry with a reply wins for each key.
pub fn read_log(path: &Path) -> Result<HashMap<String, LogEntry>, BaselineError> {
    let file = std::fs::File::open(path).map_err(|e| BaselineError::io(path, e))?;
    let mut out: HashMap<String, LogEntry> = HashMap::new();
    for (i, line) in std::io::BufReader::new(file).lines().enumerate() {
        let line = line.map_err(|e| BaselineError::io(path, e))?;
        if line.trim().is_empty() {
            continue;
        }
        let entry: LogEntry = serde_json::from_str(&line).map_err(|e| BaselineError::Json {
            path: path.to_path_buf(),
            line: i + 1,
            column: e.column().max(1),
            message: e.to_string(),
        })?;
        let keep = entry.reply.is_some() || out.get(&entry.key).is_none_or(|e| e.reply.is_none());
        if keep {
            out.insert(entry.key.clone(), entry);
        }
    }
    Ok(out)
}

/// What a run or a replay did.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct RunSummary {
    /// Examples asked now.
    pub requested: usize,
    /// Examples answered from the log.
    pub from_log: usize,
    /// Examples without any reply (their table objects stay on the table).
    pub unanswered: usize,
    /// Retries made.
    pub retries: usize,
}

/// Predictions from a log alone, without calling any endpoint.
pub fn replay(
    knowledge: &Knowledge,
    log: &Path,
    examples: &[Example],
) -> Result<(Vec<Scene>, RunSummary), BaselineError> {
    let entries = read_log(log)?;
    let mut summary = RunSummary::default();
    let predictions = examples
        .iter()
        .map(
            |e| match entries.get(&e.key).and_then(|x| x.reply.as_deref()) {
                Some(reply) => {
                    summary.from_log += 1;
                    parse_reply(knowledge, &e.initial, reply)
                }
                None => {
                    summary.unanswered += 1;
                    e.initial.clone()
                }
            },
        )
        .collect();
    Ok((predictions, summary))
}

enum Attempt {
    Reply(u16, String),
    Retry(Option<u16>, String, Option<Duration>),
    Fail(Option<u16>, String),
    Fatal(String),
}

fn attempt(agent: &ureq::Agent, config: &LlmConfig, body: &str) -> Attempt {
    let mut request = agent
        .post(config.url())
        .header("Content-Type", "application/json");
    if let Some(key) = &config.api_key {
        request = request.header("Authorization", format!("Bearer {key}"));
    }
    match request.send(body) {
        Err(e) => Attempt::Retry(None, e.to_string(), None),
        Ok(mut response) => {
            let status = response.status().as_u16();
            let retry_after = response
                .headers()
                .get("retry-after")
                .and_then(|v| v.to_str().ok())
                .and_then(|v| v.trim().parse::<u64>().ok())
                .map(|s| Duration::from_secs(s.min(30)));
            let text = match response.body_mut().read_to_string() {
                Ok(t) => t,
                Err(e) => return Attempt::Retry(Some(status), e.to_string(), None),
            };
            match status {
                200..=299 => match serde_json::from_str::<serde_json::Value>(&text) {
                    Ok(v) => match v["choices"][0]["message"]["content"].as_str() {
                        Some(content) => Attempt::Reply(status, content.to_string()),
                        None => Attempt::Fail(
                            Some(status),
                            format!("no choices[0].message.content in {}", truncate(&text)),
                        ),
                    },
                    Err(e) => Attempt::Fail(Some(status), format!("reply is not JSON: {e}")),
                },
                401 | 403 | 404 => Attempt::Fatal(format!(
                    "{} answered {status}: {}",
                    config.url(),
                    truncate(&text)
                )),
                408 | 429 | 500..=599 => Attempt::Retry(Some(status), truncate(&text), retry_after),
                _ => Attempt::Fail(Some(status), truncate(&text)),
            }
        }
    }
}

fn truncate(s: &str) -> String {
    let s = s.trim();
    match s.char_indices().nth(300) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

/// Each example's reply found in the log (`None` where it has none), and how many
/// were found.
fn answered_in_log(
    examples: &[Example],
    done: &HashMap<String, LogEntry>,
) -> (Vec<Option<String>>, usize) {
    let replies: Vec<Option<String>> = examples
        .iter()
        .map(|e| done.get(&e.key).and_then(|x| x.reply.clone()))
        .collect();
    let found = replies.iter().filter(|r| r.is_some()).count();
    (replies, found)
}

/// Sends one request until it is answered, fails for good, or has been retried
/// `config.max_retries` times (waiting as the endpoint asks, else backing off
/// exponentially up to 30 s), recording each outcome in `entry`. `Err` is a failure
/// that must stop the whole run (wrong key, URL or model).
fn ask(
    agent: &ureq::Agent,
    config: &LlmConfig,
    body: &str,
    entry: &mut LogEntry,
    retries: &AtomicUsize,
) -> Result<(), String> {
    let mut wait = config.backoff;
    loop {
        entry.attempts += 1;
        match attempt(agent, config, body) {
            Attempt::Reply(status, reply) => {
                entry.status = Some(status);
                entry.reply = Some(reply);
                entry.error = None;
                return Ok(());
            }
            Attempt::Fail(status, error) => {
                entry.status = status;
                entry.error = Some(error);
                return Ok(());
            }
            Attempt::Fatal(error) => return Err(error),
            Attempt::Retry(status, error, after) => {
                entry.status = status;
                entry.error = Some(error);
                if entry.attempts > config.max_retries {
                    return Ok(());
                }
                retries.fetch_add(1, Ordering::SeqCst);
                std::thread::sleep(after.unwrap_or(wait));
                wait = (wait * 2).min(Duration::from_secs(30));
            }
        }
    }
}

/// Asks the endpoint about every example not yet answered in `log` (appending each
/// request and reply to it as it comes) and returns one prediction per example.
///
/// `progress` is called with the number of examples finished so far. A 401, 403 or 404
/// stops the run with an error (wrong key, URL or model); every other failure leaves
/// that example unanswered after the retries and the run goes on.
pub fn run(
    knowledge: &Knowledge,
    config: &LlmConfig,
    shots: &[Example],
    examples: &[Example],
    log: &Path,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<(Vec<Scene>, RunSummary), BaselineError> {
    if config.url().starts_with("https://") && !cfg!(feature = "tls") {
        return Err(BaselineError::Endpoint(format!(
            "{} is an https endpoint, and this consor was built without TLS; rebuild with \
             `cargo build --release -p consor-cli --features tls`, or use a local server's \
             http:// URL",
            config.url()
        )));
    }
    let done = if log.exists() {
        read_log(log)?
    } else {
        HashMap::new()
    };
    let file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(log)
        .map_err(|e| BaselineError::io(log, e))?;
    let file = Mutex::new(file);
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .timeout_global(Some(config.timeout))
        .http_status_as_error(false)
        .build()
        .into();
    let (from_log_replies, from_log) = answered_in_log(examples, &done);
    let replies: Mutex<Vec<Option<String>>> = Mutex::new(from_log_replies);
    let next = AtomicUsize::new(0);
    let finished = AtomicUsize::new(0);
    let retries = AtomicUsize::new(0);
    let requested = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let fatal: Mutex<Option<BaselineError>> = Mutex::new(None);
    let todo: Vec<usize> = {
        let r = replies.lock().expect("no poisoned lock");
        (0..examples.len()).filter(|&i| r[i].is_none()).collect()
    };
    finished.store(from_log, Ordering::SeqCst);
    progress(from_log);
    std::thread::scope(|scope| {
        for _ in 0..config.concurrency.max(1) {
            scope.spawn(|| loop {
                if stop.load(Ordering::SeqCst) {
                    break;
                }
                let t = next.fetch_add(1, Ordering::SeqCst);
                let Some(&i) = todo.get(t) else { break };
                let e = &examples[i];
                let text = prompt(knowledge, shots, &e.initial);
                let body = serde_json::json!({
                    "model": config.model,
                    "messages": [{"role": "user", "content": text}],
                    "temperature": 0,
                    "max_tokens": config.max_tokens,
                })
                .to_string();
                requested.fetch_add(1, Ordering::SeqCst);
                let started = Instant::now();
                let mut entry = LogEntry {
                    key: e.key.clone(),
                    model: config.model.clone(),
                    prompt: text,
                    status: None,
                    reply: None,
                    error: None,
                    attempts: 0,
                    elapsed_ms: 0,
                };
                if let Err(error) = ask(&agent, config, &body, &mut entry, &retries) {
                    stop.store(true, Ordering::SeqCst);
                    *fatal.lock().expect("no poisoned lock") = Some(BaselineError::Endpoint(error));
                    return;
                }
                entry.elapsed_ms = started.elapsed().as_millis() as u64;
                if let Ok(line) = serde_json::to_string(&entry) {
                    let mut f = file.lock().expect("no poisoned lock");
                    let _ = writeln!(f, "{line}").and_then(|_| f.flush());
                }
                replies.lock().expect("no poisoned lock")[i] = entry.reply;
                progress(finished.fetch_add(1, Ordering::SeqCst) + 1);
            });
        }
    });
    if let Some(e) = fatal.into_inner().expect("no poisoned lock") {
        return Err(e);
    }
    let replies = replies.into_inner().expect("no poisoned lock");
    let mut summary = RunSummary {
        requested: requested.load(Ordering::SeqCst),
        from_log,
        unanswered: 0,
        retries: retries.load(Ordering::SeqCst),
    };
    let predictions = examples
        .iter()
        .zip(&replies)
        .map(|(e, r)| match r {
            Some(reply) => parse_reply(knowledge, &e.initial, reply),
            None => {
                summary.unanswered += 1;
                e.initial.clone()
            }
        })
        .collect();
    Ok((predictions, summary))
}

#[cfg(test)]
mod tests {
    use super::prompt_name;

    #[test]
    fn camel_case_names_are_split() {
        assert_eq!(prompt_name("SoapBottle"), "Soap Bottle");
        assert_eq!(prompt_name("Apple"), "Apple");
        assert_eq!(prompt_name("TissueBox"), "Tissue Box");
    }
}
