//! The continuous style space ParamNet learns: procedural garments with every style parameter
//! drawn from a seeded generator, and whole regions of the space held out as the test styles,
//! so that a test asks for interpolation (half sleeves between short and long ones, capri
//! lengths) and some extrapolation (looser than anything in training), never for near-copies.
//!
//! A style is named `style/KIND_SPLIT_INDEX` (`style/upper_test_0007`) and is rebuilt from that
//! name alone: the draw for index `i` is seeded by (`STYLE_SEED`, kind, split, `i`).

use crate::garment::GarmentKind;
use crate::garment::procedural::ProceduralSpec;
use crate::{Error, Result};
use rand::{Rng, SeedableRng};

/// The seed of the style space.
pub const STYLE_SEED: u64 = 2026;

/// Which side of the held-out regions a style is drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StyleSplit {
    /// Outside every held-out region.
    Train,
    /// Inside a held-out region.
    Test,
}

impl StyleSplit {
    fn name(self) -> &'static str {
        match self {
            StyleSplit::Train => "train",
            StyleSplit::Test => "test",
        }
    }
}

/// One draw from the whole space of `kind` (both splits).
pub fn sample(kind: GarmentKind, rng: &mut impl Rng) -> ProceduralSpec {
    match kind {
        GarmentKind::Upper => ProceduralSpec::Upper {
            // One top in ten is sleeveless; the rest cover the whole range.
            sleeve: if rng.random_bool(0.1) {
                0.0
            } else {
                rng.random_range(0.0..1.0)
            },
            hem: rng.random_range(0.0..0.8),
            opening: rng.random_bool(0.35).then(|| rng.random_range(0.01..0.08)),
            looseness: rng.random_range(0.003..0.035),
            sleeve_ease: rng.random_range(0.0..0.03),
            neckline: rng.random_range(0.0..0.12),
            hem_flare: rng.random_range(0.0..0.05),
        },
        GarmentKind::Lower => ProceduralSpec::Pants {
            leg: rng.random_range(0.2..1.0),
            looseness: rng.random_range(0.003..0.035),
            leg_flare: rng.random_range(0.0..0.06),
            rise: rng.random_range(-0.05..0.04),
        },
        GarmentKind::Skirt => ProceduralSpec::Skirt {
            length: rng.random_range(0.25..1.0),
            flare: rng.random_range(0.0..1.0),
            drop: rng.random_range(0.0..0.06),
        },
        GarmentKind::Jumpsuit => ProceduralSpec::Jumpsuit {
            sleeve: rng.random_range(0.0..1.0),
            leg: rng.random_range(0.3..1.0),
            looseness: rng.random_range(0.003..0.025),
            neckline: rng.random_range(0.0..0.1),
            leg_flare: rng.random_range(0.0..0.04),
        },
    }
}

/// Whether a style lies in a held-out region: half sleeves (0.35–0.5) or tops looser than
/// 31 mm; capri legs (0.5–0.62) or legs flared over 48 mm; skirts of 0.55–0.65 length or
/// flare over 0.88; jumpsuits with half sleeves or capri legs.
pub fn held_out(spec: &ProceduralSpec) -> bool {
    match *spec {
        ProceduralSpec::Upper {
            sleeve, looseness, ..
        } => (0.35..0.5).contains(&sleeve) || looseness > 0.031,
        ProceduralSpec::Pants { leg, leg_flare, .. } => {
            (0.5..0.62).contains(&leg) || leg_flare > 0.048
        }
        ProceduralSpec::Skirt { length, flare, .. } => {
            (0.55..0.65).contains(&length) || flare > 0.88
        }
        ProceduralSpec::Jumpsuit { sleeve, leg, .. } => {
            (0.35..0.5).contains(&sleeve) || (0.5..0.62).contains(&leg)
        }
    }
}

/// The split a style belongs to.
pub fn split_of(spec: &ProceduralSpec) -> StyleSplit {
    if held_out(spec) {
        StyleSplit::Test
    } else {
        StyleSplit::Train
    }
}

