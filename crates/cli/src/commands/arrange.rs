//! `consor arrange`: put every table object of a partially arranged scene away.
//!
//! `--model` picks the method (see `consor_service::ModelChoice`), and the output says
//! which placed the scene: `consor-evidence` (the default, any names, probabilities),
//! `consor-open` (the open-vocabulary network), `consor-benchmark` (the 67 ConSOR
//! objects, similarities) or a checkpoint file. Each receptacle's inferred rule is
//! shown beside the placements (`"rules"` in `--json`).

use super::jsonl::{answer_lines, line_fault};
use super::models::service_failure;
use super::{read_input, source_name};
use crate::{bad_input, Failure};
use consor_scene::{parse_named_scene_within, NamedScene};
use consor_service::explain::receptacle_label;
use consor_service::{Arrangement, Limits, ModelChoice, Placer};
use std::path::PathBuf;

/// Arguments of `consor arrange`.
#[derive(clap::Args)]
pub struct Args {
    /// The scene (JSON: published keys "1".."k" or named receptacles; `-` for stdin).
    #[arg(required_unless_present = "jsonl")]
    scene: Option<PathBuf>,
    /// `consor-evidence` (default: any names, the placed objects' evidence first),
    /// `consor-open` (the open-vocabulary network), `consor-benchmark` (the 67 ConSOR
    /// objects), the no-learning `nearest`, `context` or `affinity`, or a checkpoint
    /// file of either network.
    #[arg(long, default_value = "consor-evidence")]
    model: String,
    /// consor-benchmark: place one object at a time, most confident first, re-encoding
    /// after each (true, the default) or all at once as the paper does (false).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    sequential: bool,
    /// Leave objects whose probability is under P on the table and ask about them
    /// instead (a question naming the two most likely receptacles).
    #[arg(long, value_name = "P")]
    ask_below: Option<f64>,
    /// Print the arranged scene as JSON, with the placements, the questions and the method.
    #[arg(long)]
    json: bool,
    /// One scene per line on stdin, one arranged scene per line on stdout (the `--json`
    /// shape, or `{"error": …, "line": N}`); exit 2 at the end if any line was bad.
    #[arg(long, conflicts_with_all = ["scene", "json"])]
    jsonl: bool,
    /// Place with what this home remembers, then remember today's view and the
    /// placements (consor-evidence; see `consor home`).
    #[arg(long, value_name = "NAME", conflicts_with = "jsonl")]
    home: Option<String>,
    /// The home store: a SQLite file, or a PostgreSQL URL (`postgres://…`; a password
    /// is best given in `PGPASSWORD`). Default: `$CONSOR_STORE`, else
    /// `$CONSOR_DATA/homes.sqlite`, else the XDG data folder's `consor/homes.sqlite`.
    #[arg(long, value_name = "PATH|URL", requires = "home")]
    store: Option<String>,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    // A store that cannot be named is refused before anything is read or loaded.
    super::home::StoreArg {
        store: args.store.clone(),
    }
    .location()?;
    let choice = ModelChoice::parse(&args.model).map_err(service_failure)?;
    if args.jsonl {
        let placer =
            Placer::load(&choice, args.sequential, Limits::default()).map_err(service_failure)?;
        crate::progress::note_embedding();
        return run_jsonl(&placer, args.ask_below);
    }
    let path = args
        .scene
        .as_deref()
        .expect("clap requires a scene without --jsonl");
    let source = source_name(path);
    let limits = Limits::default();
    let initial = parse_named_scene_within(&read_input(path)?, &source, limits.reading())
        .map_err(bad_input)?;
    if initial.table().is_empty() {
        return Err(bad_input(anyhow::anyhow!(
            "{source}: nothing is on the table, so there is nothing to put away"
        )));
    }
    let placer = Placer::load(&choice, args.sequential, limits).map_err(service_failure)?;
    crate::progress::note_embedding();
    let arranged = match &args.home {
        None => placer.arrange(&initial, args.ask_below),
        Some(name) => {
            let home = super::home::home_name(name)?;
            let store = super::home::open_store(&super::home::StoreArg {
                store: args.store.clone(),
            })?;
            placer.arrange_for_home(
                &initial,
                args.ask_below,
                &store,
                &home,
                consor_service::homes::now(),
            )
        }
    }
    .map_err(|e| match e.is_input() {
        true => bad_input(anyhow::anyhow!("{source}: {e}")),
        false => Failure::Other(e.into()),
    })?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&arranged)?);
        return Ok(());
    }
    print!(
        "{}",
        consor_knowledge::terminal_safe(&text(&initial, &arranged))
    );
    Ok(())
}

fn run_jsonl(placer: &Placer, ask_below: Option<f64>) -> Result<(), Failure> {
    answer_lines(|line, n| {
        let initial = parse_named_scene_within(line, "", placer.limits().reading())
            .map_err(|e| line_fault(n, &e))?;
        let arranged = placer
            .arrange(&initial, ask_below)
            .map_err(|e| format!("line {n}: {e}"))?;
        serde_json::to_value(&arranged).map_err(|e| format!("line {n}: {e}"))
    })
}

