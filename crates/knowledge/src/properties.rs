//! What household things are *like*: size, weight, shape, material, condition,
//! storage, season, formality, frequency of use, fragility, safety, power source and
//! dietary facts, for any name, offline; and the labels a name carries ("size 2T",
//! "0-3 months", "decaf").
//!
//! Sources, in the order they are trusted: the name's own words that state a value
//! ("decaf", "muddy", "frozen"), the kinds of thing it names that have one
//! ("espresso" is caffeinated, "cast iron" heavy), and the WordNet hypernyms of its
//! sense (a "brie" is a cheese, so it keeps in the fridge). All three read the
//! hand-written lexicon `data/property-lexicon.txt`, whose header says how it was
//! made. A receptacle's name is read for its purpose too ("compost bin", "hamper").
//!
//! Written by hand: no crate maps household names to these properties.

use std::collections::HashMap;
use std::sync::OnceLock;

/// The shipped lexicon.
pub const BUILTIN_PROPERTY_LEXICON: &str = include_str!("../../../data/property-lexicon.txt");

/// A property a household may sort its things by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Property {
    /// Large or small.
    Size,
    /// Heavy or light.
    Weight,
    /// Long, short, round, square, flat or rolled.
    Shape,
    /// What it is made of.
    Material,
    /// Dark or light colour.
    Lightness,
    /// Dirty or clean.
    Cleanliness,
    /// Broken or working.
    Integrity,
    /// Worn out or new.
    Wear,
    /// Opened or sealed.
    Packaging,
    /// Wet or dry.
    Moisture,
    /// Spoiled or fresh.
    Freshness,
    /// Ripe or unripe.
    Ripeness,
    /// Charged or low on battery.
    Charge,
    /// Kept frozen, refrigerated or at room temperature.
    Storage,
    /// The season it belongs to.
    Season,
    /// Formal (special occasion) or casual (everyday).
    Formality,
    /// Used daily or only now and then.
    Frequency,
    /// Fragile or sturdy.
    Fragility,
    /// Sharp or blunt.
    Sharpness,
    /// Toxic or not.
    Toxicity,
    /// A prescription or an over-the-counter medicine.
    Medicine,
    /// Plug-in, rechargeable, battery, fuel or manual.
    Power,
    /// Caffeinated or caffeine-free.
    Caffeine,
    /// Vegan or an animal product.
    Diet,
    /// Contains gluten or gluten-free.
    Gluten,
    /// Alcoholic or not.
    Alcohol,
    /// Sugary or sugar-free.
    Sugar,
    /// Disposable or reusable.
    Disposability,
    /// Fiction or non-fiction.
    Genre,
    /// A real or a mythical creature.
    Reality,
    /// What sort of household thing it is, as a cupboard is sorted: drinks, snacks,
    /// fruit, cleaning supplies, dishes, toys, …
    Kind,
    /// The group its [`Property::Kind`] belongs to: pantry food (canned food, soup,
    /// spices, …), or the kind itself ([`group`]).
    Group,
    /// The coarser department its [`Property::Group`] belongs to: food (fruit, snacks,
    /// pantry food, …), tableware and kitchenware (dishes, cutlery, cookware, kitchen
    /// tools), or the group itself ([`department`]).
    Department,
}

impl Property {
    /// Every property, in display order.
    pub const ALL: [Property; 33] = [
        Property::Size,
        Property::Weight,
        Property::Shape,
        Property::Material,
        Property::Lightness,
        Property::Cleanliness,
        Property::Integrity,
        Property::Wear,
        Property::Packaging,
        Property::Moisture,
        Property::Freshness,
        Property::Ripeness,
        Property::Charge,
        Property::Storage,
        Property::Season,
        Property::Formality,
        Property::Frequency,
        Property::Fragility,
        Property::Sharpness,
        Property::Toxicity,
        Property::Medicine,
        Property::Power,
        Property::Caffeine,
        Property::Diet,
        Property::Gluten,
        Property::Alcohol,
        Property::Sugar,
        Property::Disposability,
        Property::Genre,
        Property::Reality,
        Property::Kind,
        Property::Group,
        Property::Department,
    ];

