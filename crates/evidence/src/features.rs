//! The features of one (table object, receptacle) pair: which there are
//! ([`Feature`]), a pair's values ([`Features`]) and which a fit uses
//! ([`FeatureMask`]).

use serde::{Deserialize, Serialize};

/// One feature of a (table object, receptacle) pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Feature {
    /// The receptacle holds examples (1, else 0).
    Holds,
    /// Mean cosine of the object to the two most similar examples.
    TopTwo,
    /// Cosine of the object to the receptacle's centroid, both centred on the mean of
    /// every placed object (0 with one occupied receptacle).
    Contrast,
    /// The receptacle's colour, material or size rule: +1 fits, −1 contradicts.
    AttributeRule,
    /// Cosine of the object to the receptacle's name, receptacle with examples.
    NameHeld,
    /// Cosine of the object to the receptacle's name, empty receptacle.
    NameEmpty,
    /// Crowd votes, receptacle with examples.
    VotesHeld,
    /// Crowd votes, empty receptacle.
    VotesEmpty,
    /// The word or label rule the examples share ([`crate::hypotheses`]).
    WordRule,
    /// The property rule the examples share, less a contradicted one (the kind of
    /// thing left out: [`Feature::KindRule`]).
    PropertyRule,
    /// The kind of thing the examples share ("drinks", "fruit"), less a contradicted
    /// one.
    KindRule,
    /// How well the object fits the purpose an empty receptacle's name states.
    Purpose,
    /// [`Feature::NameEmpty`] times the log of the scene's number of places.
    NameEmptyByPlaces,
    /// [`Feature::VotesEmpty`] times the log of the scene's number of places.
    VotesEmptyByPlaces,
    /// [`Feature::Holds`] times the log of the scene's number of places.
    HoldsByPlaces,
    /// [`Feature::NameHeld`] times the log of the scene's number of places.
    NameHeldByPlaces,
    /// [`Feature::VotesHeld`] times the log of the scene's number of places.
    VotesHeldByPlaces,
    /// Empty receptacle whose name states a purpose the property lexicon knows
    /// ("compost bin": spoiled things), in a scene where other receptacles hold
    /// examples: 1, else 0 (a plain place: furniture, a floor, "bin 3").
    EmptyWithPurpose,
    /// Receptacle with examples: how well the object fits the purpose an empty
    /// receptacle's name states (the best [`Feature::Purpose`] of the scene's empty
    /// receptacles): what the examples' rules compete against.
    PurposeElsewhere,
    /// Empty receptacle: how well the examples elsewhere already cover the object (its
    /// best [`Feature::TopTwo`] over the receptacles with examples; 0 with none).
    EmptyCoveredByExamples,
    /// Empty receptacle: how well the examples' rules elsewhere already cover the
    /// object (its best word, property or attribute rule fit over the receptacles with
    /// examples, at least 0).
    EmptyCoveredByRules,
    /// Log of the crowd votes' share for the receptacle (plus [`VOTE_SHARE_FLOOR`]; a
    /// receptacle the votes do not know takes the mean of those they know, and a scene
    /// of none they know is 0): the votes as a probability, whose weight a fit starts
    /// from 1 and is drawn to ([`Feature::prior_weight`]), so a fit without
    /// Housekeep-style scenes keeps them at face value.
    VotesLogShare,
}

/// Added to a vote share before its log ([`Feature::VotesLogShare`]): a receptacle no
/// similar object was voted into is not ruled out.
pub const VOTE_SHARE_FLOOR: f64 = 0.01;

/// Number of features.
pub const N_FEATURES: usize = Feature::ALL.len();

impl Feature {
    /// Every feature, in the order of a [`Features`] vector.
    pub const ALL: [Feature; 22] = [
        Feature::Holds,
        Feature::TopTwo,
        Feature::Contrast,
        Feature::AttributeRule,
        Feature::NameHeld,
        Feature::NameEmpty,
        Feature::VotesHeld,
        Feature::VotesEmpty,
        Feature::WordRule,
        Feature::PropertyRule,
        Feature::KindRule,
        Feature::Purpose,
        Feature::NameEmptyByPlaces,
        Feature::VotesEmptyByPlaces,
        Feature::HoldsByPlaces,
        Feature::NameHeldByPlaces,
        Feature::VotesHeldByPlaces,
        Feature::EmptyWithPurpose,
        Feature::PurposeElsewhere,
        Feature::EmptyCoveredByExamples,
        Feature::EmptyCoveredByRules,
        Feature::VotesLogShare,
    ];

    /// The features the rule hypotheses add ([`crate::hypotheses`]).
    pub const HYPOTHESES: [Feature; 4] = [
        Feature::WordRule,
        Feature::PropertyRule,
        Feature::KindRule,
        Feature::Purpose,
    ];

    /// The prior's terms that grow with the scene's number of places.
    pub const BY_PLACES: [Feature; 5] = [
        Feature::NameEmptyByPlaces,
        Feature::VotesEmptyByPlaces,
        Feature::HoldsByPlaces,
        Feature::NameHeldByPlaces,
        Feature::VotesHeldByPlaces,
    ];

