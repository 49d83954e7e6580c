//! A rule for each receptacle: what its placed objects share that the other
//! receptacles' objects do not.
//!
//! An attribute rule (colour, lightness, warmth, material, size; see
//! [`crate::attributes`]) is taken when the placed objects of at least two
//! receptacles state values of that attribute, each receptacle's objects agree on
//! one value, no two receptacles share a value, and at least half of all placed
//! objects state one. Otherwise a receptacle's rule is its kind of thing: the most
//! specific WordNet hypernym its objects share and no other receptacle's objects all
//! fall under, else a word they all share, else the retail section of known objects
//! they share and no other receptacle's objects all fall in, else "things like …".
//! [`crate::EvidencePlacer`] then puts the kind of thing the examples share and no
//! other receptacle's do ([`crate::hypotheses::decisive`]) in its place.

use crate::attributes::{self, Dimension};
use consor_knowledge::open::Vocabulary;
use consor_knowledge::words::{content_words, lemma, TOO_GENERAL};
use consor_knowledge::KnowledgeError;
use consor_scene::NamedScene;
use serde::Serialize;

/// What one receptacle holds, inferred from its placed objects.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rule {
    /// The attribute the scene is sorted by, when it is sorted by one.
    #[serde(skip)]
    pub attribute: Option<(Dimension, &'static str)>,
    /// The rule in words, e.g. "dark-coloured things" or "kinds of spice (WordNet)".
    pub description: String,
    /// The fact of the names the rule is, when it is one (a kind, a property value, a
    /// label): what a placement's reason is checked against.
    #[serde(skip)]
    pub fact: Option<crate::hypotheses::Fact>,
    /// Whether it names the kind of thing the examples are (a WordNet hypernym or a
    /// kind of the lexicon), which a property only replaces when no kind separates.
    #[serde(skip)]
    pub kind_of_thing: bool,
}

/// The attribute the scene's placed objects are sorted by, and each receptacle's value
/// of it (`None` for receptacles whose objects state none, and for empty ones).
pub fn attribute_rule(scene: &NamedScene) -> Option<(Dimension, Vec<Option<&'static str>>)> {
    let placed: usize = scene.receptacles().iter().map(|r| r.objects.len()).sum();
    let mut best: Option<(usize, Dimension, Vec<Option<&'static str>>)> = None;
    'dimension: for d in Dimension::ALL {
        let mut values = Vec::with_capacity(scene.receptacles().len());
        let mut stated = 0usize;
        for r in scene.receptacles() {
            let known: Vec<&'static str> = r
                .objects
                .iter()
                .filter_map(|o| attributes::value(o, d))
                .collect();
            stated += known.len();
            match known.first() {
                None => values.push(None),
                Some(&v) if known.iter().all(|k| *k == v) => {
                    if values.contains(&Some(v)) {
                        continue 'dimension;
                    }
                    values.push(Some(v));
                }
                Some(_) => continue 'dimension,
            }
        }
        let with_value = values.iter().filter(|v| v.is_some()).count();
        if with_value < 2 || 2 * stated < placed {
            continue;
        }
        if best.as_ref().is_none_or(|(s, _, _)| stated > *s) {
            best = Some((stated, d, values));
        }
    }
    best.map(|(_, d, v)| (d, v))
}

/// Each receptacle's rule (`None` for an empty receptacle).
pub fn rules(
    vocabulary: &Vocabulary,
    scene: &NamedScene,
) -> Result<Vec<Option<Rule>>, KnowledgeError> {
    if let Some((d, values)) = attribute_rule(scene) {
        let kinds = kind_rules(vocabulary, scene)?;
        return Ok(values
            .into_iter()
            .zip(kinds)
            .map(|(v, kind)| match v {
                Some(v) => Some(Rule {
                    attribute: Some((d, v)),
                    description: d.describe(v),
                    fact: None,
                    kind_of_thing: false,
                }),
                None => kind,
            })
            .collect());
    }
    kind_rules(vocabulary, scene)
}

/// Each receptacle's retail path prefix shared by all its objects, and whether every
/// object of it is a known object (its section is the knowledge's own, not inferred);
/// `described` holds the receptacles' objects in scene order.
fn shop_sections(
    scene: &NamedScene,
    described: &[consor_knowledge::open::Description],
) -> (Vec<Vec<String>>, Vec<bool>) {
    let mut described = described.iter();
    scene
        .receptacles()
        .iter()
        .map(|r| {
            let own: Vec<&consor_knowledge::open::Description> =
                r.objects.iter().filter_map(|_| described.next()).collect();
            let (section, known) = consor_knowledge::open::shared_section(&own);
            (section.to_vec(), known)
        })
        .unzip()
}

