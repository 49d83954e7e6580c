//! Empty receptacles that no rule uses: real rooms have more places than a person's
//! rule (furniture, a floor, a spare bin). Copies of household scenes with `n` plain
//! places added, the table and the answers unchanged, measure whether such a place
//! takes what the examples' rules already cover (`consor eval --distractors N`), and
//! teach the fit that it should not (`consor fit-evidence`).
//!
//! Two lists, with no name and no synonym in common: the fit learns from
//! [`FIT_NAMES`] and every figure is measured with [`EVALUATION_NAMES`], so a figure
//! says how the placement treats plain places it never saw named.

use consor_eval::household::Scenario;
use consor_scene::{NamedScene, Receptacle, SceneError};

/// The plain places `consor eval --distractors N` adds (the furniture list of issue
/// 37): never in the fit.
pub const EVALUATION_NAMES: [&str; 10] = [
    "sofa",
    "armchair",
    "floor",
    "bed",
    "kitchen counter",
    "side table",
    "windowsill",
    "ottoman",
    "bench",
    "dining table",
];

/// The plain places the fit's copies add: no name of [`EVALUATION_NAMES`] nor a
/// synonym of one (no couch, counter, table top or sill).
pub const FIT_NAMES: [&str; 12] = [
    "chair",
    "stool",
    "rug",
    "hallway",
    "desk",
    "rolling cart",
    "stairs",
    "doormat",
    "bin 3",
    "spare box",
    "empty crate",
    "porch",
];

/// Whether every scenario is a household scene with one answer per object and no
/// empty receptacle (Housekeep's houses have many empty receptacles and several
/// answers per object: they get no copies).
pub fn applies(scenarios: &[Scenario]) -> bool {
    scenarios.iter().all(|s| {
        s.scene.receptacles().iter().all(|r| !r.objects.is_empty())
            && s.answers.iter().all(|a| a.len() == 1)
    })
}

/// Each scenario with `n` empty receptacles added after its own, named from `names`
/// in turn (scene `i` starts at name `i · n`, skipping names the scene already has):
/// deterministic, no seed needed. The table and the answers are unchanged. An error
/// when a scene cannot take more receptacles (the scene limits).
pub fn added(
    scenarios: &[Scenario],
    n: usize,
    names: &[&str],
) -> Result<Vec<Scenario>, SceneError> {
    scenarios
        .iter()
        .enumerate()
        .map(|(i, s)| with_places(s, n, names, i * n))
        .collect()
}

fn with_places(
    s: &Scenario,
    n: usize,
    names: &[&str],
    start: usize,
) -> Result<Scenario, SceneError> {
    let mut receptacles = s.scene.receptacles().to_vec();
    let taken = |name: &str, receptacles: &[Receptacle]| {
        receptacles
            .iter()
            .any(|r| r.name.eq_ignore_ascii_case(name))
    };
    let mut added = 0;
    for k in 0..names.len() {
        if added == n {
            break;
        }
        let name = names[(start + k) % names.len()];
        if taken(name, &receptacles) {
            continue;
        }
        receptacles.push(Receptacle {
            name: name.to_string(),
            objects: Vec::new(),
        });
        added += 1;
    }
    let scene = NamedScene::new(receptacles, s.scene.table().to_vec())?;
    Ok(Scenario {
        id: format!("{} (+{added} plain places)", s.id),
        scene,
        ..s.clone()
    })
}

/// How many table objects went to an added receptacle (one at or after `originals[i]`
/// in scene `i`), of how many.
pub fn sent_to_added(originals: &[usize], placed: &[Vec<usize>]) -> (usize, usize) {
    originals
        .iter()
        .zip(placed)
        .fold((0, 0), |(sent, all), (&n, p)| {
            (sent + p.iter().filter(|&&r| r >= n).count(), all + p.len())
        })
}
