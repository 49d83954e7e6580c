//! Similarities of two described names, computable for any names: what the context
//! baseline chooses among and the open network reads.

use crate::open::{Description, Vocabulary};

/// A similarity of two names, computable for any names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Similarity {
    /// MiniLM embedding cosine.
    Embedding,
    /// Wu–Palmer similarity of the WordNet senses (0 without a sense).
    WordNet,
    /// Retail-tree similarity of the (known or inferred) retail paths.
    Retail,
    /// 1 − Jaccard distance of the (known or inferred) affordances.
    Affordance,
    /// Shared words (Jaccard of the lower-cased word sets): colour, material, brand.
    Words,
    /// The mean of embedding cosine and shared words.
    EmbeddingAndWords,
}

impl Similarity {
    /// Every similarity, in tie-break order.
    pub const ALL: [Similarity; 6] = [
        Similarity::Embedding,
        Similarity::EmbeddingAndWords,
        Similarity::WordNet,
        Similarity::Retail,
        Similarity::Affordance,
        Similarity::Words,
    ];

    /// Name in output.
    pub fn name(self) -> &'static str {
        match self {
            Similarity::Embedding => "embedding cosine",
            Similarity::WordNet => "WordNet Wu–Palmer",
            Similarity::Retail => "retail category",
            Similarity::Affordance => "affordances",
            Similarity::Words => "shared words",
            Similarity::EmbeddingAndWords => "embedding cosine and shared words",
        }
    }

    /// The similarity of two described names.
    pub fn of(self, vocabulary: &Vocabulary, a: &Description, b: &Description) -> f64 {
        match self {
            Similarity::Embedding => f64::from(consor_embed::cosine(&a.embedding, &b.embedding)),
            Similarity::WordNet => match (&a.sense, &b.sense) {
                (Some(x), Some(y)) => vocabulary
                    .lexicon()
                    .graph()
                    .wup_similarity(x.index, y.index)
                    .unwrap_or(0.0),
                _ => 0.0,
            },
            Similarity::Retail => {
                let path = |d: &Description| {
                    let mut p = vec!["Object".to_string()];
                    p.extend(d.retail.best.iter().cloned());
                    vec![p]
                };
                crate::retail_similarity(&path(a), &path(b)).unwrap_or(0.0)
            }
            Similarity::Affordance => {
                let v = |d: &Description| -> [bool; 6] {
                    std::array::from_fn(|i| d.affordances.get(i).is_some_and(|l| l.best))
                };
                1.0 - crate::jaccard_distance(&v(a), &v(b))
            }
            Similarity::EmbeddingAndWords => {
                (Similarity::Embedding.of(vocabulary, a, b)
                    + Similarity::Words.of(vocabulary, a, b))
                    / 2.0
            }
            Similarity::Words => {
                let words = |d: &Description| crate::name_words(&d.name).into_iter().collect();
                crate::jaccard(&words(a), &words(b))
            }
        }
    }
}