/// Each receptacle's kind of thing, by contrast with the other receptacles.
fn kind_rules(
    vocabulary: &Vocabulary,
    scene: &NamedScene,
) -> Result<Vec<Option<Rule>>, KnowledgeError> {
    let names: Vec<&str> = scene
        .receptacles()
        .iter()
        .flat_map(|r| r.objects.iter().map(String::as_str))
        .collect();
    let described = vocabulary.describe(&names)?;
    let (shelves, known) = shop_sections(scene, &described);
    let mut paths = described
        .iter()
        .map(|d| d.sense.as_ref().map(|s| &s.hypernym_path));
    let per_receptacle: Vec<Vec<Option<&Vec<String>>>> = scene
        .receptacles()
        .iter()
        .map(|r| r.objects.iter().map(|_| paths.next().flatten()).collect())
        .collect();
    // The synsets every object of a receptacle falls under (none when one has no sense).
    let common: Vec<Vec<&String>> = per_receptacle
        .iter()
        .map(|ps| match ps.first() {
            Some(Some(first)) if ps.iter().all(Option::is_some) => first
                .iter()
                .filter(|s| ps[1..].iter().all(|p| p.is_some_and(|p| p.contains(s))))
                .filter(|s| !TOO_GENERAL.contains(&s.as_str()))
                .collect(),
            _ => Vec::new(),
        })
        .collect();
    Ok(scene
        .receptacles()
        .iter()
        .enumerate()
        .map(|(i, r)| {
            if r.objects.is_empty() {
                return None;
            }
            let others_under = |s: &String| {
                common.iter().enumerate().any(|(j, c)| {
                    j != i && !scene.receptacles()[j].objects.is_empty() && c.contains(&s)
                })
            };
            if r.objects.len() > 1 {
                if let Some(s) = common[i].iter().find(|s| !others_under(s)) {
                    return Some(Rule {
                        attribute: None,
                        description: format!("kinds of {} (WordNet)", lemma(s)),
                        fact: None,
                        kind_of_thing: true,
                    });
                }
                let first = content_words(&r.objects[0]);
                if let Some(w) = first
                    .iter()
                    .find(|w| r.objects[1..].iter().all(|o| content_words(o).contains(w)))
                {
                    return Some(Rule {
                        attribute: None,
                        description: format!("things that say \u{201c}{w}\u{201d}"),
                        fact: None,
                        kind_of_thing: false,
                    });
                }
                let shelf = &shelves[i];
                // A section inferred from the nearest known objects is often wrong for
                // the name (rice read as fresh vegetables): only known objects' own
                // sections are shown.
                let distinct = !shelf.is_empty()
                    && known[i]
                    && shelves.iter().enumerate().all(|(j, other)| {
                        j == i
                            || scene.receptacles()[j].objects.is_empty()
                            || !other.starts_with(shelf)
                    });
                if distinct {
                    return Some(Rule {
                        attribute: None,
                        description: format!("the shop section {}", shelf.join(" > ")),
                        fact: None,
                        kind_of_thing: false,
                    });
                }
            }
            let shown: Vec<&str> = r.objects.iter().take(2).map(String::as_str).collect();
            Some(Rule {
                attribute: None,
                description: format!("things like {}", shown.join(" and ")),
                fact: None,
                kind_of_thing: false,
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(text: &str) -> NamedScene {
        consor_scene::parse_named_scene(text, "test").unwrap()
    }

    #[test]
    fn a_scene_sorted_by_lightness_has_a_lightness_rule_whatever_the_labels_say() {
        let s = scene(
            r#"{"scene": {"white laundry basket": ["black jeans", "navy sweater", "charcoal socks"],
                          "dark laundry basket": ["white t-shirt", "cream blouse"],
                          "table": ["white sock"]}}"#,
        );
        let (d, values) = attribute_rule(&s).unwrap();
        assert_eq!(d, Dimension::Lightness);
        assert_eq!(values, vec![Some("dark"), Some("light")]);
    }

    #[test]
    fn a_scene_sorted_by_kind_has_no_attribute_rule() {
        let s = scene(
            r#"{"scene": {"drawer": ["red fork", "blue spoon"], "shelf": ["red plate", "white bowl"],
                          "table": ["knife"]}}"#,
        );
        assert_eq!(attribute_rule(&s), None);
    }
}