/// The arranged scene as text; names are the user's, so the caller prints it through
/// the terminal guard.
fn text(initial: &NamedScene, arranged: &Arrangement) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let label = |r: usize| receptacle_label(initial, r);
    let placed = &arranged.placements;
    let _ = writeln!(
        s,
        "{} objects put away by {}:\n",
        placed.len(),
        arranged.method
    );
    let width = (0..initial.receptacles().len())
        .map(|r| label(r).chars().count())
        .max()
        .unwrap_or(0);
    for (r, rec) in initial.receptacles().iter().enumerate() {
        let mut items: Vec<String> = rec.objects.clone();
        items.extend(
            placed
                .iter()
                .filter(|p| p.receptacle == r)
                .map(|p| format!("+{}", p.object)),
        );
        let shown = if items.is_empty() {
            "(empty)".to_string()
        } else {
            items.join(", ")
        };
        let _ = writeln!(
            s,
            "  {:<width$}  {shown}",
            format!("{}:", label(r)),
            width = width + 1
        );
    }
    if !arranged.ask.is_empty() {
        let left: Vec<&str> = arranged.ask.iter().map(|q| q.object.as_str()).collect();
        let _ = writeln!(
            s,
            "  {:<width$}  {}",
            "table:",
            left.join(", "),
            width = width + 1
        );
    }
    let _ = writeln!(s, "\n  + newly placed\n");
    rules_section(&mut s, initial, arranged, width);
    placements_section(&mut s, initial, arranged);
    if !arranged.ask.is_empty() {
        let _ = writeln!(s, "\n  left on the table, to ask:\n");
        for q in &arranged.ask {
            let _ = writeln!(s, "  {} ({:.3})", q.question, q.probability);
        }
    }
    if let Some(h) = &arranged.home {
        let _ = writeln!(
            s,
            "\n  home {}: {} remembered objects counted, {} memories overridden by today's \
             view, {} dropped by its limits; today's view and these placements remembered",
            h.name, h.recalled, h.overridden, h.evicted
        );
    }
    s
}

/// "What each container holds": each receptacle's rule, aligned to `width`.
fn rules_section(s: &mut String, initial: &NamedScene, arranged: &Arrangement, width: usize) {
    use std::fmt::Write as _;
    let label = |r: usize| receptacle_label(initial, r);
    if !arranged.rules.is_empty() {
        let _ = writeln!(s, "  what each container holds, read off its objects:\n");
        for (r, rec) in initial.receptacles().iter().enumerate() {
            let key = match initial.key_style() {
                consor_scene::KeyStyle::Numbered => (r + 1).to_string(),
                consor_scene::KeyStyle::Named => rec.name.clone(),
            };
            if let Some(rule) = arranged.rules.get(&key) {
                let _ = writeln!(
                    s,
                    "  {:<width$}  {rule}",
                    format!("{}:", label(r)),
                    width = width + 1
                );
            }
        }
        let _ = writeln!(s);
    }
}

/// Each placement: its container, probability, runner-up and why.
fn placements_section(s: &mut String, initial: &NamedScene, arranged: &Arrangement) {
    use std::fmt::Write as _;
    let label = |r: usize| receptacle_label(initial, r);
    let placed = &arranged.placements;
    let owidth = placed
        .iter()
        .map(|p| p.object.chars().count())
        .max()
        .unwrap_or(0);
    let lwidth = placed
        .iter()
        .map(|p| label(p.receptacle).chars().count())
        .max()
        .unwrap_or(0);
    let what = if placed.iter().any(|p| p.probability.is_some()) {
        "probability"
    } else {
        "similarity"
    };
    if !placed.is_empty() {
        let _ = writeln!(
            s,
            "  {what} of the chosen container (and of the next best), and why:\n"
        );
    }
    for p in placed {
        let score = p.probability.or(p.similarity).unwrap_or(f64::NAN);
        let runner = match &p.runner_up {
            None => "no other container".to_string(),
            Some(r) => {
                let s = r.probability.or(r.similarity).unwrap_or(f64::NAN);
                format!("next best {s:.3}, {}", label(r.receptacle))
            }
        };
        let because = if p.because.is_empty() {
            String::new()
        } else {
            format!("; like {}", p.because.join(", "))
        };
        let _ = writeln!(
            s,
            "  {:<owidth$} → {:<lwidth$}   {score:.3} ({runner}){because}",
            p.object,
            label(p.receptacle),
        );
        let _ = writeln!(s, "  {:<owidth$}   {}", "", p.principle);
        if let Some(m) = &p.remembered {
            let _ = writeln!(s, "  {:<owidth$}   {m}", "");
        }
    }
}
