//! The paper's published results (docs/spec.md §8), to print beside ours.

use serde::Serialize;

/// One published figure: success rate and, where the paper gives it, M_NSED.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PublishedResult {
    /// M_SR.
    pub success_rate: f64,
    /// M_NSED mean, when published.
    pub nsed_mean: Option<f64>,
}

impl PublishedResult {
    /// `99 % / 1.4`, or `99 %` without an M_NSED.
    pub fn cell(&self) -> String {
        match self.nsed_mean {
            Some(m) => format!("{:.0} % / {m:.1}", 100.0 * self.success_rate),
            None => format!("{:.0} %", 100.0 * self.success_rate),
        }
    }
}

const fn r(success_rate: f64, nsed_mean: Option<f64>) -> PublishedResult {
    PublishedResult {
        success_rate,
        nsed_mean,
    }
}

/// A published row: the method and its results in table order (class, utility, ooe,
/// affordance, as [`consor_scene::Schema::TABLE_ORDER`]).
pub type PublishedRow = (&'static str, [PublishedResult; 4]);

/// Table I (seen objects, unseen arrangements).
pub const SEEN: [PublishedRow; 3] = [
    (
        "ConSOR (paper, leaky input order)",
        [
            r(0.99, Some(1.4)),
            r(0.99, Some(1.2)),
            r(1.0, None),
            r(0.98, Some(1.0)),
        ],
    ),
    (
        "Abdo-CF (paper)",
        [
            r(0.89, Some(3.9)),
            r(0.93, Some(3.6)),
            r(0.0, Some(15.4)),
            r(0.90, Some(3.4)),
        ],
    ),
    (
        "GPT-3 (paper)",
        [
            r(0.36, Some(3.1)),
            r(0.41, Some(3.2)),
            r(0.04, Some(9.8)),
            r(0.40, Some(3.3)),
        ],
    ),
];

/// Table II (unseen objects; the paper gives success rates only).
pub const UNSEEN: [PublishedRow; 2] = [
    (
        "ConSOR (paper, leaky input order)",
        [r(0.99, None), r(0.91, None), r(1.0, None), r(0.97, None)],
    ),
    (
        "GPT-3 (paper)",
        [r(0.40, None), r(0.61, None), r(0.03, None), r(0.44, None)],
    ),
];

/// Table I or Table II.
pub fn table(seen: bool) -> &'static [PublishedRow] {
    if seen {
        &SEEN
    } else {
        &UNSEEN
    }
}
