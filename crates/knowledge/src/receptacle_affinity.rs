//! How well an object suits a receptacle, from its name alone: learned from the
//! Housekeep crowd votes (Kant et al., ECCV 2022, MIT; `data/housekeep-votes.json`:
//! for 137 object categories, how many of 10 annotators accepted each room and
//! receptacle) and the names' embeddings.
//!
//! For an object, the annotated categories nearest by embedding cosine vote with
//! softmax weights; its affinity to a receptacle named like Housekeep's
//! ("kitchen 0 fridge", "bedroom 1 shelf 2", "None counter") is the weighted share of
//! annotators who accepted that room and receptacle (any room when the name gives
//! none). Names that are not of that form get no affinity.

use crate::open::Vocabulary;
use crate::KnowledgeError;
use serde::Deserialize;
use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

const VOTES: &str = include_str!("../../../data/housekeep-votes.json");
const VOTES_FILE: &str = "data/housekeep-votes.json";
/// Annotated categories that vote. With [`TEMPERATURE`], chosen on Housekeep val with
/// each object's own category left out (macro accuracy of `consor eval --method
/// affinity`): 3 / 0.05 → 44.8 %, 5 / 0.05 → 45.1, 10 / 0.05 → 46.0, 10 / 0.1 → 46.9,
/// 10 / 0.2 → 47.8, 10 / 0.5 → 47.1, 20 / 0.1 → 46.7, 40 / 0.2 → 46.3 %.
const NEIGHBOURS: usize = 10;
/// Softmax temperature of their weights.
const TEMPERATURE: f32 = 0.2;

/// The crowd votes as shipped: for each annotated category, how many of 10 annotators
/// accepted each `room|receptacle` place.
#[derive(Debug, Deserialize)]
pub struct HousekeepVotes {
    /// Every `room|receptacle` place that was offered, in the file's order.
    pub room_receptacles: Vec<String>,
    /// Per category, place → accepting annotators (of 10).
    pub votes: BTreeMap<String, BTreeMap<String, u32>>,
}

impl HousekeepVotes {
    /// The shipped votes (`data/housekeep-votes.json`), parsed: the one parser of that
    /// file.
    pub fn builtin() -> Result<HousekeepVotes, KnowledgeError> {
        serde_json::from_str(VOTES).map_err(|e| KnowledgeError::Invalid {
            what: VOTES_FILE.to_string(),
            problem: e.to_string(),
        })
    }
}

/// A place of the votes file: a room and a kind of receptacle in it (written
/// `room|receptacle` there).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct HousekeepPlace {
    /// The room ("kitchen").
    pub room: String,
    /// The kind of receptacle ("fridge").
    pub receptacle: String,
}

impl HousekeepPlace {
    /// Reads `room|receptacle`; `None` without the bar.
    pub fn parse(key: &str) -> Option<HousekeepPlace> {
        let (room, receptacle) = key.split_once('|')?;
        Some(HousekeepPlace {
            room: room.to_string(),
            receptacle: receptacle.to_string(),
        })
    }
}

/// The crowd votes with the annotated categories' embeddings.
pub struct ReceptacleAffinity {
    categories: Vec<String>,
    embeddings: Vec<Arc<[f32]>>,
    /// Per category, `room|receptacle` → share of annotators (0..1).
    shares: Vec<BTreeMap<HousekeepPlace, f64>>,
    rooms: BTreeSet<String>,
    receptacles: BTreeSet<String>,
}

impl std::fmt::Debug for ReceptacleAffinity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "ReceptacleAffinity({} categories)",
            self.categories.len()
        )
    }
}

/// The annotated Housekeep categories, in the votes file's order.
pub fn housekeep_categories() -> Result<Vec<String>, KnowledgeError> {
    Ok(HousekeepVotes::builtin()?.votes.into_keys().collect())
}

