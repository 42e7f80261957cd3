//! What a garment is, and the rules that follow from it in one place: its layer in an outfit,
//! the band attached to the body in simulation, the UV layout its maps use, its display colour.

use crate::{Error, Result};

/// What a garment is. Serialised lower-case (`upper`, `lower`, `jumpsuit`, `skirt`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum GarmentKind {
    /// A top (shirt, T-shirt, crop top).
    Upper,
    /// Pants, jeans, shorts, leggings.
    Lower,
    /// One piece from chest to legs (overalls).
    Jumpsuit,
    /// A skirt (cylindrical UV).
    Skirt,
}

/// Depth of the attached top band of a lower garment or skirt (the waistband), metres.
pub const WAISTBAND_DEPTH_M: f32 = 0.012;
/// Depth of the attached top band of a top or jumpsuit (the collar and the tops of the
/// shoulders), metres. Attached vertices follow the linear-blend-skinned garment, which strains
/// 12-17 % over the shoulders when the arms move (female_casualsuit02/upper on 01_03 frame
/// 1000+): a 5 cm band carried that strain into the cloth, a 2 cm one rests the shoulders on the
/// body and lowers the tops' stretch by about a quarter (BENCHMARKS.md).
pub const COLLAR_DEPTH_M: f32 = 0.02;

impl GarmentKind {
    /// Every kind, in a fixed order.
    pub const ALL: [GarmentKind; 4] = [
        GarmentKind::Upper,
        GarmentKind::Lower,
        GarmentKind::Jumpsuit,
        GarmentKind::Skirt,
    ];

    /// The serialised name: `upper`, `lower`, `jumpsuit` or `skirt`.
    pub fn name(self) -> &'static str {
        match self {
            GarmentKind::Upper => "upper",
            GarmentKind::Lower => "lower",
            GarmentKind::Jumpsuit => "jumpsuit",
            GarmentKind::Skirt => "skirt",
        }
    }

    /// Parses a serialised name.
    pub fn parse(name: &str) -> Result<Self> {
        GarmentKind::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "garment kind `{name}`: use upper, lower, jumpsuit or skirt"
                ))
            })
    }

    /// Where a garment of this kind sits in an outfit's layers, larger further out: lower
    /// garments and skirts innermost, then tops, then jumpsuits (overalls over a T-shirt).
    pub fn layer_rank(self) -> u8 {
        match self {
            GarmentKind::Lower | GarmentKind::Skirt => 0,
            GarmentKind::Upper => 1,
            GarmentKind::Jumpsuit => 2,
        }
    }

    /// Depth below its top of the band a simulation attaches to the body, metres: the
    /// waistband of a lower garment or skirt, the collar and shoulders of a top or jumpsuit.
    pub fn attached_band_m(self) -> f32 {
        match self {
            GarmentKind::Lower | GarmentKind::Skirt => WAISTBAND_DEPTH_M,
            GarmentKind::Upper | GarmentKind::Jumpsuit => COLLAR_DEPTH_M,
        }
    }

    /// Whether its maps use the paper's cylindrical UV (skirts and dresses, which are not
    /// homotopic to the body) rather than the body's UV chart.
    pub fn uses_cylinder(self) -> bool {
        self == GarmentKind::Skirt
    }

    /// Channels of its rest map as AnimNet reads it: the layer representation's distance and
    /// T(mask) on the body chart, the cylinder's three position channels and its mask.
    pub fn rest_map_channels(self) -> usize {
        if self.uses_cylinder() { 4 } else { 2 }
    }

    /// Its colour in contact sheets and exported scenes, sRGB.
    pub fn colour(self) -> [u8; 3] {
        match self {
            GarmentKind::Upper => [70, 120, 220],
            GarmentKind::Lower => [230, 140, 50],
            GarmentKind::Jumpsuit => [60, 180, 90],
            GarmentKind::Skirt => [200, 80, 160],
        }
    }
}

impl std::fmt::Display for GarmentKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_serde_and_parse() {
        for k in GarmentKind::ALL {
            assert_eq!(GarmentKind::parse(k.name()).unwrap(), k);
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.name()));
            assert_eq!(serde_json::from_str::<GarmentKind>(&json).unwrap(), k);
        }
        assert!(GarmentKind::parse("dress").is_err());
    }

    #[test]
    fn only_skirts_use_the_cylinder_and_outer_layers_rank_higher() {
        assert!(GarmentKind::Skirt.uses_cylinder());
        assert!(!GarmentKind::Lower.uses_cylinder());
        assert!(GarmentKind::Jumpsuit.layer_rank() > GarmentKind::Upper.layer_rank());
        assert!(GarmentKind::Upper.layer_rank() > GarmentKind::Lower.layer_rank());
    }
}