    /// The property's name in the lexicon and in JSON.
    pub fn key(self) -> &'static str {
        match self {
            Property::Size => "size",
            Property::Weight => "weight",
            Property::Shape => "shape",
            Property::Material => "material",
            Property::Lightness => "lightness",
            Property::Cleanliness => "cleanliness",
            Property::Integrity => "integrity",
            Property::Wear => "wear",
            Property::Packaging => "packaging",
            Property::Moisture => "moisture",
            Property::Freshness => "freshness",
            Property::Ripeness => "ripeness",
            Property::Charge => "charge",
            Property::Storage => "storage",
            Property::Season => "season",
            Property::Formality => "formality",
            Property::Frequency => "frequency",
            Property::Fragility => "fragility",
            Property::Sharpness => "sharpness",
            Property::Toxicity => "toxicity",
            Property::Medicine => "medicine",
            Property::Power => "power",
            Property::Caffeine => "caffeine",
            Property::Diet => "diet",
            Property::Gluten => "gluten",
            Property::Alcohol => "alcohol",
            Property::Sugar => "sugar",
            Property::Disposability => "disposability",
            Property::Genre => "genre",
            Property::Reality => "reality",
            Property::Kind => "kind",
            Property::Group => "group",
            Property::Department => "department",
        }
    }

    /// The property named `key`.
    pub fn from_key(key: &str) -> Option<Property> {
        Property::ALL.into_iter().find(|p| p.key() == key)
    }

    /// How things of `value` are said: "heavy things", "things kept frozen".
    pub fn describe(self, value: &str) -> String {
        match self {
            Property::Material => format!("things made of {value}"),
            Property::Lightness => format!("{value}-coloured things"),
            Property::Storage => format!("things kept {value}"),
            Property::Season => format!("{value} things"),
            Property::Frequency if value == "daily" => "things used every day".into(),
            Property::Frequency => "things used now and then".into(),
            Property::Shape => format!("{value} things"),
            Property::Medicine => format!("{value} medicines"),
            Property::Power => format!("{value} things"),
            Property::Charge => format!("things {value}"),
            Property::Diet if value == "animal product" => "animal products".into(),
            Property::Gluten => format!("{value} foods"),
            Property::Reality => format!("{value} creatures"),
            // Its values are said as a person names the group ("drinks", "fruit").
            Property::Kind | Property::Group | Property::Department => value.to_string(),
            _ => format!("{value} things"),
        }
    }
}

/// Last words that say what form or package a product comes in, or what holds or
/// serves it, not another thing: a kind read off the words before them stands
/// ("seasoning mix", "fish oil capsules"; a "soap dispenser" goes with the soap).
const PRODUCT_FORMS: &[&str] = &[
    "holder",
    "dispenser",
    "rack",
    "stand",
    "caddy",
    "organizer",
    "organiser",
    "tray",
    "cover",
    "sleeve",
    "charger",
    "cleaner",
    "mix",
    "powder",
    "spray",
    "drop",
    "tablet",
    "pill",
    "capsule",
    "gummy",
    "wipe",
    "pod",
    "sheet",
    "pad",
    "bar",
    "stick",
    "cube",
    "flake",
    "chip",
    "slice",
    "piece",
    "bite",
    "paste",
    "oil",
    "liquid",
    "gel",
    "refill",
    "pack",
    "set",
    "kit",
    "box",
    "bag",
    "can",
    "jar",
    "bottle",
    "tube",
    "tub",
    "roll",
    "pouch",
    "packet",
    "carton",
    "jug",
    "canister",
    "container",
    "case",
    "variety",
    "flavor",
    "flavour",
    "size",
    "brand",
    "chew",
    "lozenge",
    "softgel",
    "caplet",
    "blade",
    "collection",
    "bundle",
    "assortment",
    "fillet",
    "cutlet",
    "loin",
    "thigh",
    "drumstick",
    "patty",
    "chop",
    "mince",
    "nugget",
];

/// Modifiers that say what a thing is whatever its head noun: a "toy dinosaur" is a
/// toy, a "plush unicorn" a stuffed animal.
const KIND_MODIFIERS: &[&str] = &["toy", "plush", "stuffed"];

/// Words after which the rest of a name says what the thing is for or has, not what
/// it is ("shampoo for dry hair").
const PREPOSITIONS: &[&str] = &["for", "with", "of", "in", "from", "to", "on", "without"];

