//! A throwaway PostgreSQL server for tests: Debian's `postgresql` binaries, `initdb`
//! into a temporary folder (as user `nobody` when run as root: PostgreSQL refuses
//! root), listening on a free loopback port and a socket in that folder, with a
//! password (scram-sha-256) on TCP. The server stops and its folder goes when the
//! [`TestPostgres`] is dropped, or when the test process ends in any way: a shell
//! beside it waits on a pipe from the test process.
//!
//! [`TestPostgres::shared`] gives one server per test process. When it cannot start,
//! tests fail under CI (`CI` set) and are skipped, saying why, elsewhere.

use std::io::Write;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, OnceLock, PoisonError};
use std::time::{Duration, Instant};

/// The user the tests connect as.
pub const USER: &str = "consor";

/// Its password (on TCP; the socket trusts).
pub const PASSWORD: &str = "test-pw-Zq7-never-shown";

/// A PostgreSQL server of its own, in a temporary folder.
pub struct TestPostgres {
    bin: PathBuf,
    dir: PathBuf,
    port: u16,
    ids: Option<(u32, u32)>,
    durable: bool,
    tls: bool,
    running: Mutex<Option<(Child, ChildStdin)>>,
    databases: AtomicUsize,
}

impl std::fmt::Debug for TestPostgres {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TestPostgres")
            .field("dir", &self.dir)
            .field("port", &self.port)
            .finish()
    }
}

/// The folder of `initdb`, `pg_ctl` and `postgres`: `$CONSOR_PG_BIN`, else the newest
/// `/usr/lib/postgresql/*/bin`.
pub fn binaries() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os("CONSOR_PG_BIN") {
        return Some(PathBuf::from(dir));
    }
    let mut found: Vec<(u32, PathBuf)> = std::fs::read_dir("/usr/lib/postgresql")
        .ok()?
        .filter_map(|e| {
            let e = e.ok()?;
            let version = e.file_name().to_str()?.parse().ok()?;
            let bin = e.path().join("bin");
            bin.join("initdb").exists().then_some((version, bin))
        })
        .collect();
    found.sort();
    found.pop().map(|(_, bin)| bin)
}

/// The uid and gid of `nobody` from /etc/passwd.
fn nobody() -> Option<(u32, u32)> {
    let passwd = std::fs::read_to_string("/etc/passwd").ok()?;
    passwd.lines().find_map(|line| {
        let f: Vec<&str> = line.split(':').collect();
        (f.first() == Some(&"nobody") && f.len() > 3)
            .then(|| Some((f[2].parse().ok()?, f[3].parse().ok()?)))?
    })
}

fn is_root() -> bool {
    std::fs::metadata("/proc/self")
        .map(|m| std::os::unix::fs::MetadataExt::uid(&m) == 0)
        .unwrap_or(false)
}

fn free_port() -> std::io::Result<u16> {
    Ok(std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port())
}

