//! A scene arranged by the model chosen by name, with everything a person or a robot
//! stack needs to trust or question each placement.

use crate::explain::{self, Evidence};
use crate::methods::{self, ModelChoice, Options, Placed, PlacementMethod};
use crate::ServiceError;
use consor_knowledge::open::Vocabulary;
use consor_scene::placing::{Choice, Score};
use consor_scene::{KeyStyle, NamedScene};
use serde::Serialize;
use std::sync::Arc;
use utoipa::ToSchema;

/// Most objects and receptacles a scene may hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, ToSchema)]
pub struct Limits {
    /// Objects, placed and on the table together.
    pub max_objects: usize,
    /// Receptacles besides the table.
    pub max_receptacles: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_objects: 500,
            max_receptacles: 128,
        }
    }
}

impl Limits {
    /// The same limits for reading a scene, which stops where one is passed.
    pub fn reading(&self) -> consor_scene::ReadLimits {
        consor_scene::ReadLimits {
            max_objects: self.max_objects,
            max_receptacles: self.max_receptacles,
        }
    }

    /// Refuses a scene over the limits, naming which.
    pub fn check(&self, scene: &NamedScene) -> Result<(), ServiceError> {
        let (n, k) = (scene.objects().len(), scene.receptacles().len());
        if n > self.max_objects {
            return Err(ServiceError::Limit(format!(
                "the scene holds {n} objects; at most {} are taken",
                self.max_objects
            )));
        }
        if k > self.max_receptacles {
            return Err(ServiceError::Limit(format!(
                "the scene has {k} receptacles; at most {} are taken",
                self.max_receptacles
            )));
        }
        Ok(())
    }
}

/// How a receptacle is named in answers: its number in the published key style
/// (`1..k`), its name otherwise.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
#[serde(untagged)]
pub enum ContainerKey {
    /// Published key style: the container id `1..k`.
    Id(usize),
    /// Named receptacles: the name as given (trimmed).
    Name(String),
}

/// The second most likely receptacle of a placement.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct RunnerUp {
    /// The receptacle.
    pub container: ContainerKey,
    /// Its probability (open model); `null` for the benchmark model.
    pub probability: Option<f64>,
    /// The benchmark model's similarity to it; absent for the open model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub similarity: Option<f64>,
    /// Index of the receptacle in the scene (not sent).
    #[serde(skip)]
    pub receptacle: usize,
}

/// One table object put away, and why.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Placement {
    /// The object, as named on the table.
    pub object: String,
    /// Where it went.
    pub container: ContainerKey,
    /// The model's probability of that receptacle (open model; calibrated on synthetic
    /// validation scenes); `null` for the benchmark model, which gives similarities.
    pub probability: Option<f64>,
    /// The benchmark model's similarity to the container centroid; absent for the open
    /// model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub similarity: Option<f64>,
    /// The next most likely receptacle (`null` with one receptacle).
    pub runner_up: Option<RunnerUp>,
    /// The placed objects of the chosen receptacle most like this one (MiniLM cosine;
    /// the best and any within 0.05 of it, at most three); empty for an empty receptacle.
    pub because: Vec<String>,
    /// What the object has in common with them, in words (see [`crate::explain`]).
    pub principle: String,
    /// For a home: the memory the placement rests on, in words ("remembered: the oat
    /// milk was in the door shelf on 12-17"); absent when it rests on today's view.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remembered: Option<String>,
    /// Index of the receptacle in the scene (not sent).
    #[serde(skip)]
    pub receptacle: usize,
}

/// A placement left to a person: the object stays on the table.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Question {
    /// The object left on the table.
    pub object: String,
    /// A question a person can answer, e.g. "Should the stapler go with the pens (top
    /// drawer) or with the paper (shelf)?".
    pub question: String,
    /// The receptacles it asks about, most likely first.
    pub options: Vec<ContainerKey>,
    /// The probability of the most likely one, under the `ask_below` asked for.
    pub probability: f64,
}

/// A scene on the wire, for the OpenAPI document (scenes are read and written by
/// `consor_scene::NamedScene`; this type only describes their JSON).
#[derive(ToSchema)]
#[allow(dead_code)]
pub struct SceneJson {
    /// Every object of the scene (optional on input: the receptacles' and the table's).
    objects: Option<Vec<String>>,
    /// Receptacle name → its objects, in order (published key style: `"1"`..`"k"`), and
    /// `"table"` → the objects to put away.
    scene: std::collections::BTreeMap<String, Vec<String>>,
}