/// Whether a kind's phrase `cue` is a modifier of the name's head noun, which names
/// another thing ("baseball cap", "coffee table"): the phrase ends before the last
/// word, the last word is a word of letters and no form or package, no preposition
/// comes between, and the phrase is no modifier that says what the thing is ("toy"). The name's WordNet sense then says what it is.
fn names_a_modifier(cue: &str, words: &[String]) -> bool {
    let n = cue.split(' ').count();
    let Some(end) = (n..=words.len())
        .rev()
        .find(|&e| words[e - n..e].join(" ") == cue)
    else {
        return false;
    };
    let last = &words[words.len() - 1];
    end < words.len()
        && !KIND_MODIFIERS.contains(&cue)
        && last.chars().all(char::is_alphabetic)
        && !PRODUCT_FORMS.contains(&last.as_str())
        && !words[end..]
            .iter()
            .any(|w| PREPOSITIONS.contains(&w.as_str()))
}

/// The group a [`Property::Kind`] value belongs to: the kinds a pantry holds are
/// pantry food, dental care and hair care are toiletries, stuffed animals are toys, and
/// so on (the lexicon's finer kinds); every other kind is its own group.
pub fn group(kind: &'static str) -> &'static str {
    match kind {
        "canned food"
        | "pasta, rice and grains"
        | "breakfast cereal"
        | "baking supplies"
        | "spices"
        | "condiments and sauces"
        | "spreads"
        | "soup"
        | "coffee and tea" => "pantry food",
        "dental care" | "hair care" | "skin care" | "makeup" | "shaving supplies" => "toiletries",
        "laundry supplies" => "cleaning supplies",
        "stuffed animals" | "building toys" | "games" | "puzzles" => "toys",
        "baking tools" | "bar tools" | "grilling tools" | "coffee and tea gear" => "kitchen tools",
        "medicine" | "first aid" | "vitamins and supplements" => "medicine and first aid",
        "art supplies" | "sewing and knitting supplies" => "arts and crafts",
        "tools" | "hardware" => "tools and hardware",
        "sports equipment" | "camping gear" | "fishing gear" => "sports and outdoors",
        "batteries" | "electronics accessories" | "light bulbs" => "electronics",
        "candles" | "holiday decorations" => "home decor",
        "snacks" | "sweets" => "snacks and sweets",
        other => other,
    }
}

/// The department a [`Property::Group`] value belongs to: the groups a shop or a
/// cabinet puts together when it does not sort by the finer ones.
pub fn department(group: &'static str) -> &'static str {
    match group {
        "fruit"
        | "vegetables"
        | "dairy"
        | "bread and baked goods"
        | "pantry food"
        | "meat and fish"
        | "snacks and sweets" => "food",
        "dishes" | "cutlery" | "cookware" | "kitchen tools" | "food storage"
        | "small appliances" => "tableware and kitchenware",
        other => other,
    }
}

/// Where an inferred value comes from, most trusted first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Source {
    /// A receptacle's name says what it is for ("compost bin").
    Purpose,
    /// A word of the name states the value ("decaf", "dirty").
    Marker,
    /// The name names a kind of thing that has the value ("espresso").
    Kind,
    /// A WordNet hypernym of the name's sense has it.
    WordNet,
}

impl Source {
    /// How the source is said in output.
    pub fn key(self) -> &'static str {
        match self {
            Source::Purpose => "the receptacle's purpose",
            Source::Marker => "the name's words",
            Source::Kind => "the kind of thing",
            Source::WordNet => "WordNet",
        }
    }

    /// The confidence of a value from this source, set by hand before any measurement
    /// (the hand-labelled names found 95.6 % of all values right; per source it was not
    /// measured).
    pub fn confidence(self) -> f64 {
        match self {
            Source::Purpose | Source::Marker => 0.9,
            Source::Kind => 0.85,
            Source::WordNet => 0.7,
        }
    }
}

/// One inferred property value.
#[derive(Debug, Clone, PartialEq)]
pub struct PropertyValue {
    /// The property.
    pub property: Property,
    /// Its value, e.g. "heavy".
    pub value: &'static str,
    /// How likely the value is right.
    pub confidence: f64,
    /// Where it comes from.
    pub source: Source,
    /// The words or synset that decided it.
    pub cue: String,
}

