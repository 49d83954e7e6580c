//! `consor draw`: a scene as a picture (SVG or PNG), a prediction's placements in green
//! (where the goal has them) and red (where it does not).

use super::{read_input, source_name};
use crate::{bad_input, Failure};
use consor_knowledge::Knowledge;
use consor_report::{save_png, save_svg, SceneDrawing};
use consor_scene::{parse_named_scene, parse_scene, scene_edit_distance, KeyStyle, Scene};
use std::path::{Path, PathBuf};

/// Arguments of `consor draw`.
#[derive(clap::Args)]
pub struct Args {
    /// The scene (JSON, published format or consor's, e.g. `consor arrange --json`
    /// output; `-` for stdin).
    scene: PathBuf,
    /// The picture to write: `.svg` or `.png`.
    #[arg(long)]
    out: PathBuf,
    /// The goal scene: colour the placements of a prediction by correctness.
    #[arg(long)]
    goal: Option<PathBuf>,
    /// The scene the prediction started from (its objects are not marked; the others
    /// are coloured: by correctness with `--goal`, blue without); without it, with
    /// `--goal`, every object counts as placed.
    #[arg(long)]
    initial: Option<PathBuf>,
    /// Caption (default: the file name).
    #[arg(long)]
    title: Option<String>,
}

fn read_scene(path: &Path) -> Result<Scene, Failure> {
    parse_scene(&read_input(path)?, &source_name(path)).map_err(bad_input)
}

/// Runs the command.
pub fn run(args: Args) -> Result<(), Failure> {
    let knowledge = Knowledge::builtin();
    let title = args
        .title
        .clone()
        .unwrap_or_else(|| source_name(&args.scene));
    let drawing = match &args.goal {
        None => {
            let text = read_input(&args.scene)?;
            let scene = parse_named_scene(&text, &source_name(&args.scene)).map_err(bad_input)?;
            match (&args.initial, scene.to_known(knowledge)) {
                (Some(path), _) => {
                    let initial = parse_named_scene(&read_input(path)?, &source_name(path))
                        .map_err(bad_input)?;
                    if initial.receptacles().len() != scene.receptacles().len() {
                        return Err(bad_input(anyhow::anyhow!(
                            "{} and {} have different numbers of receptacles",
                            source_name(&args.scene),
                            source_name(path)
                        )));
                    }
                    SceneDrawing::arranged(&initial, &scene, &title)
                }
                (None, Some(known)) if scene.key_style() == KeyStyle::Numbered => {
                    SceneDrawing::of(knowledge, &known, &title)
                }
                (None, _) => SceneDrawing::of_named(&scene, &title),
            }
        }
        Some(g) => {
            let scene = read_scene(&args.scene)?;
            let goal = read_scene(g)?;
            if scene_edit_distance(&scene, &goal).is_none() {
                return Err(bad_input(anyhow::anyhow!(
                    "{} and {} hold different objects or numbers of containers",
                    source_name(&args.scene),
                    source_name(g)
                )));
            }
            let initial = match &args.initial {
                Some(p) => read_scene(p)?,
                None => Scene::new(
                    vec![Vec::new(); scene.num_containers()],
                    scene.objects().to_vec(),
                )
                .map_err(bad_input)?,
            };
            let sed = scene_edit_distance(&scene, &goal).unwrap_or(0);
            SceneDrawing::prediction(
                knowledge,
                &initial,
                &scene,
                &goal,
                &format!("{title} (SED to goal {sed})"),
            )
        }
    };
    let ext = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    match ext.as_deref() {
        Some("svg") => save_svg(&drawing, &args.out)?,
        Some("png") => save_png(&drawing, &args.out)?,
        _ => {
            return Err(bad_input(anyhow::anyhow!(
                "--out {}: the picture must end in .svg or .png",
                args.out.display()
            )))
        }
    }
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
