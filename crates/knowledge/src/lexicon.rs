//! WordNet 3.0 for any noun: every noun synset with its NLTK name, lexicographer file
//! and hypernym edges, the lemma index and `noun.exc`, shipped compressed as
//! `data/wordnet-nouns.txt.gz` (made by `tools/import-knowledge --nouns-out`).
//!
//! A free-text name is matched to the longest WordNet lemma that ends it ("dark purple
//! socks" → `sock`, "Folgers instant coffee" → `instant_coffee`), with NLTK's morphy
//! for plurals, and one of the lemma's senses is chosen by [`Lexicon::resolve`].

use crate::{KnowledgeError, WordNet};
use flate2::read::GzDecoder;
use std::collections::HashMap;
use std::io::Read;
use std::sync::OnceLock;

/// The shipped extraction.
const NOUNS_GZ: &[u8] = include_bytes!("../../../data/wordnet-nouns.txt.gz");

/// Lexicographer files of physical things, most household-like first: artifact and
/// food, then natural objects, substances, plants and animals.
const PHYSICAL_TIERS: [(u8, f64); 6] = [
    (6, 1.0),  // noun.artifact
    (13, 1.0), // noun.food
    (17, 0.5), // noun.object
    (27, 0.5), // noun.substance
    (20, 0.5), // noun.plant
    (5, 0.5),  // noun.animal
];

/// Words for the package a product comes in, as the last word of a name.
const PACKAGES: [&str; 16] = [
    "bag",
    "box",
    "can",
    "tin",
    "jar",
    "bottle",
    "carton",
    "pack",
    "packet",
    "tub",
    "tube",
    "pouch",
    "sachet",
    "jug",
    "canister",
    "container",
];

/// The lexicographer files of what a package holds: noun.food, noun.substance.
const CONTENTS: [u8; 2] = [13, 27];

/// Names of the 45 lexicographer files (WordNet's `lexnames`), by number.
const LEXNAMES: [&str; 45] = [
    "adj.all",
    "adj.pert",
    "adv.all",
    "noun.Tops",
    "noun.act",
    "noun.animal",
    "noun.artifact",
    "noun.attribute",
    "noun.body",
    "noun.cognition",
    "noun.communication",
    "noun.event",
    "noun.feeling",
    "noun.food",
    "noun.group",
    "noun.location",
    "noun.motive",
    "noun.object",
    "noun.person",
    "noun.phenomenon",
    "noun.plant",
    "noun.possession",
    "noun.process",
    "noun.quantity",
    "noun.relation",
    "noun.shape",
    "noun.state",
    "noun.substance",
    "noun.time",
    "verb.body",
    "verb.change",
    "verb.cognition",
    "verb.communication",
    "verb.competition",
    "verb.consumption",
    "verb.contact",
    "verb.creation",
    "verb.emotion",
    "verb.motion",
    "verb.perception",
    "verb.possession",
    "verb.social",
    "verb.stative",
    "verb.weather",
    "adj.ppl",
];

/// NLTK's noun substitutions for morphy, in its order.
const SUBSTITUTIONS: [(&str, &str); 9] = [
    ("s", ""),
    ("ses", "s"),
    ("ves", "f"),
    ("xes", "x"),
    ("zes", "z"),
    ("ches", "ch"),
    ("shes", "sh"),
    ("men", "man"),
    ("ies", "y"),
];

/// Every WordNet 3.0 noun.
#[derive(Debug)]
pub struct Lexicon {
    graph: WordNet,
    lexfile: Vec<u8>,
    is_part: Vec<bool>,
    lemmas: HashMap<String, Vec<usize>>,
    exceptions: HashMap<String, Vec<String>>,
}

/// How a name was matched to a WordNet sense.
#[derive(Debug, Clone, PartialEq)]
pub struct SenseMatch {
    /// The synset (index into [`Lexicon::graph`]).
    pub synset: usize,
    /// The WordNet lemma that matched, e.g. `instant_coffee`.
    pub lemma: String,
    /// True when only the name's last words matched (a head-noun back-off).
    pub head_noun: bool,
}

