//! Homes that remember: a scene arranged with what its home remembers, and what the
//! home is shown, told and made to forget. The same answers for `consor arrange
//! --home`, `consor home`, the `/v1/homes` routes and Python; the memory is kept by
//! [`consor_home::HomeStore`], the placement is `consor_evidence::memory`'s.

use crate::placer::ToExplain;
use crate::{Arrangement, Placer, ServiceError};
use consor_home::{HomeName, HomeStore, HomeSummary, MemoryLimits};
use consor_scene::memory::{MemorySource, Remembered};
use consor_scene::names::{ObjectName, ReceptacleName};
use consor_scene::{KeyStyle, NamedScene, Receptacle};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// What a home's memory added to an arrangement, and what the arrangement made it
/// remember.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct HomeNote {
    /// The home.
    pub name: String,
    /// Remembered objects counted as examples of receptacles in view, or as the table
    /// objects' own past places.
    pub recalled: usize,
    /// Memories not used because today's view shows the object elsewhere (today's view
    /// wins; they are forgotten).
    pub overridden: usize,
    /// Memories dropped by the home's limits in this update (the oldest first).
    pub evicted: usize,
}

/// A person's corrections: object → the receptacle it goes in.
#[derive(Debug, Clone, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct Corrections {
    /// Object name → receptacle name ("oat milk" → "door shelf").
    #[schema(value_type = std::collections::HashMap<String, String>)]
    pub corrections: indexmap::IndexMap<String, String>,
}

/// What an update of a home did.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Updated {
    /// The home.
    pub home: String,
    /// Memories written or removed.
    pub changed: usize,
    /// Memories dropped by the home's limits (the oldest first).
    pub evicted: usize,
}

/// One remembered object of a receptacle.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct RememberedObject {
    /// The object.
    pub object: String,
    /// `seen`, `placed` (by consor) or `corrected` (by a person).
    pub source: String,
    /// consor's probability, for `placed`.
    pub probability: Option<f64>,
    /// When it was last seen, placed or corrected there (Unix seconds).
    pub at: i64,
}

/// One receptacle of a home.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct ReceptacleView {
    /// Its name as last given.
    pub name: String,
    /// When it was last in view (Unix seconds); `null` when only placed into.
    pub last_seen: Option<i64>,
    /// What it is remembered to hold.
    pub objects: Vec<RememberedObject>,
    /// What it holds, inferred from its remembered objects by contrast with the other
    /// receptacles; `null` when nothing is remembered in it.
    pub rule: Option<String>,
}

/// What a home remembers (`GET /v1/homes/{home}`, `consor home show`).
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct HomeView {
    /// The home.
    pub name: String,
    /// When it was first written (Unix seconds).
    pub created: i64,
    /// When it was last written (Unix seconds).
    pub updated: i64,
    /// Its receptacles, by name.
    pub receptacles: Vec<ReceptacleView>,
    /// Memories the limits have dropped since the home was made (the oldest first).
    pub evicted: u64,
    /// The home's limits.
    #[schema(value_type = Object)]
    pub limits: MemoryLimits,
    /// Bytes of names it keeps, against `limits.bytes`.
    pub bytes: usize,
}

/// What was forgotten.
#[derive(Debug, Clone, PartialEq, Serialize, ToSchema)]
pub struct Forgotten {
    /// The home.
    pub home: String,
    /// `home`, `receptacle` or `object`.
    pub forgot: String,
    /// The receptacle or object forgotten; `null` for the whole home.
    pub name: Option<String>,
    /// Memories removed.
    pub removed: usize,
}

/// The memory a placement rests on, in words.
pub fn remembered_text(object: &str, m: &Remembered) -> String {
    let day = day_of(m.at);
    let own = consor_scene::names::home_key(object) == consor_scene::names::home_key(&m.object);
    match (own, m.source) {
        (true, MemorySource::Seen) => format!(
            "remembered: the {} was in the {} on {day}",
            m.object, m.receptacle
        ),
        (true, MemorySource::Corrected) => format!(
            "remembered: a person said the {} goes in the {} on {day}",
            m.object, m.receptacle
        ),
        (true, MemorySource::Placed) => format!(
            "remembered: consor put the {} in the {} on {day}",
            m.object, m.receptacle
        ),
        (false, _) => format!(
            "remembered: the {} held the {} on {day}",
            m.receptacle, m.object
        ),
    }
}

/// `MM-DD` of a Unix time (UTC).
fn day_of(at: i64) -> String {
    match time::OffsetDateTime::from_unix_timestamp(at) {
        Ok(t) => format!("{:02}-{:02}", u8::from(t.month()), t.day()),
        Err(_) => "an unknown day".into(),
    }
}