impl ReceptacleAffinity {
    /// The shipped votes, their categories embedded with `vocabulary`.
    pub fn builtin(vocabulary: &Vocabulary) -> Result<ReceptacleAffinity, KnowledgeError> {
        let raw = HousekeepVotes::builtin()?;
        let categories: Vec<String> = raw.votes.keys().cloned().collect();
        // Shipped with the anchor embeddings (tools/convert-minilm's embed-anchors), so
        // that a start does not embed 137 names; computed when that file is stale.
        let embeddings = match crate::open::shipped_embeddings(vocabulary.model(), &categories) {
            Some(e) => e,
            None => {
                let refs: Vec<&str> = categories.iter().map(String::as_str).collect();
                vocabulary.embed(&refs)?
            }
        };
        let shares = raw
            .votes
            .values()
            .map(|v| {
                v.iter()
                    .filter_map(|(k, n)| Some((HousekeepPlace::parse(k)?, f64::from(*n) / 10.0)))
                    .collect()
            })
            .collect();
        let places: Vec<HousekeepPlace> = raw
            .room_receptacles
            .iter()
            .filter_map(|k| HousekeepPlace::parse(k))
            .collect();
        Ok(ReceptacleAffinity {
            rooms: places.iter().map(|p| p.room.clone()).collect(),
            receptacles: places.into_iter().map(|p| p.receptacle).collect(),
            categories,
            embeddings,
            shares,
        })
    }

    /// Splits a Housekeep-style receptacle name into room (if any) and receptacle kind:
    /// "kitchen 0 counter 3" → (kitchen, counter), "None counter" → (None, counter).
    pub fn parse_receptacle(&self, name: &str) -> Option<(Option<String>, String)> {
        let words: Vec<&str> = name.split_whitespace().collect();
        let cut = words
            .iter()
            .position(|w| w.chars().all(|c| c.is_ascii_digit()) || *w == "None")?;
        let room = words[..cut].join(" ");
        let rest: Vec<&str> = words[cut + 1..]
            .iter()
            .copied()
            .filter(|w| !w.chars().all(|c| c.is_ascii_digit()))
            .collect();
        let kind = rest.join(" ");
        if !self.receptacles.contains(&kind) {
            return None;
        }
        let room = (words[cut] != "None" && self.rooms.contains(&room)).then_some(room);
        Some((room, kind))
    }

    /// The annotated categories that vote for an object (its embedding), with their
    /// softmax weights summing to 1; categories named `exclude` do not vote
    /// (leave-one-out). Computed once per object, used for every receptacle.
    pub fn voters(&self, object: &[f32], exclude: Option<&str>) -> Voters {
        let mut near: Vec<(usize, f32)> = self
            .embeddings
            .iter()
            .enumerate()
            .filter(|(i, _)| Some(self.categories[*i].as_str()) != exclude)
            .map(|(i, e)| (i, consor_embed::cosine(object, e)))
            .collect();
        near.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        near.truncate(NEIGHBOURS);
        let top = near.first().map_or(0.0, |x| x.1);
        let weights: Vec<f64> = near
            .iter()
            .map(|(_, c)| f64::from(((c - top) / TEMPERATURE).exp()))
            .collect();
        let total: f64 = weights.iter().sum();
        Voters(
            near.iter()
                .zip(weights)
                .map(|((i, _), w)| (*i, w / total))
                .collect(),
        )
    }

    /// The voters' affinity to a receptacle name; `None` when the name is not
    /// Housekeep-style.
    pub fn affinity_of(&self, voters: &Voters, receptacle: &str) -> Option<f64> {
        let (room, kind) = self.parse_receptacle(receptacle)?;
        let share = |i: usize| -> f64 {
            match &room {
                Some(r) => self.shares[i]
                    .get(&HousekeepPlace {
                        room: r.clone(),
                        receptacle: kind.clone(),
                    })
                    .copied()
                    .unwrap_or(0.0),
                None => self.shares[i]
                    .iter()
                    .filter(|(p, _)| p.receptacle == kind)
                    .map(|(_, s)| *s)
                    .fold(0.0, f64::max),
            }
        };
        Some(voters.0.iter().map(|(i, w)| w * share(*i)).sum())
    }

    /// Affinity of an object (its embedding) to a receptacle name; `None` when the name
    /// is not Housekeep-style. Categories named `exclude` do not vote (leave-one-out).
    pub fn affinity(&self, object: &[f32], receptacle: &str, exclude: Option<&str>) -> Option<f64> {
        self.parse_receptacle(receptacle)?;
        self.affinity_of(&self.voters(object, exclude), receptacle)
    }
}

/// The annotated categories voting for one object, with their weights.
#[derive(Debug, Clone)]
pub struct Voters(Vec<(usize, f64)>);