/// A scene arranged: the arranged scene, how each object was placed, what is asked,
/// and which model did it.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct Arrangement {
    /// The scene after placing (`{"objects": [...], "scene": {...}}` written flat):
    /// the objects asked about are still on the table.
    #[serde(flatten)]
    #[schema(value_type = SceneJson)]
    pub scene: NamedScene,
    /// The placements made, in table order (asked objects left out).
    pub placements: Vec<Placement>,
    /// Objects left on the table with a question, in table order.
    pub ask: Vec<Question>,
    /// What each receptacle holds, inferred from its placed objects by contrast with
    /// the other receptacles ("dark-coloured things", "kinds of spice (WordNet)"),
    /// keyed as `container` is; receptacles with nothing placed in them are left out.
    #[schema(value_type = std::collections::HashMap<String, String>)]
    pub rules: indexmap::IndexMap<String, String>,
    /// Which model placed the scene.
    pub method: String,
    /// For a home: what its memory added and what this arrangement made it remember;
    /// absent without a home.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub home: Option<crate::homes::HomeNote>,
}

/// A loaded model with the knowledge it needs: built once, shared by every request
/// (it is `Sync`; names described once are cached).
pub struct Placer {
    pub(crate) method: Box<dyn PlacementMethod>,
    pub(crate) vocabulary: Arc<Vocabulary>,
    name: String,
    limits: Limits,
}

impl std::fmt::Debug for Placer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Placer({})", self.name)
    }
}

/// Choices to explain: the scene they place (today's), the scene their evidence is read
/// from (today's, or today's with a home's memory recalled), each table object's choice,
/// the rules if the method inferred them, the memory each rests on.
pub(crate) struct ToExplain<'s> {
    pub scene: &'s NamedScene,
    pub evidence: &'s NamedScene,
    pub raw: Vec<Choice>,
    pub rules: Option<Vec<Option<consor_evidence::Rule>>>,
    pub rests_on: Option<&'s [Option<consor_scene::memory::Remembered>]>,
    pub ask_below: Option<f64>,
}

impl Placer {
    /// Why table object `t` went to a receptacle whose rule is `rule`: the rule itself
    /// when the object fits it; otherwise what it shares with the examples named in
    /// `because`, and, where the receptacle has a rule the object does not fit, that
    /// it differs from it.
    fn principle(
        &self,
        evidence: &Evidence<'_>,
        t: usize,
        rule: Option<&consor_evidence::Rule>,
        because: &[String],
    ) -> Result<String, ServiceError> {
        let object = evidence.object(t);
        if let Some((d, v)) = rule.and_then(|r| r.attribute) {
            if consor_evidence::attributes::value(object, d) == Some(v) {
                return Ok(format!("the container's rule: {}", d.describe(v)));
            }
        }
        if let Some(rule) = rule.filter(|_| because.is_empty()) {
            // An empty receptacle: its rule is the purpose its name states.
            return Ok(format!("the container's purpose: {}", rule.description));
        }
        let likeness = || explain::principle(&self.vocabulary, evidence, t, because);
        let Some((rule, fact)) = rule.and_then(|r| r.fact.as_ref().map(|f| (r, f))) else {
            return likeness();
        };
        let described = self.vocabulary.describe(&[object])?;
        let facts = consor_evidence::hypotheses::facts(&described[0]);
        if facts.iter().any(|(f, _)| f == fact) {
            Ok(format!("the container's rule: {}", rule.description))
        } else {
            Ok(format!(
                "{}; the container's rule is {}, which the name does not tell",
                likeness()?,
                rule.description
            ))
        }
    }

    /// Loads the chosen model and the knowledge of names. `sequential` applies to the
    /// benchmark model (place one object at a time, most confident first).
    pub fn load(
        choice: &ModelChoice,
        sequential: bool,
        limits: Limits,
    ) -> Result<Placer, ServiceError> {
        let vocabulary = Arc::new(Vocabulary::new()?);
        let options = Options {
            sequential,
            ..Options::default()
        };
        let (method, name) = methods::load(choice, &vocabulary, options)?;
        Ok(Placer {
            method,
            vocabulary,
            name,
            limits,
        })
    }

    /// Loads the embedding model and places a small built-in scene once, so that the
    /// first caller does not wait for the model, WordNet, the known objects' anchors
    /// and the first network pass (≈ 0.4 s).
    pub fn warm_up(&self) -> Result<(), ServiceError> {
        self.vocabulary.load_model()?;
        let text = if self.gives_probabilities() {
            r#"{"scene": {"shelf": ["cup"], "drawer": ["fork"], "table": ["plate"]}}"#
        } else {
            r#"{"scene": {"1": ["Apple"], "2": ["Book"], "table": ["Potato"]}}"#
        };
        let scene = consor_scene::parse_named_scene(text, "warm-up scene")
            .map_err(|e| ServiceError::Unprocessable(e.to_string()))?;
        self.arrange(&scene, None).map(|_| ())
    }

    /// Which model places scenes, in words.
    pub fn method(&self) -> &str {
        &self.name
    }

    /// Whether placements carry probabilities (the open model), so that questions can
    /// be asked below one.
    pub fn gives_probabilities(&self) -> bool {
        self.method.score() == Score::Probability
    }

    /// The knowledge of names the placer uses.
    pub fn vocabulary(&self) -> &Vocabulary {
        &self.vocabulary
    }