/// A Unix time as `YYYY-MM-DD HH:MM` (UTC).
pub fn when(at: i64) -> String {
    match time::OffsetDateTime::from_unix_timestamp(at) {
        Ok(t) => format!(
            "{:04}-{:02}-{:02} {:02}:{:02}",
            t.year(),
            u8::from(t.month()),
            t.day(),
            t.hour(),
            t.minute()
        ),
        Err(_) => format!("{at} (not a time)"),
    }
}

/// Now, in Unix seconds.
pub fn now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64)
}

impl Placer {
    /// Puts every table object of `initial` away with what `home` remembers, then
    /// remembers today's view and the placements made (one transaction). Only
    /// consor-evidence reads a home's memory.
    pub fn arrange_for_home(
        &self,
        initial: &NamedScene,
        ask_below: Option<f64>,
        store: &HomeStore,
        home: &HomeName,
        now: i64,
    ) -> Result<Arrangement, ServiceError> {
        self.check(initial, ask_below)?;
        let Some((affinity, weights, memory)) = self.method.memory() else {
            return Err(ServiceError::Unprocessable(
                "a home's memory is read by consor-evidence only; arrange with it (the \
                 default) or without a home"
                    .into(),
            ));
        };
        if initial.key_style() == KeyStyle::Numbered {
            return Err(ServiceError::Unprocessable(
                "a home remembers receptacles by name, and this scene numbers them \
                 (\"1\"..\"k\"); name the receptacles"
                    .into(),
            ));
        }
        // What the scene can use: its receptacles' rows, and where the objects in view
        // were remembered before (today's view overrides those).
        let view = view_of(initial)?;
        let receptacles: Vec<ReceptacleName> = view.iter().map(|(r, _)| r.clone()).collect();
        let in_view: Vec<ObjectName> = view.iter().flat_map(|(_, o)| o.clone()).collect();
        let remembered = store.remembered_about(home, &receptacles, &in_view)?;
        let placer = consor_evidence::EvidencePlacer::new(&self.vocabulary, affinity, weights);
        let placed = placer.place_remembering(initial, &remembered, now, memory)?;
        let recalled = placed.recall.added.iter().map(Vec::len).sum::<usize>()
            + placed.recall.own.iter().flatten().flatten().count();
        let mut arrangement = self.explained(ToExplain {
            scene: initial,
            evidence: &placed.recall.scene,
            raw: placed.placement.choices,
            rules: Some(placed.placement.rules),
            rests_on: Some(&placed.rests_on),
            ask_below,
        })?;
        let placements = arrangement
            .placements
            .iter()
            .map(|p| {
                Ok((
                    ObjectName::new(&p.object)?,
                    view[p.receptacle].0.clone(),
                    p.probability.unwrap_or(0.0),
                ))
            })
            .collect::<Result<Vec<_>, ServiceError>>()?;
        let recorded = store.record_arrangement(home, &view, &placements, now)?;
        arrangement.home = Some(HomeNote {
            name: home.to_string(),
            recalled,
            overridden: placed.recall.overridden,
            evicted: recorded.evicted,
        });
        Ok(arrangement)
    }

    /// What `home` remembers, with each receptacle's rule inferred from its remembered
    /// objects; `None` for a home never written.
    pub fn home_view(
        &self,
        store: &HomeStore,
        home: &HomeName,
    ) -> Result<Option<HomeView>, ServiceError> {
        let Some(summary) = store.summary(home)? else {
            return Ok(None);
        };
        let rules = self.remembered_rules(&summary)?;
        Ok(Some(HomeView {
            name: summary.name,
            created: summary.created,
            updated: summary.updated,
            receptacles: summary
                .receptacles
                .into_iter()
                .zip(rules)
                .map(|(r, rule)| ReceptacleView {
                    name: r.name,
                    last_seen: r.last_seen,
                    objects: r
                        .objects
                        .into_iter()
                        .map(|m| RememberedObject {
                            object: m.object,
                            source: m.source.as_str().to_string(),
                            probability: m.probability,
                            at: m.at,
                        })
                        .collect(),
                    rule,
                })
                .collect(),
            evicted: summary.evicted,
            limits: summary.limits,
            bytes: summary.bytes,
        }))
    }

