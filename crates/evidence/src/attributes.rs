//! Properties a name states in words: colour (hue, lightness, warmth), material and
//! size. An embedding of "navy wool sock" is mostly about socks; these read the words
//! people use for the properties households sort by.
//!
//! Written by hand: no crate maps household colour, material and size words to
//! these groups. Only what the name says is read; a "Weck jar" has no material here.

/// A property a receptacle's objects may share.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Dimension {
    /// Colour family: red, blue, black, …
    Hue,
    /// Dark or light colour.
    Lightness,
    /// Warm, cool or neutral colour.
    Warmth,
    /// What the object is made of.
    Material,
    /// Large or small.
    Size,
}

impl Dimension {
    /// Every dimension, in the order rules are looked for.
    pub const ALL: [Dimension; 5] = [
        Dimension::Hue,
        Dimension::Lightness,
        Dimension::Warmth,
        Dimension::Material,
        Dimension::Size,
    ];

    /// How a rule over this dimension is said, for value `value`.
    pub fn describe(self, value: &str) -> String {
        match self {
            Dimension::Hue => format!("{value} things"),
            Dimension::Lightness => format!("{value}-coloured things"),
            Dimension::Warmth => format!("{value} colours"),
            Dimension::Material => format!("things made of {value}"),
            Dimension::Size => format!("{value} things"),
        }
    }
}

/// (word, hue) for colour words; the hue's lightness and warmth follow from it.
const HUES: &[(&str, &str)] = &[
    ("red", "red"),
    ("crimson", "red"),
    ("scarlet", "red"),
    ("maroon", "red"),
    ("burgundy", "red"),
    ("cherry", "red"),
    ("ruby", "red"),
    ("orange", "orange"),
    ("coral", "orange"),
    ("rust", "orange"),
    ("tangerine", "orange"),
    ("yellow", "yellow"),
    ("gold", "yellow"),
    ("golden", "yellow"),
    ("mustard", "yellow"),
    ("lemon", "yellow"),
    ("green", "green"),
    ("olive", "green"),
    ("lime", "green"),
    ("mint", "green"),
    ("emerald", "green"),
    ("sage", "green"),
    ("forest", "green"),
    ("teal", "green"),
    ("blue", "blue"),
    ("navy", "blue"),
    ("turquoise", "blue"),
    ("indigo", "blue"),
    ("cobalt", "blue"),
    ("denim", "blue"),
    ("aqua", "blue"),
    ("cyan", "blue"),
    ("sky", "blue"),
    ("purple", "purple"),
    ("violet", "purple"),
    ("lavender", "purple"),
    ("lilac", "purple"),
    ("plum", "purple"),
    ("mauve", "purple"),
    ("pink", "pink"),
    ("magenta", "pink"),
    ("fuchsia", "pink"),
    ("rose", "pink"),
    ("blush", "pink"),
    ("brown", "brown"),
    ("tan", "brown"),
    ("chocolate", "brown"),
    ("espresso", "brown"),
    ("camel", "brown"),
    ("khaki", "brown"),
    ("black", "black"),
    ("jet", "black"),
    ("ebony", "black"),
    ("onyx", "black"),
    ("white", "white"),
    ("ivory", "white"),
    ("cream", "white"),
    ("beige", "white"),
    ("eggshell", "white"),
    ("gray", "gray"),
    ("grey", "gray"),
    ("charcoal", "gray"),
    ("silver", "gray"),
    ("slate", "gray"),
];

/// Words that make a colour dark or light whatever its hue.
const DARK_WORDS: &[&str] = &[
    "dark", "deep", "navy", "charcoal", "maroon", "burgundy", "espresso", "ebony", "jet", "onyx",
    "forest", "indigo", "olive", "plum",
];
const LIGHT_WORDS: &[&str] = &[
    "light", "pale", "pastel", "baby", "ivory", "cream", "beige", "eggshell", "lavender", "lilac",
    "mint", "sky", "blush",
];

fn lightness_of_hue(hue: &str) -> Option<&'static str> {
    match hue {
        "black" | "brown" | "gray" => Some("dark"),
        "white" | "yellow" => Some("light"),
        _ => None,
    }
}

fn warmth_of_hue(hue: &str) -> &'static str {
    match hue {
        "red" | "orange" | "yellow" | "pink" => "warm",
        "green" | "blue" | "purple" => "cool",
        _ => "neutral",
    }
}