impl PropertyValue {
    /// The value in words: "heavy things".
    pub fn describe(&self) -> String {
        self.property.describe(self.value)
    }
}

struct Phrase {
    entry: usize,
    words: Vec<String>,
    source: Source,
}

struct Entry {
    property: Property,
    value: &'static str,
}

/// The property lexicon, indexed by each phrase's first word and by synset.
pub struct PropertyLexicon {
    entries: Vec<Entry>,
    by_first_word: HashMap<String, Vec<Phrase>>,
    by_synset: HashMap<&'static str, Vec<usize>>,
}

impl std::fmt::Debug for PropertyLexicon {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PropertyLexicon({} entries)", self.entries.len())
    }
}

/// A lexicon line that cannot be read.
#[derive(Debug, thiserror::Error)]
#[error("property lexicon line {line}: {problem}")]
pub struct LexiconError {
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub problem: String,
}

/// A word folded for matching: lower case, a plural's `s` dropped.
fn fold(word: &str) -> String {
    let w = word.to_lowercase();
    let n = w.chars().count();
    if n > 4 && w.ends_with("ies") {
        return format!("{}y", &w[..w.len() - 3]);
    }
    if n > 4 && (w.ends_with("ches") || w.ends_with("shes") || w.ends_with("xes")) {
        return w[..w.len() - 2].to_string();
    }
    if n > 3 && w.ends_with('s') && !w.ends_with("ss") && !w.ends_with("us") && !w.ends_with("is") {
        return w[..w.len() - 1].to_string();
    }
    w
}

/// Fewest letters of a word read as a misspelling of a phrase word: shorter words are
/// one edit from too many others ("pear", "peas", "pears").
const MIN_RESPELLED: usize = 7;

/// The folded words of a name: its runs of letters, digits, `%` and `'`.
pub fn folded_words(name: &str) -> Vec<String> {
    name.split(|c: char| !(c.is_alphanumeric() || c == '%' || c == '\''))
        .map(|w| w.trim_matches('\''))
        .filter(|w| !w.is_empty())
        .map(fold)
        .collect()
}