impl TestPostgres {
    /// One server for the whole test process, started on first use; `None` (said on
    /// stderr) when it cannot start outside CI. Under CI (`CI` set) it panics instead.
    pub fn shared() -> Option<&'static TestPostgres> {
        static SHARED: OnceLock<Result<TestPostgres, String>> = OnceLock::new();
        match SHARED.get_or_init(TestPostgres::start) {
            Ok(server) => Some(server),
            Err(why) => {
                if std::env::var_os("CI").is_some() {
                    panic!("CI is set and the test PostgreSQL server did not start: {why}");
                }
                eprintln!("skipping the PostgreSQL half of this test: {why}");
                None
            }
        }
    }

    /// A new server: `initdb` into a temporary folder, then started; without
    /// `fsync` (a test's data need not survive the machine).
    pub fn start() -> Result<TestPostgres, String> {
        TestPostgres::start_with(false)
    }

    /// A new server; `durable`: with PostgreSQL's default `fsync` and full page
    /// writes, as a server in use would run (for measurements).
    pub fn start_with(durable: bool) -> Result<TestPostgres, String> {
        TestPostgres::launch(durable, false)
    }

    /// A new server that takes TCP connections over TLS only (`hostssl`), its
    /// certificate (for `127.0.0.1` and `localhost`) signed by a CA of its own,
    /// [`TestPostgres::ca_file`]; made with the `openssl` command.
    pub fn start_tls() -> Result<TestPostgres, String> {
        TestPostgres::launch(false, true)
    }

    fn launch(durable: bool, tls: bool) -> Result<TestPostgres, String> {
        let bin = binaries().ok_or(
            "no PostgreSQL binaries (install Debian's postgresql package, or set CONSOR_PG_BIN)",
        )?;
        let ids = if is_root() {
            Some(nobody().ok_or("running as root, and there is no user nobody to run PostgreSQL")?)
        } else {
            None
        };
        let dir = std::env::temp_dir().join(format!(
            "consor-pg-{}-{}",
            std::process::id(),
            free_port().map_err(|e| e.to_string())?
        ));
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        if let Some((uid, gid)) = ids {
            std::os::unix::fs::chown(&dir, Some(uid), Some(gid))
                .map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        let server = TestPostgres {
            bin,
            dir,
            port: free_port().map_err(|e| e.to_string())?,
            ids,
            durable,
            tls,
            running: Mutex::new(None),
            databases: AtomicUsize::new(0),
        };
        server
            .initdb()
            .and_then(|_| if tls { server.certificates() } else { Ok(()) })
            .inspect_err(|_| {
                let _ = std::fs::remove_dir_all(&server.dir);
            })?;
        server.resume()?;
        Ok(server)
    }

    fn command(&self, program: &Path) -> Command {
        let mut c = Command::new(program);
        if let Some((uid, gid)) = self.ids {
            c.uid(uid).gid(gid);
        }
        c.env_remove("PGDATA").env("LC_ALL", "C.UTF-8");
        c
    }

    fn initdb(&self) -> Result<(), String> {
        let pwfile = self.dir.join("pw");
        std::fs::write(&pwfile, PASSWORD).map_err(|e| e.to_string())?;
        if let Some((uid, gid)) = self.ids {
            std::os::unix::fs::chown(&pwfile, Some(uid), Some(gid)).map_err(|e| e.to_string())?;
        }
        let out = self
            .command(&self.bin.join("initdb"))
            .arg("-D")
            .arg(self.dir.join("data"))
            .args([
                "-U",
                USER,
                "--auth-local=trust",
                "--auth-host=scram-sha-256",
            ])
            .arg(format!("--pwfile={}", pwfile.display()))
            .args(["--no-sync", "-E", "UTF8", "--no-instructions"])
            .stdin(Stdio::null())
            .output()
            .map_err(|e| format!("initdb: {e}"))?;
        if !out.status.success() {
            return Err(format!(
                "initdb failed: {}",
                String::from_utf8_lossy(&out.stderr)
            ));
        }
        Ok(())
    }

    /// The CA that signed the server's certificate (PEM), with [`TestPostgres::start_tls`].
    pub fn ca_file(&self) -> PathBuf {
        self.dir.join("ca.pem")
    }

    /// A CA, the server's key and certificate signed by it, and TCP over TLS only.
    fn certificates(&self) -> Result<(), String> {
        let d = |name: &str| self.dir.join(name).display().to_string();
        std::fs::write(d("ext"), "subjectAltName=DNS:localhost,IP:127.0.0.1\n")
            .map_err(|e| e.to_string())?;
        let steps: [&[&str]; 3] = [
            &[
                "req",
                "-x509",
                "-newkey",
                "rsa:2048",
                "-nodes",
                "-days",
                "2",
                "-subj",
                "/CN=consor test CA",
                "-keyout",
                &d("ca.key"),
                "-out",
                &d("ca.pem"),
            ],
            &[
                "req",
                "-newkey",
                "rsa:2048",
                "-nodes",
                "-subj",
                "/CN=localhost",
                "-keyout",
                &d("server.key"),
                "-out",
                &d("server.csr"),
            ],
            &[
                "x509",
                "-req",
                "-in",
                &d("server.csr"),
                "-CA",
                &d("ca.pem"),
                "-CAkey",
                &d("ca.key"),
                "-CAcreateserial",
                "-days",
                "2",
                "-extfile",
                &d("ext"),
                "-out",
                &d("server.pem"),
            ],
        ];
        for args in steps {
            let out = Command::new("openssl")
                .args(args)
                .stdin(Stdio::null())
                .output()
                .map_err(|e| format!("openssl: {e}"))?;
            if !out.status.success() {
                return Err(format!(
                    "openssl failed: {}",
                    String::from_utf8_lossy(&out.stderr)
                ));
            }
        }
        // PostgreSQL takes a key only its own user can read
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(d("server.key"), std::fs::Permissions::from_mode(0o600))
            .map_err(|e| e.to_string())?;
        if let Some((uid, gid)) = self.ids {
            for f in ["server.key", "server.pem"] {
                std::os::unix::fs::chown(d(f), Some(uid), Some(gid)).map_err(|e| e.to_string())?;
            }
        }
        std::fs::write(
            self.dir.join("data/pg_hba.conf"),
            "local all all trust\nhostssl all all 127.0.0.1/32 scram-sha-256\n",
        )
        .map_err(|e| e.to_string())
    }

    /// Starts the server again (after [`TestPostgres::stop`]), on the same port and
    /// data; returns when it takes connections.
    pub fn resume(&self) -> Result<(), String> {
        let mut running = self.running.lock().unwrap_or_else(PoisonError::into_inner);
        if running.is_some() {
            return Ok(());
        }
        // The shell stops the server when told (`keep`: its data stays) or when the
        // test process is gone (end of input: the folder goes too).
        let script = r#"dir="$1"; shift; "$@" & pid=$!; read cmd; kill -INT "$pid"; wait "$pid"; [ "$cmd" = keep ] || rm -rf "$dir""#;
        let mut child = self
            .command(Path::new("/bin/sh"))
            .arg("-c")
            .arg(script)
            .arg("sh")
            .arg(&self.dir)
            .arg(self.bin.join("postgres"))
            .arg("-D")
            .arg(self.dir.join("data"))
            .arg("-p")
            .arg(self.port.to_string())
            .arg("-k")
            .arg(&self.dir)
            .args([
                "-c",
                "listen_addresses=127.0.0.1",
                "-c",
                "max_connections=200",
            ])
            .args(if self.durable {
                &[][..]
            } else {
                &["-c", "fsync=off", "-c", "full_page_writes=off"][..]
            })
            .args(if self.tls {
                vec![
                    "-c".to_string(),
                    "ssl=on".to_string(),
                    "-c".to_string(),
                    format!("ssl_cert_file={}", self.dir.join("server.pem").display()),
                    "-c".to_string(),
                    format!("ssl_key_file={}", self.dir.join("server.key").display()),
                ]
            } else {
                Vec::new()
            })
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(self.dir.join("log")).map_err(|e| e.to_string())?)
            .spawn()
            .map_err(|e| format!("postgres: {e}"))?;
        let stdin = child.stdin.take().ok_or("no pipe to the postgres shell")?;
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            if postgres::Client::connect(&self.socket_url("postgres"), postgres::NoTls).is_ok() {
                break;
            }
            if let Ok(Some(status)) = child.try_wait() {
                let log = std::fs::read_to_string(self.dir.join("log")).unwrap_or_default();
                return Err(format!("postgres exited ({status}): {log}"));
            }
            if Instant::now() > deadline {
                return Err("postgres did not take connections within 30 s".to_string());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        *running = Some((child, stdin));
        Ok(())
    }

    /// Stops the server (a fast shutdown: connections are closed), keeping its data.
    pub fn stop(&self) {
        let mut running = self.running.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some((mut child, mut stdin)) = running.take() {
            let _ = writeln!(stdin, "keep");
            let _ = child.wait();
        }
    }

    /// The TCP port it listens on (127.0.0.1).
    pub fn port(&self) -> u16 {
        self.port
    }

    /// The URL of database `db` over TCP, password included.
    pub fn url(&self, db: &str) -> String {
        format!("postgres://{USER}:{PASSWORD}@127.0.0.1:{}/{db}", self.port)
    }

    /// The URL of database `db` over the server's Unix socket (no password).
    pub fn socket_url(&self, db: &str) -> String {
        let folder: String = self
            .dir
            .display()
            .to_string()
            .bytes()
            .map(|b| match b {
                b'/' => "%2F".to_string(),
                b => (b as char).to_string(),
            })
            .collect();
        format!("postgresql://{USER}@{folder}:{}/{db}", self.port)
    }

    /// A new, empty database; its URL ([`TestPostgres::url`]).
    pub fn fresh_database(&self) -> Result<String, String> {
        let n = self.databases.fetch_add(1, Ordering::Relaxed);
        let name = format!("t{}_{n}", std::process::id());
        let mut client = postgres::Client::connect(&self.socket_url("postgres"), postgres::NoTls)
            .map_err(|e| e.to_string())?;
        client
            .batch_execute(&format!("CREATE DATABASE {name}"))
            .map_err(|e| e.to_string())?;
        Ok(self.url(&name))
    }
}

impl Drop for TestPostgres {
    fn drop(&mut self) {
        let running = self
            .running
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner);
        if let Some((mut child, stdin)) = running.take() {
            // end of input: the shell stops the server and removes its folder
            drop(stdin);
            let _ = child.wait();
        }
    }
}
