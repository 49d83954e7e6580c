//! `consor home show|correct|forget|export|import`: what a home remembers, a person's
//! corrections, forgetting (`consor_service::homes`; `consor arrange --home` writes the
//! memory), and homes moved between stores as JSON lines.

use super::models::service_failure;
use crate::{bad_input, Failure};
use consor_home::{HomeError, HomeName, HomeStore, StoreLocation};
use consor_service::homes::{self, Corrections, Forget};
use consor_service::{Limits, ModelChoice, Placer};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::PathBuf;

/// Arguments of `consor home`.
#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(clap::Subcommand)]
enum Action {
    /// What a home remembers: its receptacles, what each held and since when, its rules.
    Show {
        /// The home (letters, digits, `-`, `_`, `.`; at most 64).
        name: String,
        /// Print one JSON object (the `GET /v1/homes/{home}` shape).
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        store: StoreArg,
    },
    /// A person's correction: OBJECT goes in RECEPTACLE (a confirmation when consor
    /// already put it there). Corrections weigh most in the home's next arrangements.
    Correct {
        /// The home.
        name: String,
        /// The object, as named in the scene.
        object: String,
        /// The receptacle it goes in.
        receptacle: String,
        #[command(flatten)]
        store: StoreArg,
    },
    /// Forget the whole home, one receptacle (`--receptacle`) or one object (`--object`).
    Forget {
        /// The home.
        name: String,
        /// Forget only this receptacle and what it is remembered to hold.
        #[arg(long, conflicts_with = "object")]
        receptacle: Option<String>,
        /// Forget only this object, wherever it is remembered.
        #[arg(long)]
        object: Option<String>,
        #[command(flatten)]
        store: StoreArg,
    },
    /// Write every home (or the ones named) as JSON lines, one home a line, each with
    /// `"format": 1`: to move homes to another store, or as a backup.
    Export {
        /// Only these homes (default: all, in byte order of their names).
        names: Vec<String>,
        /// The file to write (default: standard output).
        #[arg(long, short, value_name = "FILE")]
        output: Option<PathBuf>,
        #[command(flatten)]
        store: StoreArg,
    },
    /// Read homes written by `consor home export`; each replaces the home of its name.
    Import {
        /// The file to read (`-`: standard input).
        file: PathBuf,
        #[command(flatten)]
        store: StoreArg,
    },
}

/// The `--store` of every command that names a home store.
#[derive(clap::Args)]
pub struct StoreArg {
    /// The home store: a SQLite file, or a PostgreSQL URL
    /// (`postgres://USER@HOST:PORT/DB?sslmode=…`; a password is best given in
    /// `PGPASSWORD`). Default: `$CONSOR_STORE`, else `$CONSOR_DATA/homes.sqlite`, else
    /// the XDG data folder's `consor/homes.sqlite`.
    #[arg(long, value_name = "PATH|URL")]
    pub store: Option<String>,
}

impl StoreArg {
    /// The store named by `--store`, else by `$CONSOR_STORE`; `None`: the default file.
    /// Another scheme than PostgreSQL's, or a malformed URL, is the input's fault.
    pub fn location(&self) -> Result<Option<StoreLocation>, Failure> {
        let value = match &self.store {
            Some(v) => Some(v.clone()),
            None => std::env::var("CONSOR_STORE").ok().filter(|v| !v.is_empty()),
        };
        value
            .map(|v| StoreLocation::parse(&v).map_err(bad_input))
            .transpose()
    }
}

/// A home name from the command line, refused with the reason.
pub fn home_name(name: &str) -> Result<HomeName, Failure> {
    HomeName::new(name).map_err(bad_input)
}

/// The store `store` names, or the default one. A server that cannot be reached or a
/// bad URL is the input's fault (exit 2).
pub fn open_store(store: &StoreArg) -> Result<HomeStore, Failure> {
    HomeStore::open_or_default(store.location()?.as_ref()).map_err(store_failure)
}