    /// The scene limits it enforces.
    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// Enforces other scene limits from now on.
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
    }

    /// Puts every table object of `initial` away; with `ask_below`, objects whose
    /// probability is under it stay on the table and are asked about instead.
    pub fn arrange(
        &self,
        initial: &NamedScene,
        ask_below: Option<f64>,
    ) -> Result<Arrangement, ServiceError> {
        self.check(initial, ask_below)?;
        let (scene, raw, rules) = self.place(initial)?;
        self.explained(ToExplain {
            scene: &scene,
            evidence: &scene,
            raw,
            rules,
            rests_on: None,
            ask_below,
        })
    }

    /// Refuses a scene over the limits, with nothing to put away, or an `ask_below` the
    /// model cannot honour.
    pub(crate) fn check(
        &self,
        initial: &NamedScene,
        ask_below: Option<f64>,
    ) -> Result<(), ServiceError> {
        self.limits.check(initial)?;
        if initial.table().is_empty() {
            return Err(ServiceError::Scene(
                "nothing is on the table, so there is nothing to put away".into(),
            ));
        }
        if let Some(p) = ask_below {
            if !(0.0..=1.0).contains(&p) {
                return Err(ServiceError::Unprocessable(format!(
                    "ask_below must be a probability from 0 to 1, not {p}"
                )));
            }
            if !self.gives_probabilities() {
                return Err(ServiceError::Unprocessable(
                    "the consor-benchmark model gives similarities, not probabilities, so it \
                     cannot ask below one; use consor-open"
                        .into(),
                ));
            }
        }
        Ok(())
    }

    /// The arrangement of choices made: each explained, asked about under `ask_below`,
    /// the rest placed.
    pub(crate) fn explained(&self, placed: ToExplain) -> Result<Arrangement, ServiceError> {
        let ToExplain {
            scene,
            evidence: evidence_scene,
            raw,
            rules,
            rests_on,
            ask_below,
        } = placed;
        let probabilities = self.gives_probabilities();
        let evidence = Evidence::new(&self.vocabulary, evidence_scene)?;
        let key = |r: usize| match scene.key_style() {
            KeyStyle::Numbered => ContainerKey::Id(r + 1),
            KeyStyle::Named => ContainerKey::Name(scene.receptacles()[r].name.clone()),
        };
        let rules = match rules {
            Some(r) => r,
            None => consor_evidence::scene_rules(&self.vocabulary, scene)?,
        };
        let mut placements = Vec::new();
        let mut ask = Vec::new();
        let mut targets = Vec::new();
        for (t, (object, p)) in scene.table().iter().zip(&raw).enumerate() {
            if let Some(limit) = ask_below {
                if p.score < limit {
                    let options = std::iter::once(p.receptacle)
                        .chain(p.runner_up.map(|r| r.0))
                        .collect::<Vec<_>>();
                    ask.push(Question {
                        object: object.clone(),
                        question: explain::question(&evidence, t, &options),
                        options: options.into_iter().map(key).collect(),
                        probability: p.score,
                    });
                    targets.push(None);
                    continue;
                }
            }
            let because = evidence.because(t, p.receptacle);
            let principle = self.principle(&evidence, t, rules[p.receptacle].as_ref(), &because)?;
            let (probability, similarity) = if probabilities {
                (Some(p.score), None)
            } else {
                (None, Some(p.score))
            };
            placements.push(Placement {
                object: object.clone(),
                container: key(p.receptacle),
                probability,
                similarity,
                runner_up: p.runner_up.map(|(r, s)| RunnerUp {
                    container: key(r),
                    probability: probabilities.then_some(s),
                    similarity: (!probabilities).then_some(s),
                    receptacle: r,
                }),
                because,
                principle,
                remembered: rests_on
                    .and_then(|r| r[t].as_ref())
                    .map(|m| crate::homes::remembered_text(object, m)),
                receptacle: p.receptacle,
            });
            targets.push(Some(p.receptacle));
        }
        let arranged = scene
            .place_some_table_objects(&targets)
            .map_err(|e| ServiceError::Unprocessable(e.to_string()))?;
        let rules = rules
            .iter()
            .enumerate()
            .filter_map(|(r, rule)| {
                let rule = rule.as_ref()?;
                let name = match key(r) {
                    ContainerKey::Id(i) => i.to_string(),
                    ContainerKey::Name(n) => n,
                };
                Some((name, rule.description.clone()))
            })
            .collect();
        Ok(Arrangement {
            scene: arranged,
            placements,
            ask,
            rules,
            method: self.name.clone(),
            home: None,
        })
    }

    /// The scene as placed (benchmark scenes come back with canonical names), each
    /// table object's receptacle, score and runner-up, and the receptacles' rules when
    /// the method inferred them.
    fn place(&self, initial: &NamedScene) -> Result<Placed, ServiceError> {
        self.method.place_explained(initial)
    }
}
