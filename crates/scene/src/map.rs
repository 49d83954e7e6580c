//! Types read from a JSON object by hand, inside serde's `visit_map`, so that
//! serde_json attaches the line and column to the errors raised there. The visitor
//! boilerplate is written once here: a type implements [`FromJsonMap`] and gets its
//! `Deserialize` from [`deserialize_via_map!`](crate::deserialize_via_map).

use serde::de::{MapAccess, Visitor};
use serde::Deserializer;
use std::fmt;
use std::marker::PhantomData;

/// A type read from a JSON object by hand.
pub trait FromJsonMap<'de>: Sized {
    /// What the input should be, for serde's "invalid type" messages.
    const EXPECTING: &'static str;
    /// Reads the object.
    fn from_map<A: MapAccess<'de>>(map: A) -> Result<Self, A::Error>;
}

struct MapVisitor<T>(PhantomData<T>);

impl<'de, T: FromJsonMap<'de>> Visitor<'de> for MapVisitor<T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(T::EXPECTING)
    }

    fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<T, A::Error> {
        T::from_map(map)
    }
}

/// `Deserialize::deserialize` of a [`FromJsonMap`] type.
pub fn deserialize_map<'de, D: Deserializer<'de>, T: FromJsonMap<'de>>(
    d: D,
) -> Result<T, D::Error> {
    d.deserialize_map(MapVisitor(PhantomData))
}

/// Implements `serde::Deserialize` for a [`FromJsonMap`] type.
#[macro_export]
macro_rules! deserialize_via_map {
    ($t:ty) => {
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                $crate::map::deserialize_map(d)
            }
        }
    };
}

/// The one rule for null in consor's input: a key holds a value or is left out; null
/// is refused wherever it appears. Serde reads an `Option` field's null as absent, so
/// optional keys are read through this:
/// `#[serde(default, deserialize_with = "consor_scene::map::optional")]`.
pub fn optional<'de, D: Deserializer<'de>, T: serde::Deserialize<'de>>(
    d: D,
) -> Result<Option<T>, D::Error> {
    not_null(d).map(Some)
}

/// A value read with null refused, in the words of [`optional`].
pub fn not_null<'de, D: Deserializer<'de>, T: serde::Deserialize<'de>>(
    d: D,
) -> Result<T, D::Error> {
    match <Option<T> as serde::Deserialize>::deserialize(d)? {
        Some(v) => Ok(v),
        None => Err(serde::de::Error::custom(
            "null for an optional key: give a value, or leave the key out",
        )),
    }
}

/// A value that may be left out but is not null when given: read with [`not_null`]
/// (for keys read by hand, as `map.next_value::<NotNull<T>>()`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NotNull<T>(pub T);

impl<'de, T: serde::Deserialize<'de>> serde::Deserialize<'de> for NotNull<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        not_null(d).map(NotNull)
    }
}
