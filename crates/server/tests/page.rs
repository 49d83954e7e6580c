//! The web page driven as a person would, in headless Chromium through ChromeDriver
//! (WebDriver, fantoccini). Needs Debian's `chromium` and `chromium-driver`
//! (`scripts/test` and `.ci/run` install them); the screenshots are saved under
//! `target/tmp/` as test artefacts.

mod common;

use common::{request, start};
use consor_server::homes::HomesConfig;
use consor_server::ServerConfig;
use fantoccini::{Client, ClientBuilder, Locator};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const CHROMIUM: &str = "/usr/bin/chromium";
const CHROMEDRIVER: &str = "/usr/bin/chromedriver";

/// ChromeDriver on a free port, killed when dropped.
struct Driver(Child, u16, tempfile::TempDir);

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

async fn browser() -> (Driver, Client) {
    for program in [CHROMIUM, CHROMEDRIVER] {
        assert!(
            std::path::Path::new(program).exists(),
            "{program} is missing: the page test needs Debian's chromium and chromium-driver \
             (scripts/test installs them)"
        );
    }
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let child = Command::new(CHROMEDRIVER)
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromedriver starts");
    let profile = tempfile::tempdir().unwrap();
    let driver = Driver(child, port, profile);
    let caps = json!({
        "goog:chromeOptions": {
            "binary": CHROMIUM,
            "args": [
                "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-quic", "--no-first-run", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--window-size=1100,1400",
                format!("--user-data-dir={}", driver.2.path().display()),
            ]
        }
    });
    let caps: fantoccini::wd::Capabilities = caps.as_object().unwrap().clone();
    let url = format!("http://127.0.0.1:{}", driver.1);
    let mut last = None;
    for _ in 0..150 {
        match ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
            .capabilities(caps.clone())
            .connect(&url)
            .await
        {
            Ok(client) => return (driver, client),
            Err(e) => last = Some(e),
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    panic!("cannot start a browser session: {last:?}");
}

async fn type_into(c: &Client, css: &str, text: &str) {
    let field = c.find(Locator::Css(css)).await.unwrap();
    field.clear().await.unwrap();
    field.send_keys(text).await.unwrap();
}

/// Clicks the element with this id.
async fn click(c: &Client, id: &str) {
    c.find(Locator::Id(id))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
}

async fn add_bin(c: &Client, name: &str) {
    type_into(c, "#bin-name", name).await;
    click(c, "add-bin").await;
}

/// Adds an object, choosing where it goes from the menu (`""`: the table).
async fn add_object(c: &Client, name: &str, into: &str) {
    type_into(c, "#object-name", name).await;
    c.find(Locator::Css(&format!(
        "#object-target option[value=\"{into}\"]"
    )))
    .await
    .unwrap()
    .click()
    .await
    .unwrap();
    click(c, "add-object").await;
}

/// Presses "Put away" and waits for `css` to appear.
async fn put_away(c: &Client, css: &str) {
    click(c, "put-away").await;
    c.wait()
        .at_most(Duration::from_secs(20))
        .for_element(Locator::Css(css))
        .await
        .unwrap();
}

/// What the page shows as placed: object → bin, with the hover text.
async fn shown_placements(c: &Client) -> BTreeMap<String, (String, String)> {
    let mut out = BTreeMap::new();
    for item in c.find_all(Locator::Css(".bin .item.placed")).await.unwrap() {
        let object = item.attr("data-object").await.unwrap().unwrap();
        let bin = c
            .execute(
                "return arguments[0].closest('.bin').dataset.bin;",
                vec![serde_json::to_value(&item).unwrap()],
            )
            .await
            .unwrap();
        let title = item.attr("title").await.unwrap().unwrap_or_default();
        out.insert(object, (bin.as_str().unwrap().to_string(), title));
    }
    out
}

/// Waits until the script `condition` (a JavaScript expression) is true on the page.
async fn wait_until(c: &Client, condition: &str) {
    let script = format!("return !!({condition});");
    for _ in 0..400 {
        if c.execute(&script, vec![]).await.unwrap() == Value::Bool(true) {
            return;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    panic!("the page never came to {condition}");
}

/// The text of the element with this id.
async fn text_of(c: &Client, id: &str) -> String {
    c.find(Locator::Id(id)).await.unwrap().text().await.unwrap()
}

/// What the memory panel shows: receptacle → object → source.
async fn shown_memory(c: &Client) -> BTreeMap<String, BTreeMap<String, String>> {
    let shown = c
        .execute(
            "return [...document.querySelectorAll('#memory-list .memory-receptacle')].map(r => \
             [r.dataset.receptacle, Object.fromEntries([...r.querySelectorAll('.memory-object')] \
             .map(o => [o.dataset.object, o.dataset.source]))]);",
            vec![],
        )
        .await
        .unwrap();
    let pairs: Vec<(String, BTreeMap<String, String>)> = serde_json::from_value(shown).unwrap();
    pairs.into_iter().collect()
}

/// What the store remembers of `home`, over HTTP, in [`shown_memory`]'s shape.
async fn remembered(
    addr: std::net::SocketAddr,
    home: &str,
) -> BTreeMap<String, BTreeMap<String, String>> {
    let (status, body) = request(addr, "GET", &format!("/v1/homes/{home}"), "").await;
    assert_eq!(status, 200, "{body}");
    let view: Value = serde_json::from_str(&body).unwrap();
    view["receptacles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let objects = r["objects"]
                .as_array()
                .unwrap()
                .iter()
                .map(|o| {
                    let name = o["object"].as_str().unwrap().to_string();
                    (name, o["source"].as_str().unwrap().to_string())
                })
                .collect();
            (r["name"].as_str().unwrap().to_string(), objects)
        })
        .collect()
}

fn artefact(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_person_puts_things_away_on_the_page() {
    let server = start(ServerConfig::default()).await;
    let (_driver, c) = browser().await;
    c.goto(&format!("http://{}/", server.addr)).await.unwrap();
    assert_eq!(
        c.title().await.unwrap(),
        "consor — put things away the way your home does"
    );

    add_bin(&c, "pantry").await;
    add_bin(&c, "top drawer").await;
    add_object(&c, "rice", "pantry").await;
    add_object(&c, "Folgers instant coffee", "pantry").await;
    add_object(&c, "fork", "top drawer").await;
    add_object(&c, "soup spoon", "top drawer").await;
    add_object(&c, "ground coffee", "").await;
    add_object(&c, "teaspoon", "").await;
    type_into(&c, "#ask-below", "0").await;
    put_away(&c, "#explanations li").await;

    // What the page shows is what the API answers for the same scene.
    let scene = json!({"scene": {"pantry": ["rice", "Folgers instant coffee"],
        "top drawer": ["fork", "soup spoon"], "table": ["ground coffee", "teaspoon"]}});
    let (status, text) = request(server.addr, "POST", "/v1/arrange", &scene.to_string()).await;
    assert_eq!(status, 200);
    let answer: Value = serde_json::from_str(&text).unwrap();
    let shown = shown_placements(&c).await;
    assert_eq!(shown.len(), 2, "{shown:?}");
    for p in answer["placements"].as_array().unwrap() {
        let (bin, title) = &shown[p["object"].as_str().unwrap()];
        assert_eq!(bin, p["container"].as_str().unwrap());
        assert!(title.contains(p["principle"].as_str().unwrap()), "{title}");
    }
    assert_eq!(shown["ground coffee"].0, "pantry");
    // Each bin shows the rule the API read off its objects.
    for (bin, rule) in answer["rules"].as_object().unwrap() {
        let shown = c
            .find(Locator::Css(&format!(".bin[data-bin=\"{bin}\"] .rule")))
            .await
            .unwrap()
            .text()
            .await
            .unwrap();
        assert_eq!(shown, format!("holds {}", rule.as_str().unwrap()));
    }
    assert_eq!(answer["rules"].as_object().unwrap().len(), 2, "{answer}");
    let table = c.find_all(Locator::Css("#table .item")).await.unwrap();
    assert!(table.is_empty(), "the table is cleared");
    let status = c
        .find(Locator::Id("status"))
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert_eq!(status, "2 put away.");
    std::fs::write(artefact("web-page.png"), c.screenshot().await.unwrap()).unwrap();

    // Questions for the uncertain ones: everything is under 1, so everything is asked;
    // answering one puts the object into the bin chosen.
    click(&c, "example").await;
    type_into(&c, "#ask-below", "1").await;
    put_away(&c, "#questions .question").await;
    let questions = c
        .find_all(Locator::Css("#questions .question"))
        .await
        .unwrap();
    assert_eq!(questions.len(), 6);
    let first = &questions[0];
    let object = first.attr("data-object").await.unwrap().unwrap();
    let text = first.text().await.unwrap();
    assert!(
        text.starts_with(&format!("Should the {object} go with the ")),
        "{text}"
    );
    let option = first.find(Locator::Css("button")).await.unwrap();
    let bin = option.text().await.unwrap();
    option.click().await.unwrap();
    let moved = c
        .find(Locator::Css(&format!(
            ".bin[data-bin=\"{bin}\"] .item[data-object=\"{object}\"]"
        )))
        .await;
    assert!(moved.is_ok(), "{object} is in {bin} after answering");
    assert_eq!(
        c.find_all(Locator::Css("#questions .question"))
            .await
            .unwrap()
            .len(),
        5
    );

    // Readable on a phone: nothing wider than the screen.
    c.set_window_size(390, 844).await.unwrap();
    let fits = c
        .execute(
            "return document.documentElement.scrollWidth <= window.innerWidth;",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(fits, Value::Bool(true));
    std::fs::write(
        artefact("web-page-phone.png"),
        c.screenshot().await.unwrap(),
    )
    .unwrap();
    eprintln!("screenshots: {}", artefact("web-page*.png").display());
    c.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_says_what_is_wrong() {
    let server = start(ServerConfig {
        limits: consor_service::Limits {
            max_objects: 3,
            max_receptacles: 10,
        },
        ..ServerConfig::default()
    })
    .await;
    let (_driver, c) = browser().await;
    c.goto(&format!("http://{}/", server.addr)).await.unwrap();
    click(&c, "put-away").await;
    let error = c.find(Locator::Id("error")).await.unwrap();
    assert_eq!(error.text().await.unwrap(), "Add a bin first.");
    add_bin(&c, "Table").await;
    assert!(error
        .text()
        .await
        .unwrap()
        .contains("\"table\" is where objects wait"));
    // The server's own refusal is shown as it says it (this server takes 3 objects).
    // From the keyboard alone: Enter in the field adds the bin.
    type_into(&c, "#bin-name", "shelf\u{e007}").await;
    assert!(c
        .find(Locator::Css(".bin[data-bin=\"shelf\"]"))
        .await
        .is_ok());
    for (object, into) in [
        ("cup", "shelf"),
        ("mug", "shelf"),
        ("plate", ""),
        ("bowl", ""),
    ] {
        add_object(&c, object, into).await;
    }
    put_away(&c, "#error:not([hidden])").await;
    assert_eq!(
        error.text().await.unwrap(),
        "the scene holds more than 3 objects; at most 3 are taken"
    );
    // A home route's refusal shows in the same place (the name is read before the body).
    type_into(&c, "#home-name", "my flat").await;
    click(&c, "put-away").await;
    wait_until(
        &c,
        "document.getElementById('error').textContent.includes('has the character')",
    )
    .await;
    let said = error.text().await.unwrap();
    assert!(said.starts_with("home name \"my flat\""), "{said}");
    c.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_home_remembers_what_the_page_put_away_and_what_a_person_corrected() {
    let store = tempfile::tempdir().unwrap();
    let server = start(ServerConfig {
        homes: HomesConfig {
            store: Some(store.path().join("homes.sqlite").into()),
            ..HomesConfig::default()
        },
        ..ServerConfig::default()
    })
    .await;
    let (_driver, c) = browser().await;
    c.goto(&format!("http://{}/", server.addr)).await.unwrap();
    // A home never written: the panel says so (a 404 is not an error to show).
    type_into(&c, "#home-name", "flat-3\t").await;
    wait_until(
        &c,
        "document.getElementById('memory-status').textContent.includes('Nothing is remembered of flat-3')",
    )
    .await;
    assert!(c
        .find(Locator::Id("error"))
        .await
        .unwrap()
        .attr("hidden")
        .await
        .unwrap()
        .is_some());

    add_bin(&c, "fridge door").await;
    add_bin(&c, "pantry").await;
    add_object(&c, "oat milk", "fridge door").await;
    add_object(&c, "orange juice", "fridge door").await;
    add_object(&c, "rice", "pantry").await;
    add_object(&c, "spaghetti", "pantry").await;
    add_object(&c, "almond milk", "").await;
    add_object(&c, "penne", "").await;
    type_into(&c, "#ask-below", "0").await;
    put_away(&c, "#memory-list .memory-object[data-source=\"placed\"]").await;
    assert!(
        text_of(&c, "status")
            .await
            .starts_with("2 put away. flat-3 recalled 0 memories"),
        "{}",
        text_of(&c, "status").await
    );
    // The panel lists what the home saw and what consor put away, as the store says.
    let shown = shown_memory(&c).await;
    assert_eq!(shown, remembered(server.addr, "flat-3").await);
    assert_eq!(shown["fridge door"]["oat milk"], "seen", "{shown:?}");
    assert_eq!(shown["pantry"]["rice"], "seen", "{shown:?}");
    assert_eq!(
        shown.values().map(BTreeMap::len).sum::<usize>(),
        6,
        "{shown:?}"
    );

    // One click corrects a placement to another receptacle of the scene.
    let first = c
        .find(Locator::Css("#explanations li.placement"))
        .await
        .unwrap();
    let object = first.attr("data-object").await.unwrap().unwrap();
    let placed_in = first.attr("data-container").await.unwrap().unwrap();
    let other = if placed_in == "pantry" {
        "fridge door"
    } else {
        "pantry"
    };
    assert_eq!(shown[&placed_in][&object], "placed", "{shown:?}");
    first
        .find(Locator::Css(&format!(
            "button.correct[data-receptacle=\"{other}\"]"
        )))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
    c.wait()
        .at_most(Duration::from_secs(20))
        .for_element(Locator::Css(&format!(
            "#memory-list .memory-receptacle[data-receptacle=\"{other}\"] \
             .memory-object[data-object=\"{object}\"][data-source=\"corrected\"]"
        )))
        .await
        .unwrap();
    let corrected = c
        .find(Locator::Css(&format!(
            "#explanations li.corrected[data-object=\"{object}\"]"
        )))
        .await
        .unwrap();
    assert_eq!(
        corrected.attr("data-corrected").await.unwrap().as_deref(),
        Some(other)
    );
    assert!(c
        .find(Locator::Css(&format!(
            ".bin[data-bin=\"{other}\"] .item[data-object=\"{object}\"]"
        )))
        .await
        .is_ok());
    let shown = shown_memory(&c).await;
    assert_eq!(shown, remembered(server.addr, "flat-3").await);
    assert_eq!(shown[other][&object], "corrected");

    // Today the fridge door is empty: what it held is remembered, and said.
    click(&c, "clear").await;
    add_bin(&c, "fridge door").await;
    add_bin(&c, "pantry").await;
    add_object(&c, "rice", "pantry").await;
    add_object(&c, "spaghetti", "pantry").await;
    add_object(&c, "soy milk", "").await;
    put_away(&c, "#explanations li.placement").await;
    let texts = c
        .find_all(Locator::Css("#explanations .remembered"))
        .await
        .unwrap();
    assert!(!texts.is_empty(), "a placement rests on a memory");
    for t in texts {
        let text = t.text().await.unwrap();
        assert!(text.starts_with("remembered: "), "{text}");
    }
    wait_until(
        &c,
        "document.querySelector('#memory-list .memory-object[data-object=\"soy milk\"]')",
    )
    .await;
    assert_eq!(
        shown_memory(&c).await,
        remembered(server.addr, "flat-3").await
    );
    // The artefact shows the results and the memory panel.
    c.execute(
        "document.getElementById('go-title').scrollIntoView();",
        vec![],
    )
    .await
    .unwrap();
    std::fs::write(artefact("web-page-home.png"), c.screenshot().await.unwrap()).unwrap();
    c.set_window_size(390, 844).await.unwrap();
    let fits = c
        .execute(
            "return document.documentElement.scrollWidth <= window.innerWidth;",
            vec![],
        )
        .await
        .unwrap();
    assert_eq!(fits, Value::Bool(true), "the memory panel fits a phone");

    // Forget one object (no confirm), then the whole home (confirmed).
    c.find(Locator::Css(
        "#memory-list .memory-object[data-object=\"spaghetti\"] button.forget",
    ))
    .await
    .unwrap()
    .click()
    .await
    .unwrap();
    wait_until(
        &c,
        "!document.querySelector('#memory-list .memory-object[data-object=\"spaghetti\"]') && \
         document.getElementById('memory-status').textContent.startsWith('Forgot the spaghetti')",
    )
    .await;
    assert!(!remembered(server.addr, "flat-3")
        .await
        .values()
        .any(|objects| objects.contains_key("spaghetti")));
    click(&c, "forget-home").await;
    assert!(c
        .get_alert_text()
        .await
        .unwrap()
        .starts_with("Forget flat-3 and everything it remembers?"));
    c.accept_alert().await.unwrap();
    wait_until(
        &c,
        "document.getElementById('memory-status').textContent.includes('Nothing is remembered of flat-3')",
    )
    .await;
    assert!(c
        .find_all(Locator::Css("#memory-list .memory-receptacle"))
        .await
        .unwrap()
        .is_empty());
    assert!(c
        .find(Locator::Id("forget-home"))
        .await
        .unwrap()
        .attr("hidden")
        .await
        .unwrap()
        .is_some());
    let (status, _) = request(server.addr, "GET", "/v1/homes/flat-3", "").await;
    assert_eq!(status, 404);
    c.close().await.unwrap();
}