    /// Its position in a [`Features`] vector.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// Its stable name in weights files.
    pub fn id(self) -> &'static str {
        match self {
            Feature::Holds => "holds",
            Feature::TopTwo => "top_two",
            Feature::Contrast => "contrast",
            Feature::AttributeRule => "attribute_rule",
            Feature::NameHeld => "name_held",
            Feature::NameEmpty => "name_empty",
            Feature::VotesHeld => "votes_held",
            Feature::VotesEmpty => "votes_empty",
            Feature::WordRule => "word_rule",
            Feature::PropertyRule => "property_rule",
            Feature::KindRule => "kind_rule",
            Feature::Purpose => "purpose",
            Feature::NameEmptyByPlaces => "name_empty_by_places",
            Feature::VotesEmptyByPlaces => "votes_empty_by_places",
            Feature::HoldsByPlaces => "holds_by_places",
            Feature::NameHeldByPlaces => "name_held_by_places",
            Feature::VotesHeldByPlaces => "votes_held_by_places",
            Feature::EmptyWithPurpose => "empty_with_purpose",
            Feature::PurposeElsewhere => "purpose_elsewhere",
            Feature::EmptyCoveredByExamples => "empty_covered_by_examples",
            Feature::EmptyCoveredByRules => "empty_covered_by_rules",
            Feature::VotesLogShare => "votes_log_share",
        }
    }

    /// The feature with that [`Feature::id`].
    pub fn from_id(id: &str) -> Option<Feature> {
        Feature::ALL.into_iter().find(|f| f.id() == id)
    }

    /// What it measures, in words.
    pub fn describe(self) -> &'static str {
        match self {
            Feature::Holds => "holds examples",
            Feature::TopTwo => "two most similar examples (mean cosine)",
            Feature::Contrast => "contrast with the other receptacles (centred centroid cosine)",
            Feature::AttributeRule => "the receptacle's attribute rule (+1 fits, -1 contradicts)",
            Feature::NameHeld => "receptacle name cosine, receptacle with examples",
            Feature::NameEmpty => "receptacle name cosine, empty receptacle",
            Feature::VotesHeld => "crowd votes, receptacle with examples",
            Feature::VotesEmpty => "crowd votes, empty receptacle",
            Feature::WordRule => "shared word or label rule (hypotheses)",
            Feature::PropertyRule => "property rule, less a contradicted one (hypotheses)",
            Feature::KindRule => "kind of thing rule, less a contradicted one (hypotheses)",
            Feature::Purpose => "empty receptacle's purpose by its name",
            Feature::NameEmptyByPlaces => {
                "receptacle name cosine, empty receptacle, times the log of the scene's places"
            }
            Feature::VotesEmptyByPlaces => {
                "crowd votes, empty receptacle, times the log of the scene's places"
            }
            Feature::HoldsByPlaces => "holds examples, times the log of the scene's places",
            Feature::NameHeldByPlaces => {
                "receptacle name cosine, receptacle with examples, times the log of the scene's \
                 places"
            }
            Feature::VotesHeldByPlaces => {
                "crowd votes, receptacle with examples, times the log of the scene's places"
            }
            Feature::EmptyWithPurpose => "empty receptacle whose name states a purpose",
            Feature::PurposeElsewhere => {
                "receptacle with examples: the object fits an empty receptacle's purpose"
            }
            Feature::EmptyCoveredByExamples => {
                "empty receptacle: the examples elsewhere already cover the object (best top two)"
            }
            Feature::EmptyCoveredByRules => {
                "empty receptacle: the examples' rules elsewhere already cover the object"
            }
            Feature::VotesLogShare => "log of the crowd votes' share (drawn to weight 1)",
        }
    }

    /// The weight a fit starts from and its ridge draws to: 1 for a log-probability
    /// ([`Feature::VotesLogShare`]), taken at face value where no scene tells otherwise;
    /// 0 for the rest.
    pub fn prior_weight(self) -> f64 {
        match self {
            Feature::VotesLogShare => 1.0,
            _ => 0.0,
        }
    }

    /// Every feature's [`Feature::prior_weight`], in [`Feature::ALL`] order.
    pub fn prior_weights() -> [f64; N_FEATURES] {
        Feature::ALL.map(Feature::prior_weight)
    }
}

impl std::fmt::Display for Feature {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.describe())
    }
}

/// The features of one (table object, receptacle) pair, in [`Feature::ALL`] order;
/// indexed by [`Feature`] (and, through the array, by position).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Features(pub [f64; N_FEATURES]);

impl std::ops::Deref for Features {
    type Target = [f64; N_FEATURES];
    fn deref(&self) -> &Self::Target {
        &self.0
    }
}

impl std::ops::Index<Feature> for Features {
    type Output = f64;
    fn index(&self, feature: Feature) -> &f64 {
        &self.0[feature.index()]
    }
}

impl std::ops::IndexMut<Feature> for Features {
    fn index_mut(&mut self, feature: Feature) -> &mut f64 {
        &mut self.0[feature.index()]
    }
}

/// Which features a fit may weigh: the others are held at zero (how the ablation
/// measures a feature by leaving it out).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FeatureMask([bool; N_FEATURES]);

impl FeatureMask {
    /// Every feature.
    pub const ALL: FeatureMask = FeatureMask([true; N_FEATURES]);

    /// Only `features`.
    pub fn only(features: &[Feature]) -> FeatureMask {
        let mut m = [false; N_FEATURES];
        for f in features {
            m[f.index()] = true;
        }
        FeatureMask(m)
    }

    /// This mask without `features`.
    pub fn without(self, features: &[Feature]) -> FeatureMask {
        let mut m = self.0;
        for f in features {
            m[f.index()] = false;
        }
        FeatureMask(m)
    }

    /// Whether the feature at `index` ([`Feature::index`]) is weighed.
    pub fn uses_index(self, index: usize) -> bool {
        self.0[index]
    }
}