impl PropertyLexicon {
    /// The shipped lexicon (read once).
    pub fn builtin() -> &'static PropertyLexicon {
        static LEXICON: OnceLock<PropertyLexicon> = OnceLock::new();
        LEXICON.get_or_init(|| {
            PropertyLexicon::from_text(BUILTIN_PROPERTY_LEXICON)
                .expect("the shipped property lexicon is checked by its tests")
        })
    }

    /// Reads a lexicon in the format its header describes.
    pub fn from_text(text: &'static str) -> Result<PropertyLexicon, LexiconError> {
        let mut lexicon = PropertyLexicon {
            entries: Vec::new(),
            by_first_word: HashMap::new(),
            by_synset: HashMap::new(),
        };
        for (i, line) in text.lines().enumerate() {
            let bad = |problem: String| LexiconError {
                line: i + 1,
                problem,
            };
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            if let Some(head) = line.strip_prefix("= ") {
                let (key, value) = head
                    .split_once(' ')
                    .ok_or_else(|| bad("an entry needs a property and a value".into()))?;
                let property = Property::from_key(key)
                    .ok_or_else(|| bad(format!("unknown property '{key}'")))?;
                lexicon.entries.push(Entry {
                    property,
                    value: value.trim(),
                });
                continue;
            }
            let (kind, phrases) = line.split_once(':').ok_or_else(|| {
                bad("expected 'marker:', 'kind:', 'synset:' or 'purpose:'".into())
            })?;
            let entry = lexicon
                .entries
                .len()
                .checked_sub(1)
                .ok_or_else(|| bad("a phrase list before any entry".into()))?;
            let source = match kind {
                "marker" => Source::Marker,
                "kind" => Source::Kind,
                "purpose" => Source::Purpose,
                "synset" => {
                    for s in phrases.split(',').map(str::trim).filter(|s| !s.is_empty()) {
                        lexicon.by_synset.entry(s).or_default().push(entry);
                    }
                    continue;
                }
                other => return Err(bad(format!("unknown list '{other}'"))),
            };
            for p in phrases.split(',') {
                let words = folded_words(p);
                if let Some(first) = words.first() {
                    lexicon
                        .by_first_word
                        .entry(first.clone())
                        .or_default()
                        .push(Phrase {
                            entry,
                            words,
                            source,
                        });
                }
            }
        }
        Ok(lexicon)
    }

    /// The phrase word `word` is one edit (a letter added, dropped, changed or two
    /// swapped) away from, when `word` begins no phrase, both have at least
    /// [`MIN_RESPELLED`] letters, and exactly one such word exists.
    fn respelled(&self, word: &str) -> Option<String> {
        if word.chars().count() < MIN_RESPELLED || self.by_first_word.contains_key(word) {
            return None;
        }
        let n = word.chars().count();
        // One edit changes the length by at most one: only those words are compared.
        let mut near = self
            .by_first_word
            .keys()
            .filter(|k| {
                let m = k.chars().count();
                m >= MIN_RESPELLED && m.abs_diff(n) <= 1
            })
            .filter(|k| strsim::damerau_levenshtein(word, k) == 1);
        match (near.next(), near.next()) {
            (Some(only), None) => Some(only.clone()),
            _ => None,
        }
    }

    /// Every phrase of `sources` found in `words`: (entry, source, length, end).
    fn matches(&self, words: &[String], sources: &[Source]) -> Vec<(usize, Source, usize, usize)> {
        let mut found = Vec::new();
        for start in 0..words.len() {
            let Some(phrases) = self.by_first_word.get(&words[start]) else {
                continue;
            };
            for p in phrases {
                let end = start + p.words.len();
                if sources.contains(&p.source)
                    && end <= words.len()
                    && words[start..end] == p.words[..]
                {
                    found.push((p.entry, p.source, p.words.len(), end));
                }
            }
        }
        found
    }

    /// The values found in `words` from `sources`, one per property: the most trusted
    /// source first, then the longest phrase, then the earliest (for [`Property::Kind`]:
    /// the phrase that ends last, its head noun, then the longest): a modifier names a
    /// more specific kind than the head noun it modifies ("chamomile tea" is
    /// caffeine-free though tea is not).
    fn best_by_property(&self, words: &[String], sources: &[Source]) -> Vec<PropertyValue> {
        let mut best: HashMap<Property, (Source, usize, usize, usize)> = HashMap::new();
        for (entry, source, len, end) in self.matches(words, sources) {
            let property = self.entries[entry].property;
            let better = match best.get(&property) {
                None => true,
                // What a thing is, is said by its head noun, the last word: "orange
                // juice" is a drink.
                Some(&(s, l, e, _)) if property == Property::Kind => {
                    (std::cmp::Reverse(source), end, len) > (std::cmp::Reverse(s), e, l)
                }
                Some(&(s, l, e, _)) => {
                    (std::cmp::Reverse(source), len, std::cmp::Reverse(end))
                        > (std::cmp::Reverse(s), l, std::cmp::Reverse(e))
                }
            };
            if better {
                best.insert(property, (source, len, end, entry));
            }
        }
        let mut out: Vec<PropertyValue> = best
            .into_iter()
            .map(|(property, (source, len, end, entry))| PropertyValue {
                property,
                value: self.entries[entry].value,
                confidence: source.confidence(),
                source,
                cue: words[end - len..end].join(" "),
            })
            .collect();
        out.sort_by_key(|v| v.property);
        out
    }

    /// What an object's name says it is like, and what its WordNet hypernyms
    /// (`hypernym_path`, most specific first) add for the properties its words leave
    /// open. One value per property, in [`Property::ALL`] order.
    pub fn object_properties(&self, name: &str, hypernym_path: &[String]) -> Vec<PropertyValue> {
        let mut words = folded_words(name);
        // A name WordNet cannot read may be misspelled ("mayonaise"): its words that no
        // phrase begins with are read as the one phrase word a single edit away.
        if hypernym_path.is_empty() {
            for w in words.iter_mut() {
                if let Some(corrected) = self.respelled(w) {
                    *w = corrected;
                }
            }
        }
        let mut out = self.best_by_property(&words, &[Source::Marker, Source::Kind]);
        if !hypernym_path.is_empty() {
            out.retain(|v| v.property != Property::Kind || !names_a_modifier(&v.cue, &words));
        }
        for synset in hypernym_path {
            let Some(entries) = self.by_synset.get(synset.as_str()) else {
                continue;
            };
            for &e in entries {
                let property = self.entries[e].property;
                if out.iter().all(|v| v.property != property) {
                    out.push(PropertyValue {
                        property,
                        value: self.entries[e].value,
                        confidence: Source::WordNet.confidence(),
                        source: Source::WordNet,
                        cue: synset.clone(),
                    });
                }
            }
        }
        if let Some(kind) = out.iter().find(|v| v.property == Property::Kind).cloned() {
            let group = group(kind.value);
            for (property, value) in [
                (Property::Group, group),
                (Property::Department, department(group)),
            ] {
                out.push(PropertyValue {
                    property,
                    value,
                    ..kind.clone()
                });
            }
        }
        out.sort_by_key(|v| v.property);
        out
    }

    /// What a receptacle's name says it is for: the values its purpose words name
    /// ("dirty laundry hamper" → dirty things). Marker words are not read: a "light
    /// blue crate" is not for light things.
    pub fn receptacle_purposes(&self, name: &str) -> Vec<PropertyValue> {
        self.best_by_property(&folded_words(name), &[Source::Purpose])
    }
}

