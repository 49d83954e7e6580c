//! `consor sed`: scene edit distance between two scenes.

use super::jsonl::{answer_lines, line_fault};
use super::{read_input, source_name};
use crate::{bad_input, Failure};
use consor_scene::{parse_scene, scene_edit_distance, Scene, SceneError};
use serde::Deserialize;
use std::path::PathBuf;

/// Arguments of `consor sed`.
#[derive(clap::Args)]
pub struct Args {
    /// First scene (JSON file, `-` for stdin).
    #[arg(required_unless_present = "jsonl", conflicts_with = "jsonl")]
    a: Option<PathBuf>,
    /// Second scene (JSON file).
    #[arg(required_unless_present = "jsonl")]
    b: Option<PathBuf>,
    /// Read `{"a": SCENE, "b": SCENE}` per line on stdin, write `{"sed": N}` (null if infinite).
    #[arg(long)]
    jsonl: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Pair {
    a: Scene,
    b: Scene,
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    if args.jsonl {
        return answer_lines(|line, n| {
            let pair: Pair = serde_json::from_str(line)
                .map_err(|e| line_fault(n, &SceneError::from_json("", &e)))?;
            Ok(serde_json::json!({ "sed": scene_edit_distance(&pair.a, &pair.b) }))
        });
    }
    let (a, b) = (
        args.a.expect("clap requires a"),
        args.b.expect("clap requires b"),
    );
    let sa = parse_scene(&read_input(&a)?, &source_name(&a)).map_err(bad_input)?;
    let sb = parse_scene(&read_input(&b)?, &source_name(&b)).map_err(bad_input)?;
    match scene_edit_distance(&sa, &sb) {
        Some(d) => println!("{d}"),
        None => println!("inf"),
    }
    Ok(())
}