    /// Each receptacle's rule from what it is remembered to hold.
    fn remembered_rules(&self, summary: &HomeSummary) -> Result<Vec<Option<String>>, ServiceError> {
        let receptacles: Vec<Receptacle> = summary
            .receptacles
            .iter()
            .map(|r| Receptacle {
                name: r.name.clone(),
                objects: r.objects.iter().map(|m| m.object.clone()).collect(),
            })
            .collect();
        if receptacles.iter().all(|r| r.objects.is_empty()) {
            return Ok(vec![None; receptacles.len()]);
        }
        let Ok(scene) = NamedScene::new(receptacles, Vec::new()) else {
            return Ok(vec![None; summary.receptacles.len()]);
        };
        Ok(consor_evidence::scene_rules(&self.vocabulary, &scene)?
            .into_iter()
            .map(|r| r.map(|r| r.description))
            .collect())
    }
}

/// Records a person's corrections of `home` at `now`.
pub fn correct(
    store: &HomeStore,
    home: &HomeName,
    corrections: &Corrections,
    now: i64,
) -> Result<Updated, ServiceError> {
    if corrections.corrections.is_empty() {
        return Err(ServiceError::Unprocessable(
            "no corrections given: send {\"corrections\": {\"object\": \"receptacle\"}}".into(),
        ));
    }
    let pairs = corrections
        .corrections
        .iter()
        .map(|(o, r)| Ok((ObjectName::new(o)?, ReceptacleName::new(r)?)))
        .collect::<Result<Vec<_>, ServiceError>>()?;
    let recorded = store.record_corrections(home, &pairs, now)?;
    Ok(Updated {
        home: home.to_string(),
        changed: recorded.rows,
        evicted: recorded.evicted,
    })
}

/// What may be forgotten of a home.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Forget {
    /// Everything.
    Home,
    /// One receptacle and what it is remembered to hold.
    Receptacle(ReceptacleName),
    /// One object, wherever it is remembered.
    Object(ObjectName),
}

impl Forget {
    /// One receptacle, if `name` is a receptacle's name.
    pub fn receptacle(name: &str) -> Result<Forget, ServiceError> {
        Ok(Forget::Receptacle(ReceptacleName::new(name)?))
    }

    /// One object, if `name` is an object's name.
    pub fn object(name: &str) -> Result<Forget, ServiceError> {
        Ok(Forget::Object(ObjectName::new(name)?))
    }
}

/// Forgets part or all of `home`; `None` when the home was never written.
pub fn forget(
    store: &HomeStore,
    home: &HomeName,
    what: &Forget,
) -> Result<Option<Forgotten>, ServiceError> {
    if store.summary(home)?.is_none() {
        return Ok(None);
    }
    let (forgot, name, removed) = match what {
        Forget::Home => {
            let removed = store.remembered(home)?.len();
            store.forget_home(home)?;
            ("home", None, removed)
        }
        Forget::Receptacle(r) => (
            "receptacle",
            Some(r.to_string()),
            store.forget_receptacle(home, r)?,
        ),
        Forget::Object(o) => ("object", Some(o.to_string()), store.forget_object(home, o)?),
    };
    Ok(Some(Forgotten {
        home: home.to_string(),
        forgot: forgot.into(),
        name,
        removed,
    }))
}

/// Whether `home` remembers `what`: the home at all, a receptacle of it (an empty one
/// too) or an object in any of its receptacles, names matched by
/// [`consor_home::home_key`].
pub fn remembers(store: &HomeStore, home: &HomeName, what: &Forget) -> Result<bool, ServiceError> {
    let Some(summary) = store.summary(home)? else {
        return Ok(false);
    };
    Ok(match what {
        Forget::Home => true,
        Forget::Receptacle(r) => {
            let key = r.key();
            summary
                .receptacles
                .iter()
                .any(|x| consor_home::home_key(&x.name) == key)
        }
        Forget::Object(o) => {
            let key = o.key();
            summary
                .receptacles
                .iter()
                .flat_map(|r| &r.objects)
                .any(|m| consor_home::home_key(&m.object) == key)
        }
    })
}

/// [`forget`], but `None` also when the home does not remember the receptacle or
/// object (`DELETE /v1/homes/...` answers 404 then). The names were checked when the
/// [`Forget`] was made ([`Forget::receptacle`], [`Forget::object`]).
pub fn forget_remembered(
    store: &HomeStore,
    home: &HomeName,
    what: &Forget,
) -> Result<Option<Forgotten>, ServiceError> {
    let known = remembers(store, home, what)?;
    let forgotten = forget(store, home, what)?;
    Ok(forgotten.filter(|_| known))
}

/// A scene's receptacles as the view a home remembers.
fn view_of(scene: &NamedScene) -> Result<Vec<(ReceptacleName, Vec<ObjectName>)>, ServiceError> {
    Ok(consor_home::view_of_receptacles(scene.receptacles())?)
}