impl Lexicon {
    /// The shipped WordNet nouns, decompressed and indexed once per process.
    pub fn builtin() -> &'static Lexicon {
        static BUILTIN: OnceLock<Lexicon> = OnceLock::new();
        BUILTIN.get_or_init(|| {
            Lexicon::from_gzip(NOUNS_GZ)
                .expect("the shipped data/wordnet-nouns.txt.gz is valid (checked by tests)")
        })
    }

    /// Reads an extraction in the importer's format 1, gzip-compressed.
    pub fn from_gzip(bytes: &[u8]) -> Result<Lexicon, KnowledgeError> {
        let mut text = String::new();
        GzDecoder::new(bytes)
            .read_to_string(&mut text)
            .map_err(|e| KnowledgeError::invalid("wordnet nouns", e.to_string()))?;
        Lexicon::from_text(&text)
    }

    /// Reads an extraction in the importer's format 1.
    pub fn from_text(text: &str) -> Result<Lexicon, KnowledgeError> {
        let bad = |n: usize, why: &str| {
            KnowledgeError::invalid("wordnet nouns", format!("line {}: {why}", n + 1))
        };
        let mut lines = text.lines().enumerate();
        match lines.next() {
            Some((_, "consor-wordnet-nouns 1")) => {}
            _ => return Err(bad(0, "not a consor-wordnet-nouns 1 file")),
        }
        let mut names = Vec::new();
        let mut parents = Vec::new();
        let mut lexfile = Vec::new();
        let mut is_part = Vec::new();
        let mut lemmas = HashMap::new();
        let mut exceptions = HashMap::new();
        let list = |s: &str| -> Option<Vec<usize>> {
            if s == "-" {
                Some(Vec::new())
            } else {
                s.split(',').map(|x| x.parse().ok()).collect()
            }
        };
        for (n, line) in lines {
            let f: Vec<&str> = line.split('\t').collect();
            match f.as_slice() {
                ["S", name, lex, flags, ps] => {
                    names.push((*name).to_string());
                    lexfile.push(lex.parse().map_err(|_| bad(n, "bad lexicographer file"))?);
                    is_part.push(*flags == "p");
                    parents.push(list(ps).ok_or_else(|| bad(n, "bad parent list"))?);
                }
                ["L", lemma, senses] => {
                    let senses = list(senses).ok_or_else(|| bad(n, "bad sense list"))?;
                    lemmas.insert((*lemma).to_string(), senses);
                }
                ["E", inflected, bases] => {
                    let bases = bases.split(',').map(str::to_string).collect();
                    exceptions.insert((*inflected).to_string(), bases);
                }
                _ => return Err(bad(n, "unknown record")),
            }
        }
        let count = names.len();
        if lemmas
            .values()
            .flatten()
            .chain(parents.iter().flatten())
            .any(|&i| i >= count)
        {
            return Err(KnowledgeError::invalid(
                "wordnet nouns",
                "a synset index is out of range",
            ));
        }
        Ok(Lexicon {
            graph: WordNet::from_edges(names, parents)?,
            lexfile,
            is_part,
            lemmas,
            exceptions,
        })
    }

    /// The whole noun hierarchy, with NLTK's Wu–Palmer similarity.
    pub fn graph(&self) -> &WordNet {
        &self.graph
    }

    /// The lexicographer file of a synset, e.g. `noun.artifact`.
    pub fn lexname(&self, synset: usize) -> &'static str {
        LEXNAMES
            .get(self.lexfile[synset] as usize)
            .copied()
            .unwrap_or("noun.unknown")
    }

    /// True when WordNet calls the synset a part of something (a part holonym).
    pub fn is_part(&self, synset: usize) -> bool {
        self.is_part[synset]
    }

    /// Every lemma with its senses, in no particular order.
    pub fn lemmas(&self) -> impl Iterator<Item = (&str, &[usize])> {
        self.lemmas.iter().map(|(l, s)| (l.as_str(), s.as_slice()))
    }

    /// The senses of a lemma (`coffee_mug`), in WordNet's sense order.
    pub fn senses(&self, lemma: &str) -> &[usize] {
        self.lemmas.get(lemma).map_or(&[], Vec::as_slice)
    }

    /// NLTK's `morphy` for nouns: the base forms of `form` that are WordNet lemmas,
    /// exceptions (`noun.exc`) first, then the detachment rules applied until one
    /// matches.
    pub fn morphy(&self, form: &str) -> Vec<String> {
        let filter = |forms: Vec<String>| {
            let mut out: Vec<String> = Vec::new();
            for f in forms {
                if self.lemmas.contains_key(&f) && !out.contains(&f) {
                    out.push(f);
                }
            }
            out
        };
        if let Some(bases) = self.exceptions.get(form) {
            let mut forms = vec![form.to_string()];
            forms.extend(bases.iter().cloned());
            return filter(forms);
        }
        let apply = |forms: &[String]| -> Vec<String> {
            forms
                .iter()
                .flat_map(|f| {
                    SUBSTITUTIONS.iter().filter_map(move |(old, new)| {
                        f.strip_suffix(old).map(|stem| format!("{stem}{new}"))
                    })
                })
                .collect()
        };
        let mut forms = apply(&[form.to_string()]);
        let mut first = vec![form.to_string()];
        first.extend(forms.iter().cloned());
        let found = filter(first);
        if !found.is_empty() {
            return found;
        }
        while !forms.is_empty() {
            forms = apply(&forms);
            let found = filter(forms.clone());
            if !found.is_empty() {
                return found;
            }
        }
        Vec::new()
    }

    /// The WordNet sense of a free-text name: the longest WordNet lemma that ends the
    /// name (after morphy), then the sense [`Lexicon::choose_sense`] prefers; `None`
    /// when not even the last word is a WordNet noun. A name that ends in a word for
    /// its package ("jasmine rice bag", "tomato soup can") is read as what the package
    /// holds, when that is a food or a substance and the name is no WordNet compound
    /// of its own ("tea bag" and "water bottle" stay a bag and a bottle).
    pub fn resolve(&self, name: &str, household: &[usize]) -> Option<SenseMatch> {
        let words = words(name);
        let found = self.resolve_words(&words, household)?;
        // A head-noun match of one word is the name's last word (the lemma, "bag",
        // of "bags").
        let package = found.head_noun && PACKAGES.contains(&found.lemma.as_str());
        if package {
            let contents = self
                .resolve_words(&words[..words.len() - 1], household)
                .filter(|m| CONTENTS.contains(&self.lexfile[m.synset]));
            if let Some(m) = contents {
                return Some(SenseMatch {
                    head_noun: true,
                    ..m
                });
            }
        }
        Some(found)
    }

    fn resolve_words(&self, words: &[String], household: &[usize]) -> Option<SenseMatch> {
        for start in 0..words.len() {
            let span = &words[start..];
            for joined in [span.join("_"), span.join("-")] {
                for lemma in self.morphy(&joined) {
                    let senses = self.senses(&lemma);
                    if let Some(synset) = self.choose_sense(&lemma, senses, household) {
                        return Some(SenseMatch {
                            synset,
                            lemma,
                            head_noun: start > 0,
                        });
                    }
                }
                if span.len() == 1 {
                    break;
                }
            }
        }
        None
    }

    /// Picks one of a lemma's senses for a household object: physical lexicographer
    /// files first (artifact and food above natural objects, substances, plants and
    /// animals), then senses named after the lemma itself, not parts of something,
    /// close (Wu–Palmer) to the `household` synsets, and early in WordNet's order.
    pub fn choose_sense(
        &self,
        lemma: &str,
        senses: &[usize],
        household: &[usize],
    ) -> Option<usize> {
        let score = |rank: usize, s: usize| {
            let tier = PHYSICAL_TIERS
                .iter()
                .find(|(f, _)| *f == self.lexfile[s])
                .map_or(0.0, |(_, w)| *w);
            let own_name = self
                .graph
                .name(s)
                .rsplitn(3, '.')
                .nth(2)
                .is_some_and(|l| l == lemma);
            let near = household
                .iter()
                .filter_map(|&h| self.graph.wup_similarity(s, h))
                .fold(0.0, f64::max);
            tier + 0.3 * f64::from(u8::from(own_name)) - 0.3 * f64::from(u8::from(self.is_part[s]))
                + 0.3 * near
                - 0.03 * rank as f64
        };
        senses
            .iter()
            .enumerate()
            .map(|(rank, &s)| (score(rank, s), s))
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, s)| s)
    }

    /// The synset's hypernym path up to the root (`entity.n.01`), following the first
    /// hypernym at each step, the synset first.
    pub fn hypernym_path(&self, synset: usize) -> Vec<usize> {
        let mut path = vec![synset];
        let mut s = synset;
        while let Some(&p) = self.graph.parents(s).first() {
            path.push(p);
            s = p;
        }
        path
    }
}

/// A name as lower-case words for lemma matching: punctuation other than `-` and `'`
/// separates words, a possessive `'s` is dropped.
fn words(name: &str) -> Vec<String> {
    name.to_lowercase()
        .split(|c: char| !(c.is_alphanumeric() || c == '-' || c == '\''))
        .map(|w| w.strip_suffix("'s").unwrap_or(w).trim_matches(['-', '\'']))
        .filter(|w| !w.is_empty())
        .map(str::to_string)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::words;

    #[test]
    fn words_split_on_punctuation_and_drop_possessives() {
        assert_eq!(words("Baby's  Blanket (blue)"), ["baby", "blanket", "blue"]);
        assert_eq!(words("T-shirt, size M"), ["t-shirt", "size", "m"]);
        assert!(words(" -- ").is_empty());
    }
}
