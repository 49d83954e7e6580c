//! The web page driven as a person would, in headless Chromium through ChromeDriver
//! (WebDriver, fantoccini). Needs Debian's `chromium` and `chromium-driver`
//! (`scripts/test` and `.ci/run` install them); the screenshots are saved under
//! `target/tmp/` as test artefacts.

mod common;

use common::{request, start};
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
    c.close().await.unwrap();
}
