//! Empty receptacles whose name states a purpose: real homes have a compost pail, a
//! laundry bag, a box of things to repair. Copies of household scenes with one such
//! receptacle added and two table objects given the condition it is for ("rotten
//! pear", "broken mug"), the other answers unchanged, teach the fit that such a place
//! takes what fits its purpose better than the examples' rules do
//! (`consor fit-evidence`). Only one development file has receptacles like these, so
//! without the copies a fit that leaves it out never sees one.
//!
//! The conditions and names are the property lexicon's own marker and purpose words
//! (`data/property-lexicon.txt`), chosen by what the object is: food goes bad, other
//! things break or get dirty.

use consor_eval::household::Scenario;
use consor_knowledge::open::Vocabulary;
use consor_knowledge::properties::Property;
use consor_scene::{NamedScene, Receptacle};

use crate::ExperimentError;

/// Table objects of each copy given the purpose's condition.
pub const CONDITIONED: usize = 2;

/// A condition and the place for it: the marker put before an object's name and the
/// added receptacle's name.
struct Purpose {
    marker: &'static str,
    place: &'static str,
}

/// Food goes to compost when it is rotten.
const SPOILED: Purpose = Purpose {
    marker: "rotten",
    place: "compost pail",
};

/// The conditions of other things, taken in turn by scene.
const OTHER: [Purpose; 2] = [
    Purpose {
        marker: "broken",
        place: "repair box",
    },
    Purpose {
        marker: "dirty",
        place: "laundry bag",
    },
];

/// Each scenario with a purpose receptacle added after its own and [`CONDITIONED`]
/// table objects of its condition added to the table (the first ones, named with the
/// condition's marker), answered by that receptacle. Deterministic. A scenario
/// whose names the copy would repeat, or whose scene the limits refuse, gets no copy.
pub fn added(
    vocabulary: &Vocabulary,
    scenarios: &[Scenario],
) -> Result<(Vec<Scenario>, Vec<usize>), ExperimentError> {
    let chosen: Vec<Vec<&str>> = scenarios
        .iter()
        .map(|s| {
            s.scene
                .table()
                .iter()
                .take(CONDITIONED)
                .map(String::as_str)
                .collect()
        })
        .collect();
    // Every scene's chosen objects described at once.
    let all: Vec<&str> = chosen.iter().flatten().copied().collect();
    let mut described = vocabulary.describe(&all)?.into_iter();
    let mut out = Vec::new();
    let mut origins = Vec::new();
    for (i, (s, chosen)) in scenarios.iter().zip(&chosen).enumerate() {
        let described: Vec<_> = described.by_ref().take(chosen.len()).collect();
        let food = described.iter().all(|d| {
            d.properties
                .iter()
                .any(|p| p.property == Property::Department && matches!(p.value, "food" | "drinks"))
        });
        let purpose = if food {
            &SPOILED
        } else {
            &OTHER[i % OTHER.len()]
        };
        if let Some(copy) = with_purpose(s, purpose, chosen) {
            out.push(copy);
            origins.push(i);
        }
    }
    Ok((out, origins))
}

fn with_purpose(s: &Scenario, purpose: &Purpose, chosen: &[&str]) -> Option<Scenario> {
    let taken = |name: &str| {
        s.scene
            .receptacles()
            .iter()
            .any(|r| r.name.eq_ignore_ascii_case(name))
            || s.scene
                .objects()
                .iter()
                .any(|o| o.eq_ignore_ascii_case(name))
    };
    let names: Vec<String> = chosen
        .iter()
        .map(|o| format!("{} {o}", purpose.marker))
        .collect();
    if taken(purpose.place) || names.iter().any(|n| taken(n)) {
        return None;
    }
    let mut receptacles = s.scene.receptacles().to_vec();
    receptacles.push(Receptacle {
        name: purpose.place.to_string(),
        objects: Vec::new(),
    });
    let mut table = s.scene.table().to_vec();
    table.extend(names.iter().cloned());
    let scene = NamedScene::new(receptacles, table).ok()?;
    let mut answers = s.answers.clone();
    answers.extend(names.iter().map(|_| vec![purpose.place.to_string()]));
    Some(Scenario {
        id: format!("{} (+{})", s.id, purpose.place),
        scene,
        answers,
        ..s.clone()
    })
}
