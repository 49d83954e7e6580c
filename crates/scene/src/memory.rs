//! What a home remembers of where things were: the input that placement for a home
//! adds to today's scene. Kept by `consor-home`, read by the evidence placement.

use serde::{Deserialize, Serialize};

/// How a remembered location became known, from the weakest to the strongest.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MemorySource {
    /// consor placed it there (with a probability), and nobody has said otherwise.
    Placed,
    /// It was seen there in a scene.
    Seen,
    /// A person said it goes there (a correction, or a confirmation of a placement).
    Corrected,
}

impl MemorySource {
    /// Its name in JSON and in the store.
    pub fn as_str(self) -> &'static str {
        match self {
            MemorySource::Placed => "placed",
            MemorySource::Seen => "seen",
            MemorySource::Corrected => "corrected",
        }
    }

    /// The source named `name` (`placed`, `seen`, `corrected`).
    pub fn parse(name: &str) -> Option<MemorySource> {
        match name {
            "placed" => Some(MemorySource::Placed),
            "seen" => Some(MemorySource::Seen),
            "corrected" => Some(MemorySource::Corrected),
            _ => None,
        }
    }
}

/// One remembered location: an object in a receptacle, since when, and how it is known.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Remembered {
    /// The object's name as last given.
    pub object: String,
    /// The receptacle's name as last given.
    pub receptacle: String,
    /// How it became known.
    pub source: MemorySource,
    /// consor's probability, for [`MemorySource::Placed`].
    pub probability: Option<f64>,
    /// When it was last seen, placed or corrected there (Unix seconds).
    pub at: i64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_match_whatever_their_case_and_spacing() {
        use crate::names::home_key;
        assert_eq!(home_key("  Top   Drawer "), "top drawer");
        assert_eq!(home_key("Oat milk"), home_key("oat  MILK"));
        assert_ne!(home_key("oat milk"), home_key("oatmilk"));
    }

    #[test]
    fn sources_read_back_their_own_names() {
        for s in [
            MemorySource::Placed,
            MemorySource::Seen,
            MemorySource::Corrected,
        ] {
            assert_eq!(MemorySource::parse(s.as_str()), Some(s));
        }
        assert_eq!(MemorySource::parse("guessed"), None);
        assert!(
            MemorySource::Corrected > MemorySource::Seen
                && MemorySource::Seen > MemorySource::Placed
        );
    }
}