/// The labels a name carries that a household may sort by: clothing sizes ("size
/// 2T", "size 0-3 months", "size XL", "size 8"), inch and metric sizes, and the
/// words decaf, paperback, hardcover, long-handled and the like as they stand. Each
/// label is said the way a person would.
pub fn labels(name: &str) -> Vec<String> {
    let lower = name.to_lowercase();
    let tokens: Vec<&str> = lower
        .split(|c: char| !(c.is_alphanumeric() || c == '/' || c == '-' || c == '.'))
        .filter(|t| !t.is_empty())
        .collect();
    let mut out = Vec::new();
    let mut push = |l: String| {
        if !out.contains(&l) {
            out.push(l);
        }
    };
    for (i, t) in tokens.iter().enumerate() {
        let next = tokens.get(i + 1).copied().unwrap_or("");
        let t = t.trim_matches(|c| c == '-' || c == '.');
        if let Some(n) = t.strip_suffix('t').filter(|n| is_number(n)) {
            push(format!("size {n}T"));
        } else if let Some(range) = months(t, next) {
            push(format!("size {range} months"));
        } else if t == "size" && !next.is_empty() {
            let v = next.trim_matches(|c| c == '-' || c == '.');
            if let Some(n) = v.strip_suffix('t').filter(|n| is_number(n)) {
                push(format!("size {n}T"));
            } else if let Some(range) = months(v, tokens.get(i + 2).copied().unwrap_or("")) {
                push(format!("size {range} months"));
            } else {
                push(format!(
                    "size {}",
                    letter_size(v).unwrap_or(v).to_uppercase()
                ));
            }
        } else if let Some(s) = letter_size(t).filter(|_| t.len() >= 2) {
            push(format!("size {}", s.to_uppercase()));
        } else if t.ends_with("mm") && is_number(&t[..t.len() - 2]) || t == "metric" {
            push("metric".into());
        } else if t.contains('/') && t.split('/').all(is_number) || t == "sae" || t == "inch" {
            push("inch (SAE)".into());
        }
    }
    out
}

fn is_number(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_digit())
}

fn letter_size(t: &str) -> Option<&'static str> {
    match t {
        "xxs" => Some("xxs"),
        "xs" => Some("xs"),
        "s" | "small" => Some("s"),
        "m" | "medium" => Some("m"),
        "l" | "large" => Some("l"),
        "xl" => Some("xl"),
        "xxl" | "2xl" => Some("xxl"),
        "xxxl" | "3xl" => Some("xxxl"),
        _ => None,
    }
}

/// A baby size in months: "0-3m", "3-6mo", "6-12 months", "18m", "0-3" followed by
/// "months".
fn months(t: &str, next: &str) -> Option<String> {
    let unit = |u: &str| matches!(u, "m" | "mo" | "mos" | "month" | "months");
    let (number, suffix) = match t.find(|c: char| c.is_alphabetic()) {
        Some(at) => (&t[..at], &t[at..]),
        None => (t, ""),
    };
    if !(unit(suffix) || suffix.is_empty() && unit(next)) {
        return None;
    }
    let parts: Vec<&str> = number.split('-').collect();
    if parts.iter().all(|p| is_number(p)) && (1..=2).contains(&parts.len()) {
        Some(parts.join("-"))
    } else {
        None
    }
}

