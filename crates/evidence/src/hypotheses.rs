//! Rules as hypotheses. For each receptacle, every fact its placed objects have (a
//! word or label of their names, a property value) is a candidate rule, scored by how well it separates that receptacle's objects from the other
//! receptacles': `support · coverage · (1 − leak)`, where coverage is the share of
//! its objects with the fact, leak the largest share of another receptacle's objects
//! with it, and support `n / (n + 1)` for `n` examples (one example explains less
//! than four). A table object then scores each receptacle, per kind of fact, by the
//! strongest rule it fits, less (for properties) the strongest rule it contradicts
//! with another value of the same property. An empty receptacle is scored by its
//! name's purpose ("compost bin": spoiled things).
//!
//! The hypotheses see only names and which object is where.

use consor_knowledge::open::Description;
use consor_knowledge::properties::{
    folded_words, is_size_label, Property, PropertyLexicon, PropertyValue,
};
use std::collections::HashMap;

/// One fact about a name that a rule can be made of.
#[derive(Debug, Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Fact {
    /// A content word of the name (folded: "mugs" → "mug") or a label ("size 2T").
    Word(String),
    /// A property value ("weight = heavy").
    Property(Property, &'static str),
}

impl Fact {
    /// The rule in words a person would use.
    pub fn describe(&self) -> String {
        match self {
            Fact::Word(w) if is_size_label(w) => {
                format!("{w} things")
            }
            Fact::Word(w) => format!("things that say \u{201c}{w}\u{201d}"),
            Fact::Property(p, v) => p.describe(v),
        }
    }
}

/// Words that say nothing of what a thing is or is like.
const STOP_WORDS: &[&str] = &[
    "the", "and", "with", "for", "set", "of", "a", "an", "in", "on", "to", "or", "from", "one",
    "two", "new", "old", "my", "our", "your", "her", "his", "their", "some",
];

/// Words of a receptacle's name that say what it is, not what it holds.
const RECEPTACLE_WORDS: &[&str] = &[
    "bin",
    "box",
    "basket",
    "shelf",
    "drawer",
    "tray",
    "bag",
    "cabinet",
    "container",
    "crate",
    "jar",
    "tin",
    "tote",
    "bucket",
    "rack",
    "caddy",
    "hook",
    "cupboard",
    "closet",
    "chest",
    "cubby",
    "pail",
    "can",
    "case",
    "pouch",
    "organizer",
    "holder",
    "top",
    "bottom",
    "middle",
    "upper",
    "lower",
    "left",
    "right",
    "front",
    "back",
    "side",
    "door",
    "wall",
    "floor",
    "storage",
    "area",
    "spot",
    "station",
    "compartment",
    "locker",
    "stand",
    "table",
    "counter",
    "cart",
    "pot",
    "bowl",
    "cup",
];

/// What an empty receptacle's name says it is for: the lexicon's purposes, less those
/// read off words that only say what kind of place it is (a "counter", a "bottom
/// shelf", a "floor"): a place is not a purpose.
fn stated_purposes(lexicon: &PropertyLexicon, name: &str) -> Vec<PropertyValue> {
    lexicon
        .receptacle_purposes(name)
        .into_iter()
        .filter(|p| !p.cue.split(' ').all(|w| RECEPTACLE_WORDS.contains(&w)))
        .collect()
}

/// The facts of one name, each with its confidence.
pub fn facts(d: &Description) -> Vec<(Fact, f64)> {
    let mut out: Vec<(Fact, f64)> = Vec::new();
    let mut words = folded_words(&d.name);
    // The head noun (the last word of letters) says what the thing is, which the
    // embedding and WordNet already weigh; the other words say what it is like.
    if let Some(head) = words
        .iter()
        .rposition(|w| w.chars().all(char::is_alphabetic))
    {
        words.remove(head);
    }
    for w in words {
        let content = w.chars().count() >= 3 || w.chars().any(|c| c.is_ascii_digit());
        if content && !STOP_WORDS.contains(&w.as_str()) {
            out.push((Fact::Word(w), 1.0));
        }
    }
    out.extend(d.labels.iter().map(|l| (Fact::Word(l.clone()), 1.0)));
    out.extend(
        d.properties
            .iter()
            .map(|v| (Fact::Property(v.property, v.value), v.confidence)),
    );
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out.dedup_by(|a, b| a.0 == b.0);
    out
}

