//! `consor home show|correct|forget`: what a home remembers, a person's corrections,
//! and forgetting (`consor_service::homes`; `consor arrange --home` writes the memory).

use super::models::service_failure;
use crate::{bad_input, Failure};
use consor_home::{HomeName, HomeStore};
use consor_service::homes::{self, Corrections, Forget};
use consor_service::{Limits, ModelChoice, Placer};
use std::path::{Path, PathBuf};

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
}

#[derive(clap::Args)]
struct StoreArg {
    /// The home store (default: `$CONSOR_DATA/homes.sqlite`, else the XDG data folder's
    /// `consor/homes.sqlite`).
    #[arg(long, value_name = "PATH")]
    store: Option<PathBuf>,
}

/// A home name from the command line, refused with the reason.
pub fn home_name(name: &str) -> Result<HomeName, Failure> {
    HomeName::new(name).map_err(bad_input)
}

/// The store at `path`, or the default one.
pub fn open_store(path: Option<&Path>) -> Result<HomeStore, Failure> {
    match path {
        Some(p) => HomeStore::open(p),
        None => HomeStore::open_default(),
    }
    .map_err(|e| Failure::Other(e.into()))
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    match args.action {
        Action::Show { name, json, store } => show(&name, json, store.store.as_deref()),
        Action::Correct {
            name,
            object,
            receptacle,
            store,
        } => {
            let home = home_name(&name)?;
            let store = open_store(store.store.as_deref())?;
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
            let store = open_store(store.store.as_deref())?;
            let what = match (receptacle, object) {
                (Some(r), _) => Forget::Receptacle(r),
                (None, Some(o)) => Forget::Object(o),
                (None, None) => Forget::Home,
            };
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

fn show(name: &str, json: bool, store: Option<&Path>) -> Result<(), Failure> {
    let home = home_name(name)?;
    let store = open_store(store)?;
    let placer =
        Placer::load(&ModelChoice::Evidence, true, Limits::default()).map_err(service_failure)?;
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