/// One property's accuracy on hand-labelled names.
#[derive(Debug, Clone, PartialEq)]
pub struct PropertyAccuracy {
    /// The property.
    pub property: Property,
    /// Names labelled with it.
    pub labelled: usize,
    /// Of those, names it inferred a value for.
    pub answered: usize,
    /// Of those, names whose inferred value is the label.
    pub right: usize,
}

impl PropertyAccuracy {
    /// Right over labelled (an unanswered name counts as wrong).
    pub fn accuracy(&self) -> f64 {
        self.right as f64 / self.labelled.max(1) as f64
    }

    /// Right over answered.
    pub fn precision(&self) -> f64 {
        self.right as f64 / self.answered.max(1) as f64
    }
}

/// A hand-labelled name: the name and its (property, value) labels.
pub type LabelledName = (String, Vec<(Property, String)>);

/// The sums over properties: (labelled, answered, right).
pub fn totals(scores: &[PropertyAccuracy]) -> (usize, usize, usize) {
    scores.iter().fold((0, 0, 0), |(n, a, r), s| {
        (n + s.labelled, a + s.answered, r + s.right)
    })
}

/// Whether a label of [`labels`] is a size ("size 2T", "metric", "inch (SAE)").
pub fn is_size_label(label: &str) -> bool {
    label.starts_with("size ") || label == "metric" || label.starts_with("inch")
}

/// Reads a fixture of hand-labelled names (`name<TAB>property=value; …` a line, `#`
/// comments, a header line `name<TAB>labels`) into (name, labels).
pub fn read_labelled_names(text: &str) -> Result<Vec<LabelledName>, LexiconError> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let bad = |problem: String| LexiconError {
            line: i + 1,
            problem,
        };
        if line.trim().is_empty() || line.starts_with('#') || line.starts_with("name\t") {
            continue;
        }
        let (name, labels) = line
            .split_once('\t')
            .ok_or_else(|| bad("expected a name, a tab and its labels".into()))?;
        let mut parsed = Vec::new();
        for label in labels.split(';').map(str::trim).filter(|l| !l.is_empty()) {
            let (key, value) = label
                .split_once('=')
                .ok_or_else(|| bad(format!("'{label}' is not property=value")))?;
            let property = Property::from_key(key.trim())
                .ok_or_else(|| bad(format!("unknown property '{key}'")))?;
            parsed.push((property, value.trim().to_string()));
        }
        out.push((name.trim().to_string(), parsed));
    }
    Ok(out)
}

/// Each property's accuracy on `labelled`, the names described by `vocabulary`.
pub fn measure(
    vocabulary: &crate::open::Vocabulary,
    labelled: &[LabelledName],
) -> Result<Vec<PropertyAccuracy>, crate::KnowledgeError> {
    let names: Vec<&str> = labelled.iter().map(|(n, _)| n.as_str()).collect();
    let inferred: Vec<Vec<PropertyValue>> = vocabulary
        .describe(&names)?
        .into_iter()
        .map(|d| d.properties)
        .collect();
    Ok(score_properties(labelled, &inferred))
}