/// Which kind of fact a rule is made of: each has its own feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Family {
    /// Words and labels of the names.
    Word,
    /// Property values other than the kind of thing.
    Property,
    /// The kind of thing ([`Property::Kind`] and its [`Property::Department`]).
    Kind,
}

impl Fact {
    /// Whether it is the kind of thing a name is ([`Property::Kind`] or its
    /// [`Property::Department`]).
    pub fn is_kind(&self) -> bool {
        matches!(
            self,
            Fact::Property(Property::Kind | Property::Group | Property::Department, _)
        )
    }

    /// Its family.
    pub fn family(&self) -> Family {
        match self {
            Fact::Word(_) => Family::Word,
            Fact::Property(Property::Kind | Property::Group | Property::Department, _) => {
                Family::Kind
            }
            Fact::Property(..) => Family::Property,
        }
    }
}

/// One receptacle's candidate rules with their strength (only those above zero).
#[derive(Debug, Clone, Default)]
pub struct Hypotheses {
    /// Fact → strength in (0, 1].
    pub rules: HashMap<Fact, f64>,
    /// The strongest rule of each property: (property, value, strength).
    by_property: Vec<(Property, &'static str, f64)>,
    /// Facts the receptacle's name states as its purpose, when it holds nothing.
    pub purposes: Vec<PropertyValue>,
    /// Words of an empty receptacle's name that name what it holds.
    pub purpose_words: Vec<String>,
}

/// A rule's strength: `support · coverage · (1 − leak)`.
fn strength(with: usize, n: usize, leak: f64) -> f64 {
    if n == 0 {
        return 0.0;
    }
    let n = n as f64;
    (n / (n + 1.0)) * (with as f64 / n) * (1.0 - leak)
}

/// Every receptacle's hypotheses, given each receptacle's placed objects' facts.
pub fn hypotheses(placed: &[Vec<&[(Fact, f64)]>], names: &[&str]) -> Vec<Hypotheses> {
    // Per receptacle, how many of its objects have each fact.
    let counts: Vec<HashMap<&Fact, usize>> = placed
        .iter()
        .map(|objects| {
            let mut c: HashMap<&Fact, usize> = HashMap::new();
            for o in objects {
                for (f, _) in o.iter() {
                    *c.entry(f).or_default() += 1;
                }
            }
            c
        })
        .collect();
    let lexicon = PropertyLexicon::builtin();
    placed
        .iter()
        .enumerate()
        .map(|(i, objects)| {
            if objects.is_empty() {
                return Hypotheses {
                    purposes: stated_purposes(lexicon, names[i]),
                    purpose_words: folded_words(names[i])
                        .into_iter()
                        .filter(|w| w.chars().count() >= 3)
                        .filter(|w| !RECEPTACLE_WORDS.contains(&w.as_str()))
                        .filter(|w| !STOP_WORDS.contains(&w.as_str()))
                        .filter(|w| !w.chars().all(|c| c.is_ascii_digit()))
                        .collect(),
                    ..Hypotheses::default()
                };
            }
            let mut rules = HashMap::new();
            for (fact, &with) in &counts[i] {
                let leak = placed
                    .iter()
                    .enumerate()
                    .filter(|(j, other)| *j != i && !other.is_empty())
                    .map(|(j, other)| {
                        counts[j].get(fact).copied().unwrap_or(0) as f64 / other.len() as f64
                    })
                    .fold(0.0, f64::max);
                // A property value some other receptacle's examples have too explains
                // nothing: the embedding already weighs likeness.
                let clean = leak == 0.0 || !matches!(fact, Fact::Property(..));
                // One example of a kind says as much as several: there are few kinds,
                // and a shelf holding one drink is the drinks shelf.
                let s = match (clean, fact.is_kind()) {
                    (false, _) => 0.0,
                    (true, true) => with as f64 / objects.len() as f64 * (1.0 - leak),
                    (true, false) => strength(with, objects.len(), leak),
                };
                if s > 0.0 {
                    rules.insert((*fact).clone(), s);
                }
            }
            let mut by_property: Vec<(Property, &'static str, f64)> = Vec::new();
            for (fact, &s) in &rules {
                if let Fact::Property(p, v) = fact {
                    match by_property.iter_mut().find(|x| x.0 == *p) {
                        // Ties go to the first value in order: the map's order is random.
                        Some(x) if x.2 < s || (x.2 == s && *v < x.1) => *x = (*p, *v, s),
                        Some(_) => {}
                        None => by_property.push((*p, *v, s)),
                    }
                }
            }
            Hypotheses {
                rules,
                by_property,
                ..Hypotheses::default()
            }
        })
        .collect()
}

/// How well an object with `facts` fits a receptacle's rules of `family`: the
/// strongest rule it fits times its confidence in the fact, less (for properties) the
/// strongest rule it contradicts.
pub fn fit(h: &Hypotheses, facts: &[(Fact, f64)], family: Family) -> f64 {
    let fits = facts
        .iter()
        .filter(|(f, _)| f.family() == family)
        .filter_map(|(f, c)| h.rules.get(f).map(|s| s * c))
        .fold(0.0, f64::max);
    // A finer kind that differs does not contradict a coarser one that fits: canned
    // soup fits a pantry shelf of pasta.
    if family == Family::Word || family == Family::Kind && fits > 0.0 {
        return fits;
    }
    let contradicts = facts
        .iter()
        .filter(|(f, _)| f.family() == family)
        .filter_map(|(f, c)| match f {
            Fact::Property(p, v) => h
                .by_property
                .iter()
                .find(|(q, w, _)| q == p && w != v)
                .map(|(_, _, s)| s * c),
            _ => None,
        })
        .fold(0.0, f64::max);
    fits - contradicts
}

/// How well an object fits an empty receptacle's purpose: a property value its name
/// states (less one it contradicts), or a word they share.
pub fn fit_purpose(h: &Hypotheses, d: &Description, facts: &[(Fact, f64)]) -> f64 {
    let mut fits: f64 = 0.0;
    let mut contradicts: f64 = 0.0;
    for p in &h.purposes {
        for (f, c) in facts {
            if let Fact::Property(q, v) = f {
                if *q == p.property {
                    if *v == p.value {
                        fits = fits.max(p.confidence * c);
                    } else {
                        contradicts = contradicts.max(p.confidence * c);
                    }
                }
            }
        }
    }
    if !h.purpose_words.is_empty() {
        let words = folded_words(&d.name);
        if h.purpose_words.iter().any(|w| words.contains(w)) {
            fits = fits.max(0.8);
        }
    }
    fits - contradicts
}

/// The rule that best describes a receptacle, when one separates its objects
/// cleanly: the kind of thing all its examples are and no other receptacle's are (even
/// of one example), else a property value or a label shared by all of at least two
/// examples and by none elsewhere.
pub fn decisive(h: &Hypotheses, examples: usize) -> Option<Fact> {
    if examples == 0 {
        return None;
    }
    let perfect = examples as f64 / (examples as f64 + 1.0) - 1e-9;
    let mut clean: Vec<&Fact> = h
        .rules
        .iter()
        .filter(|(_, s)| **s >= perfect)
        .filter(|(f, _)| match f {
            Fact::Word(w) => is_size_label(w),
            _ => true,
        })
        .map(|(f, _)| f)
        .collect();
    clean.sort();
    if let Some(kind) = clean.iter().find(|f| f.is_kind()) {
        return Some((*kind).clone());
    }
    if examples < 2 {
        return None;
    }
    clean.first().map(|f| (*f).clone())
}

/// The purpose an empty receptacle's name states, in words.
pub fn purpose(h: &Hypotheses) -> Option<String> {
    h.purposes
        .iter()
        .find(|p| p.source == consor_knowledge::properties::Source::Purpose)
        .or(h.purposes.first())
        .map(|p| format!("{} (by its name)", p.describe()))
}