/// A store's error as a CLI failure, by whose fault it is (`consor_home::Fault`, the
/// one mapping [`service_failure`] makes): exit 2 for a value that names no store, a
/// name or homes-file line the store does not take, and a PostgreSQL server that cannot
/// be reached; exit 1 when the store fails.
pub fn store_failure(e: HomeError) -> Failure {
    service_failure(e.into())
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    match args.action {
        Action::Show { name, json, store } => show(&name, json, &store),
        Action::Export {
            names,
            output,
            store,
        } => export(&names, output, &store),
        Action::Import { file, store } => import(&file, &store),
        Action::Correct {
            name,
            object,
            receptacle,
            store,
        } => {
            let home = home_name(&name)?;
            let store = open_store(&store)?;
            let corrections = Corrections {
                corrections: [(object.clone(), receptacle.clone())].into_iter().collect(),
            };
            let updated = homes::correct(&store, &home, &corrections, homes::now())
                .map_err(service_failure)?;
            println!(
                "{}",
                consor_knowledge::terminal_safe(&format!(
                    "home {home}: the {object} goes in the {receptacle} (remembered as a \
                     person's correction; {} memories dropped by its limits)",
                    updated.evicted
                ))
            );
            Ok(())
        }
        Action::Forget {
            name,
            receptacle,
            object,
            store,
        } => {
            let home = home_name(&name)?;
            let store = open_store(&store)?;
            let what = match (receptacle, object) {
                (Some(r), _) => Forget::receptacle(&r),
                (None, Some(o)) => Forget::object(&o),
                (None, None) => Ok(Forget::Home),
            }
            .map_err(service_failure)?;
            let forgotten = homes::forget(&store, &home, &what)
                .map_err(service_failure)?
                .ok_or_else(|| bad_input(anyhow::anyhow!("no home is called {home}")))?;
            let what = match &forgotten.name {
                Some(n) => format!("{} {n}", forgotten.forgot),
                None => "everything".into(),
            };
            println!(
                "{}",
                consor_knowledge::terminal_safe(&format!(
                    "home {home}: forgot {what} ({} memories)",
                    forgotten.removed
                ))
            );
            Ok(())
        }
    }
}

fn export(names: &[String], output: Option<PathBuf>, store: &StoreArg) -> Result<(), Failure> {
    let homes = names
        .iter()
        .map(|n| home_name(n))
        .collect::<Result<Vec<_>, _>>()?;
    let store = open_store(store)?;
    let mut out: Box<dyn Write> = match &output {
        Some(path) => Box::new(BufWriter::new(
            std::fs::File::create(path)
                .map_err(|e| bad_input(anyhow::anyhow!("{}: {e}", path.display())))?,
        )),
        None => Box::new(BufWriter::new(std::io::stdout().lock())),
    };
    let named = (!homes.is_empty()).then_some(homes.as_slice());
    let n = store.export(named, &mut out).map_err(store_failure)?;
    eprintln!("consor home export: {n} homes");
    Ok(())
}

fn import(file: &std::path::Path, store: &StoreArg) -> Result<(), Failure> {
    let store = open_store(store)?;
    let mut input: Box<dyn BufRead> = if file.as_os_str() == "-" {
        Box::new(BufReader::new(std::io::stdin().lock()))
    } else {
        Box::new(BufReader::new(std::fs::File::open(file).map_err(|e| {
            bad_input(anyhow::anyhow!("{}: {e}", file.display()))
        })?))
    };
    let n = store.import(&mut input).map_err(store_failure)?;
    eprintln!("consor home import: {n} homes");
    Ok(())
}

fn show(name: &str, json: bool, store: &StoreArg) -> Result<(), Failure> {
    let home = home_name(name)?;
    let store = open_store(store)?;
    let placer =
        Placer::load(&ModelChoice::evidence(), true, Limits::default()).map_err(service_failure)?;
    let view = placer
        .home_view(&store, &home)
        .map_err(service_failure)?
        .ok_or_else(|| bad_input(anyhow::anyhow!("no home is called {home}")))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&view)?);
        return Ok(());
    }
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "home {}: {} receptacles, {} memories dropped by its limits\n",
        view.name,
        view.receptacles.len(),
        view.evicted
    );
    for r in &view.receptacles {
        let rule = r
            .rule
            .as_deref()
            .map_or(String::new(), |x| format!(" — {x}"));
        let _ = writeln!(s, "  {}{rule}", r.name);
        for o in &r.objects {
            let _ = writeln!(
                s,
                "      {:<32} {} {}",
                o.object,
                o.source,
                homes::when(o.at)
            );
        }
    }
    print!("{}", consor_knowledge::terminal_safe(&s));
    Ok(())
}
