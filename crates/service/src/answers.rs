//! What consor knows about names, and the schema goals of known objects: the entries of
//! `consor knowledge --json` and the object of `consor schemas --json`.

use crate::ServiceError;
use consor_knowledge::open::{Description, Provenance, Vocabulary};
use consor_knowledge::{Knowledge, ObjectId};
use consor_scene::schema::SchemaGoals;
use consor_scene::ObjectName;
use consor_scene::{Partition, Schema};
use serde_json::{json, Value};

/// Most names one knowledge request may ask about.
pub const MAX_NAMES: usize = 200;

/// Checks names and describes them, in order.
pub fn describe(
    vocabulary: &Vocabulary,
    names: &[String],
) -> Result<Vec<Description>, ServiceError> {
    if names.len() > MAX_NAMES {
        return Err(ServiceError::Limit(format!(
            "{} names asked about; at most {MAX_NAMES} at once",
            names.len()
        )));
    }
    for name in names {
        ObjectName::check(name).map_err(|e| ServiceError::Unprocessable(e.to_string()))?;
    }
    let names: Vec<&str> = names.iter().map(|n| n.trim()).collect();
    Ok(vocabulary.describe(&names)?)
}

/// Checks and describes any number of names, in order, [`MAX_NAMES`] a batch: for
/// callers without a request cap (the CLI, Python).
pub fn describe_all(
    vocabulary: &Vocabulary,
    names: &[String],
) -> Result<Vec<Description>, ServiceError> {
    let mut described = Vec::with_capacity(names.len());
    for batch in names.chunks(MAX_NAMES) {
        described.extend(describe(vocabulary, batch)?);
    }
    Ok(described)
}

/// The JSON entry of one description (the `consor knowledge --json` shape).
pub fn description_json(v: &Vocabulary, d: &Description) -> Value {
    let k = v.knowledge();
    let labels = k.affordance_labels();
    json!({
        "name": d.name,
        "embedding": v.model().name(),
        "known": d.provenance == Provenance::Known,
        "known_object": d.known.map(|id| k.name(id)),
        "synset": d.sense.as_ref().map(|s| json!({
            "name": s.synset,
            "lexname": s.lexname,
            "lemma": s.lemma,
            "head_noun": s.head_noun,
            "hypernym_path": s.hypernym_path,
        })),
        "nearest_known": d.nearest.iter().map(|(id, c)| json!({"object": k.name(*id), "cosine": c})).collect::<Vec<_>>(),
        "retail": {
            "category": d.retail.value,
            "best": d.retail.best,
            "confidence": d.retail.confidence,
            "level_confidences": d.retail_confidences,
        },
        "affordances": d.affordances.iter().zip(labels).map(|(a, l)| json!({
            "affordance": l,
            "value": a.value,
            "best": a.best,
            "confidence": a.confidence,
        })).collect::<Vec<_>>(),
        "properties": d.properties.iter().map(|p| json!({
            "property": p.property.key(),
            "value": p.value,
            "confidence": p.confidence,
            "source": p.source.key(),
            "cue": p.cue,
        })).collect::<Vec<_>>(),
        "labels": d.labels,
    })
}

/// Known objects by name (canonical or display names, any case).
pub fn resolve(knowledge: &Knowledge, names: &[String]) -> Result<Vec<ObjectId>, ServiceError> {
    names
        .iter()
        .map(|n| {
            knowledge
                .lookup(n)
                .map_err(|e| ServiceError::Unprocessable(e.to_string()))
        })
        .collect()
}

/// The goals of a multiset of known objects under every schema.
pub fn schema_goals(
    knowledge: &Knowledge,
    objects: &[ObjectId],
) -> Result<SchemaGoals, ServiceError> {
    if objects.len() > MAX_NAMES {
        return Err(ServiceError::Limit(format!(
            "{} objects given; at most {MAX_NAMES} at once",
            objects.len()
        )));
    }
    SchemaGoals::compute(knowledge, objects).map_err(|e| ServiceError::Unprocessable(e.to_string()))
}

/// The JSON object of the `consor schemas --json` contract.
pub fn schema_goals_json(knowledge: &Knowledge, goals: &SchemaGoals) -> Value {
    let g = |s: Schema| goals.get(s).map(|p: &Partition| json!(p.names(knowledge)));
    json!({
        "class": g(Schema::Class),
        "utility": g(Schema::Utility),
        "affordance": g(Schema::Affordance),
        "ooe": g(Schema::Ooe),
        "aliased": goals.aliased,
    })
}
