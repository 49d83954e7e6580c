use thiserror::Error;

/// What can go wrong when a method is evaluated.
#[derive(Debug, Error)]
pub enum EvalError {
    /// A method returned another number of scenes than it was given examples.
    #[error("{method} returned {predictions} predictions for {examples} examples; a method predicts one scene per example")]
    PredictionCount {
        /// The method's name.
        method: String,
        /// Examples given.
        examples: usize,
        /// Scenes returned.
        predictions: usize,
    },
    /// A method could not arrange the scene of an example.
    #[error("{method} could not arrange example {example}: {source}")]
    Failed {
        /// The method's name.
        method: String,
        /// Index of the example.
        example: usize,
        /// Why.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Another number of household predictions than scenarios.
    #[error("{predictions} predictions for {scenarios} scenarios")]
    ScenarioCount {
        /// Scenarios given.
        scenarios: usize,
        /// Lists of placements returned.
        predictions: usize,
    },
    /// Another number of placements than a scenario has table objects.
    #[error("scenario {scenario}: {placements} placements for {table_objects} table objects")]
    PlacementCount {
        /// The scenario's id.
        scenario: String,
        /// Objects on its table.
        table_objects: usize,
        /// Placements returned.
        placements: usize,
    },
    /// A placement names a receptacle the scenario does not have.
    #[error("scenario {scenario}: no receptacle {index}")]
    NoReceptacle {
        /// The scenario's id.
        scenario: String,
        /// The receptacle index placed into.
        index: usize,
    },
}