/// (word, material).
const MATERIALS: &[(&str, &str)] = &[
    ("glass", "glass"),
    ("crystal", "glass"),
    ("pyrex", "glass"),
    ("plastic", "plastic"),
    ("acrylic", "plastic"),
    ("polycarbonate", "plastic"),
    ("melamine", "plastic"),
    ("tupperware", "plastic"),
    ("vinyl", "plastic"),
    ("metal", "metal"),
    ("steel", "metal"),
    ("stainless", "metal"),
    ("aluminum", "metal"),
    ("aluminium", "metal"),
    ("iron", "metal"),
    ("copper", "metal"),
    ("brass", "metal"),
    ("tin", "metal"),
    ("chrome", "metal"),
    ("pewter", "metal"),
    ("enamel", "metal"),
    ("wood", "wood"),
    ("wooden", "wood"),
    ("bamboo", "wood"),
    ("oak", "wood"),
    ("walnut", "wood"),
    ("pine", "wood"),
    ("teak", "wood"),
    ("maple", "wood"),
    ("birch", "wood"),
    ("acacia", "wood"),
    ("olivewood", "wood"),
    ("ceramic", "ceramic"),
    ("porcelain", "ceramic"),
    ("stoneware", "ceramic"),
    ("earthenware", "ceramic"),
    ("terracotta", "ceramic"),
    ("clay", "ceramic"),
    ("china", "ceramic"),
    ("cotton", "fabric"),
    ("linen", "fabric"),
    ("wool", "fabric"),
    ("woolen", "fabric"),
    ("woollen", "fabric"),
    ("merino", "fabric"),
    ("silk", "fabric"),
    ("polyester", "fabric"),
    ("fleece", "fabric"),
    ("cashmere", "fabric"),
    ("flannel", "fabric"),
    ("felt", "fabric"),
    ("knit", "fabric"),
    ("plush", "fabric"),
    ("canvas", "fabric"),
    ("paper", "paper"),
    ("cardboard", "paper"),
    ("leather", "leather"),
    ("suede", "leather"),
    ("rubber", "rubber"),
    ("silicone", "silicone"),
];

/// (word, size).
const SIZES: &[(&str, &str)] = &[
    ("large", "large"),
    ("big", "large"),
    ("giant", "large"),
    ("jumbo", "large"),
    ("oversized", "large"),
    ("huge", "large"),
    ("tall", "large"),
    ("bulk", "large"),
    ("family", "large"),
    ("xl", "large"),
    ("king", "large"),
    ("queen", "large"),
    ("full", "large"),
    ("small", "small"),
    ("mini", "small"),
    ("little", "small"),
    ("tiny", "small"),
    ("short", "small"),
    ("travel", "small"),
    ("pocket", "small"),
    ("miniature", "small"),
    ("petite", "small"),
    ("crib", "small"),
    ("twin", "small"),
    ("sample", "small"),
];

fn lookup(table: &[(&str, &'static str)], word: &str) -> Option<&'static str> {
    table.iter().find(|(w, _)| *w == word).map(|(_, v)| *v)
}

/// The value a name states for `dimension`, if it states one (the first such word;
/// several different ones, as in "red and blue", state none).
pub fn value(name: &str, dimension: Dimension) -> Option<&'static str> {
    let ws = consor_knowledge::name_words(name);
    let one = |found: Vec<&'static str>| -> Option<&'static str> {
        let first = *found.first()?;
        found.iter().all(|v| *v == first).then_some(first)
    };
    match dimension {
        Dimension::Hue => one(ws.iter().filter_map(|w| lookup(HUES, w)).collect()),
        Dimension::Lightness => {
            let marked: Vec<&'static str> = ws
                .iter()
                .filter_map(|w| {
                    if DARK_WORDS.contains(&w.as_str()) {
                        Some("dark")
                    } else if LIGHT_WORDS.contains(&w.as_str()) {
                        Some("light")
                    } else {
                        None
                    }
                })
                .collect();
            if let Some(v) = one(marked.clone()) {
                return Some(v);
            }
            if !marked.is_empty() {
                return None;
            }
            value(name, Dimension::Hue).and_then(lightness_of_hue)
        }
        Dimension::Warmth => value(name, Dimension::Hue).map(warmth_of_hue),
        Dimension::Material => one(ws.iter().filter_map(|w| lookup(MATERIALS, w)).collect()),
        Dimension::Size => one(ws.iter().filter_map(|w| lookup(SIZES, w)).collect()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_state_their_colour_material_and_size() {
        assert_eq!(value("navy wool sock", Dimension::Hue), Some("blue"));
        assert_eq!(value("navy wool sock", Dimension::Lightness), Some("dark"));
        assert_eq!(value("navy wool sock", Dimension::Material), Some("fabric"));
        assert_eq!(
            value("light blue shirt", Dimension::Lightness),
            Some("light")
        );
        assert_eq!(value("red mug", Dimension::Warmth), Some("warm"));
        assert_eq!(value("teal towel", Dimension::Warmth), Some("cool"));
        assert_eq!(
            value("stainless steel pot", Dimension::Material),
            Some("metal")
        );
        assert_eq!(value("big stuffed bear", Dimension::Size), Some("large"));
        // Two colours state none; no colour word states none.
        assert_eq!(value("red and blue ball", Dimension::Hue), None);
        assert_eq!(value("Weck jar", Dimension::Material), None);
        assert_eq!(value("sock", Dimension::Lightness), None);
    }
}