/// The `index`-th style of `kind` in `split`: the first draw of its own seeded stream that
/// lands in the split.
pub fn style(kind: GarmentKind, split: StyleSplit, index: usize) -> ProceduralSpec {
    let tag = (kind as u64) << 56 | (split as u64) << 48 | index as u64;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
        STYLE_SEED ^ tag.wrapping_mul(0x9E37_79B9_7F4A_7C15),
    );
    loop {
        let s = sample(kind, &mut rng);
        if split_of(&s) == split {
            return s;
        }
    }
}

/// The name of a style.
pub fn style_name(kind: GarmentKind, split: StyleSplit, index: usize) -> String {
    format!("style/{}_{}_{index:04}", kind.name(), split.name())
}

/// Styles `range` of `kind` in `split`, `(name, spec)`.
pub fn styles(
    kind: GarmentKind,
    split: StyleSplit,
    range: std::ops::Range<usize>,
) -> Vec<(String, ProceduralSpec)> {
    range
        .map(|i| (style_name(kind, split, i), style(kind, split, i)))
        .collect()
}

/// The kind, split and index a style name stands for (`style/upper_test_0007`).
pub fn parse_style_index(name: &str) -> Result<(GarmentKind, StyleSplit, usize)> {
    let bad = || {
        Error::InvalidArgument(format!(
            "style `{name}`: expected style/KIND_SPLIT_INDEX, e.g. style/upper_test_0007"
        ))
    };
    let rest = name.strip_prefix("style/").ok_or_else(bad)?;
    let mut parts = rest.split('_');
    let (kind, split, index) = (
        parts.next().ok_or_else(bad)?,
        parts.next().ok_or_else(bad)?,
        parts.next().ok_or_else(bad)?,
    );
    if parts.next().is_some() {
        return Err(bad());
    }
    let kind = GarmentKind::parse(kind)?;
    let split = match split {
        "train" => StyleSplit::Train,
        "test" => StyleSplit::Test,
        _ => return Err(bad()),
    };
    let index: usize = index.parse().map_err(|_| bad())?;
    if index >= 1_000_000 {
        return Err(Error::InvalidArgument(format!(
            "style `{name}`: index {index} is beyond the space's 1,000,000 a kind"
        )));
    }
    Ok((kind, split, index))
}

/// The style a name stands for (`style/upper_test_0007`), with its canonical name.
pub fn parse_style_name(name: &str) -> Result<(String, ProceduralSpec)> {
    let (kind, split, index) = parse_style_index(name)?;
    Ok((style_name(kind, split, index), style(kind, split, index)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn styles_are_seeded_split_and_named_back() {
        for kind in GarmentKind::ALL {
            for split in [StyleSplit::Train, StyleSplit::Test] {
                let a = styles(kind, split, 0..40);
                assert_eq!(a, styles(kind, split, 0..40), "seeded");
                for (name, spec) in &a {
                    assert_eq!(spec.kind(), kind);
                    assert_eq!(split_of(spec), split, "{name}");
                    assert_eq!(parse_style_name(name).unwrap(), (name.clone(), *spec));
                }
                // Distinct draws: no two styles of a split are the same.
                for i in 0..a.len() {
                    for j in i + 1..a.len() {
                        assert_ne!(a[i].1, a[j].1);
                    }
                }
            }
        }
        assert!(parse_style_name("style/upper_test").is_err());
        assert!(parse_style_name("style/coat_test_0001").is_err());
        assert!(parse_style_name("style/upper_test_99999999").is_err());
    }

    #[test]
    fn test_styles_are_inside_the_held_out_regions() {
        let (_, s) = parse_style_name("style/upper_test_0003").unwrap();
        let ProceduralSpec::Upper {
            sleeve, looseness, ..
        } = s
        else {
            panic!("{s:?}")
        };
        assert!((0.35..0.5).contains(&sleeve) || looseness > 0.031);
        // The space covers the regions' both sides, so the test asks for interpolation.
        let train = styles(GarmentKind::Upper, StyleSplit::Train, 0..200);
        let sleeves = |lo: f32, hi: f32| {
            train
                .iter()
                .filter(|(_, s)| matches!(s, ProceduralSpec::Upper { sleeve, .. } if (lo..hi).contains(sleeve)))
                .count()
        };
        assert!(sleeves(0.2, 0.35) > 10 && sleeves(0.5, 0.65) > 10);
        assert_eq!(sleeves(0.35, 0.5), 0);
    }
}