/// Each property's accuracy on labelled names, given what was inferred for each name
/// (in the same order), in [`Property::ALL`] order.
pub fn score_properties(
    labelled: &[LabelledName],
    inferred: &[Vec<PropertyValue>],
) -> Vec<PropertyAccuracy> {
    Property::ALL
        .into_iter()
        .map(|property| {
            let mut a = PropertyAccuracy {
                property,
                labelled: 0,
                answered: 0,
                right: 0,
            };
            for ((_, labels), values) in labelled.iter().zip(inferred) {
                let Some((_, truth)) = labels.iter().find(|(p, _)| *p == property) else {
                    continue;
                };
                a.labelled += 1;
                if let Some(v) = values.iter().find(|v| v.property == property) {
                    a.answered += 1;
                    a.right += usize::from(v.value == truth);
                }
            }
            a
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_name_wordnet_cannot_read_is_read_one_edit_from_a_phrase_word() {
        let l = PropertyLexicon::builtin();
        let kind = |name: &str, path: &[String]| {
            l.object_properties(name, path)
                .into_iter()
                .find(|v| v.property == Property::Kind)
                .map(|v| (v.value, v.cue))
        };
        // a letter dropped, a letter changed, two letters swapped
        for (misspelled, kind_of) in [
            ("mayonaise", "condiments and sauces"),
            ("cinnamin", "spices"),
            ("spahgetti", "pasta, rice and grains"),
        ] {
            let (value, cue) = kind(misspelled, &[]).expect(misspelled);
            assert_eq!(value, kind_of, "{misspelled}");
            assert_ne!(cue, misspelled);
        }
        // two edits away, or a name WordNet reads, is not respelled
        assert_eq!(kind("mayonase", &[]), None);
        let path = ["entity.n.01".to_string()];
        assert_eq!(kind("mayonaise", &path), None);
    }

    #[test]
    fn the_shipped_lexicon_reads() {
        let l = PropertyLexicon::builtin();
        assert!(l.entries.len() > 60);
    }

    #[test]
    fn markers_beat_kinds_and_longer_phrases_beat_shorter() {
        let l = PropertyLexicon::builtin();
        let caffeine = |name: &str| {
            l.object_properties(name, &[])
                .into_iter()
                .find(|v| v.property == Property::Caffeine)
                .map(|v| v.value)
        };
        assert_eq!(caffeine("Folgers instant coffee"), Some("caffeinated"));
        assert_eq!(caffeine("decaf coffee"), Some("caffeine-free"));
        assert_eq!(caffeine("chamomile herbal tea"), Some("caffeine-free"));
        assert_eq!(caffeine("green tea"), Some("caffeinated"));
        assert_eq!(caffeine("sock"), None);
    }

    #[test]
    fn a_kind_before_a_form_stands_and_one_before_another_thing_does_not() {
        let l = PropertyLexicon::builtin();
        let kind = |name: &str, sense: &str| {
            l.object_properties(name, &[sense.to_string()])
                .into_iter()
                .find(|v| v.property == Property::Kind)
                .map(|v| v.value)
        };
        assert_eq!(
            kind("steel wool pad", "pad.n.01"),
            Some("cleaning supplies")
        );
        assert_eq!(kind("coffee table", "table.n.02"), None);
    }

    #[test]
    fn wordnet_hypernyms_fill_what_the_words_leave_open() {
        let l = PropertyLexicon::builtin();
        let path = vec!["camembert.n.01".to_string(), "cheese.n.01".to_string()];
        let v = l.object_properties("camembert", &path);
        let storage = v.iter().find(|v| v.property == Property::Storage).unwrap();
        assert_eq!(storage.value, "refrigerated");
        assert_eq!(storage.source, Source::WordNet);
    }

    #[test]
    fn receptacle_names_state_their_purpose() {
        let l = PropertyLexicon::builtin();
        let of = |name: &str, p: Property| {
            l.receptacle_purposes(name)
                .into_iter()
                .find(|v| v.property == p)
                .map(|v| v.value)
        };
        assert_eq!(of("compost bin", Property::Freshness), Some("spoiled"));
        assert_eq!(
            of("dirty laundry hamper", Property::Cleanliness),
            Some("dirty")
        );
        assert_eq!(of("fix-it basket", Property::Integrity), Some("broken"));
        assert_eq!(of("bin 2", Property::Integrity), None);
    }

    #[test]
    fn size_labels_are_read_the_way_people_write_them() {
        assert_eq!(labels("dinosaur pajamas (2T)"), vec!["size 2T"]);
        assert_eq!(labels("onesie 0-3M"), vec!["size 0-3 months"]);
        assert_eq!(labels("sleeper 3-6 months"), vec!["size 3-6 months"]);
        assert_eq!(labels("jeans size 8"), vec!["size 8"]);
        assert_eq!(labels("XL hoodie"), vec!["size XL"]);
        assert_eq!(labels("10mm socket"), vec!["metric"]);
        assert_eq!(labels("1/2 wrench"), vec!["inch (SAE)"]);
        assert!(labels("teapot").is_empty());
    }
}
