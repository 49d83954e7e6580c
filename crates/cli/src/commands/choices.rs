//! The library crates' enums as command-line choices. The library crates do not depend
//! on clap, so the names (as serde spells them) and their help lines live here.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use consor_experiments::methods::MethodName;
use consor_knowledge::open::EmbeddingModel;
use consor_model::config::{LossKind, PlacementRule, Preset};
use consor_model::encoding::TokenOrder;

/// `--embedding`.
pub const EMBEDDINGS: &[(EmbeddingModel, &str, &str)] = &[
    (
        EmbeddingModel::MpNet,
        "mpnet",
        "all-mpnet-base-v2 (768 dimensions; fetched once by scripts/fetch-mpnet)",
    ),
    (
        EmbeddingModel::MiniLm,
        "minilm",
        "all-MiniLM-L6-v2 (384 dimensions; compiled in)",
    ),
];

/// `--embedding`.
pub fn embeddings() -> impl TypedValueParser<Value = EmbeddingModel> {
    parser(EMBEDDINGS)
}

/// `--preset`.
pub const PRESETS: &[(Preset, &str, &str)] = &[
    (
        Preset::Consor,
        "consor",
        "consor's default model and objective",
    ),
    (Preset::Paper, "paper", "the paper's model and objective"),
];

/// `--token-order`.
pub const TOKEN_ORDERS: &[(TokenOrder, &str, &str)] = &[
    (
        TokenOrder::Canonical,
        "canonical",
        "containers in id order, then the table; the instance code is the per-category counter (no goal information)",
    ),
    (
        TokenOrder::Shuffled,
        "shuffled",
        "a random permutation of the canonical tokens (same information)",
    ),
    (
        TokenOrder::Published,
        "published",
        "the published loader's leaky order (needs the goal; comparison only)",
    ),
];

/// `--loss`.
pub const LOSSES: &[(LossKind, &str, &str)] = &[
    (
        LossKind::Triplet,
        "triplet",
        "triplet margin loss over all triplets of a scene (the paper)",
    ),
    (
        LossKind::Prototype,
        "prototype",
        "softmax of each table object over the container centroids against its goal container",
    ),
];

/// `--placement`.
pub const PLACEMENTS: &[(PlacementRule, &str, &str)] = &[
    (
        PlacementRule::Cosine,
        "cosine",
        "highest cosine similarity to the centroid (the paper)",
    ),
    (
        PlacementRule::Dot,
        "dot",
        "highest dot product with the unnormalised centroid (the published code)",
    ),
];

/// A value parser that takes one of `choices`' names and lists them with their help.
pub fn parser<T: Copy + Send + Sync + 'static>(
    choices: &'static [(T, &'static str, &'static str)],
) -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(
        choices
            .iter()
            .map(|&(_, name, help)| PossibleValue::new(name).help(help)),
    )
    .map(move |name: String| {
        choices
            .iter()
            .find(|c| c.1 == name)
            .map(|c| c.0)
            .expect("clap admits only the listed names")
    })
}

/// `--method`, `--methods`: every method with its help line.
pub fn methods() -> impl TypedValueParser<Value = MethodName> {
    PossibleValuesParser::new(
        MethodName::ALL
            .iter()
            .map(|m| PossibleValue::new(m.name()).help(m.help())),
    )
    .map(|name: String| {
        MethodName::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .expect("clap admits only the listed names")
    })
}
