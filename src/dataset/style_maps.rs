//! ParamNet's data: the rest-pose map tensors of one garment kind, in three splits. Training
//! and validation styles come from the training side of the style space (disjoint index
//! ranges), test styles from its held-out regions, and the real garments of the kind are added
//! to training except the outfits held out. Everything is rebuilt from the recipe on any clone;
//! the set is cached in one file (`.dcstyles`, written atomically) so a resumed run reads it
//! instead of building it again.
//!
//! Tensors are stored with the bi-distance encoding (which inverts exactly), so that runs with
//! another mask encoding read the same file ([`StyleMapSet::encoded`]).

use crate::body::{BodyModel, ShapedBody};
use crate::dataset::Split;
use crate::error::Place;
use crate::garment::GarmentKind;
use crate::garment::MapTensor;
use crate::garment::RestMapper;
use crate::garment::style_space::{StyleSplit, styles};
use crate::garment::{PreparedGarment, prepare, prepare_procedural};
use crate::io::{ByteReader, write_atomic};
use crate::uv::{MapResolution, MaskEncoding};
use crate::{Error, Result};
use rayon::prelude::*;
use std::path::Path;

/// Real outfits kept out of training, to evaluate on real garments the model has not seen.
pub const HELD_OUT_OUTFITS: [&str; 2] = ["male_casualsuit02", "male_casualsuit04"];

/// What a style-map set is made of.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StyleMapRecipe {
    /// The garment kind.
    pub kind: String,
    /// Map resolution, texels.
    pub res: usize,
    /// Training styles (indices `0..train` of the training side).
    pub train: usize,
    /// Validation styles (indices `train..train + val` of the training side).
    pub val: usize,
    /// Test styles (indices `0..test` of the held-out regions).
    pub test: usize,
    /// Whether the real garments of the kind are added (training, or test when held out).
    pub real: bool,
}

/// One garment of the set.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StyleMapEntry {
    /// Garment name (`style/upper_train_0012`, `female_casualsuit01/upper`).
    pub name: String,
    /// Its split.
    pub split: Split,
    /// Whether it is a real garment.
    pub real: bool,
}

/// A built set: entries and their tensors (bi-distance encoded).
#[derive(Debug, Clone, PartialEq)]
pub struct StyleMapSet {
    /// The recipe.
    pub recipe: StyleMapRecipe,
    /// Garments, parallel to `tensors`.
    pub entries: Vec<StyleMapEntry>,
    /// Map tensors.
    pub tensors: Vec<MapTensor>,
}

const MAGIC: &[u8; 6] = b"DCSTY\0";
const VERSION: u16 = 1;

/// The names of a recipe's garments with their splits (real ones need preparing to know their
/// kind, so they are listed by [`build`]).
fn style_entries(kind: GarmentKind, r: &StyleMapRecipe) -> Vec<StyleMapEntry> {
    let entry = |name: String, split| StyleMapEntry {
        name,
        split,
        real: false,
    };
    let mut out = Vec::new();
    for (name, _) in styles(kind, StyleSplit::Train, 0..r.train) {
        out.push(entry(name, Split::Train));
    }
    for (name, _) in styles(kind, StyleSplit::Train, r.train..r.train + r.val) {
        out.push(entry(name, Split::Val));
    }
    for (name, _) in styles(kind, StyleSplit::Test, 0..r.test) {
        out.push(entry(name, Split::Test));
    }
    out
}

/// The real garments of `kind`, prepared on `body`, with their split.
pub fn real_garments(
    kind: GarmentKind,
    model: &BodyModel,
    body: &ShapedBody,
    mapper: &RestMapper,
) -> Result<Vec<(PreparedGarment, Split)>> {
    let all = prepare("real", model, body, &mapper.surface)?;
    Ok(all
        .into_iter()
        .filter(|p| p.garment.kind == kind)
        .map(|p| {
            let held = HELD_OUT_OUTFITS
                .iter()
                .any(|o| p.garment.name.starts_with(&format!("{o}/")));
            let split = if held { Split::Test } else { Split::Train };
            (p, split)
        })
        .collect())
}

/// Builds the set of `recipe` on `body` (in parallel over garments).
pub fn build(recipe: &StyleMapRecipe, model: &BodyModel, body: &ShapedBody) -> Result<StyleMapSet> {
    let kind = GarmentKind::parse(&recipe.kind)?;
    let res = MapResolution::from_texels(recipe.res)?;
    let mapper = RestMapper::new(model, body, res)?;
    let mut entries = style_entries(kind, recipe);
    let mut tensors: Vec<MapTensor> = entries
        .par_iter()
        .map(|e| {
            let (name, spec) = crate::garment::style_space::parse_style_name(&e.name)?;
            let prep = prepare_procedural(&name, &spec, model, body, &mapper.surface)?;
            mapper.tensor(&prep, MaskEncoding::BiDistance)
        })
        .collect::<Result<_>>()?;
    if recipe.real {
        for (prep, split) in real_garments(kind, model, body, &mapper)? {
            tensors.push(mapper.tensor(&prep, MaskEncoding::BiDistance)?);
            entries.push(StyleMapEntry {
                name: prep.garment.name.clone(),
                split,
                real: true,
            });
        }
    }
    Ok(StyleMapSet {
        recipe: recipe.clone(),
        entries,
        tensors,
    })
}

impl StyleMapSet {
    /// Indices of the entries in `split`.
    pub fn indices(&self, split: Split) -> Vec<usize> {
        (0..self.entries.len())
            .filter(|&i| self.entries[i].split == split)
            .collect()
    }

    /// Entry `i`'s tensor with `encoding` for its mask channel.
    pub fn encoded(&self, i: usize, encoding: MaskEncoding) -> MapTensor {
        self.tensors[i].reencoded(MaskEncoding::BiDistance, encoding)
    }

    /// Entry `i`'s loss region: the mask and `rings` texels past it.
    pub fn region(&self, i: usize, rings: f32) -> Vec<f32> {
        self.tensors[i].loss_region(rings)
    }

    /// Writes the set (atomically).
    pub fn write(&self, path: &Path) -> Result<()> {
        let header = serde_json::to_vec(&(&self.recipe, &self.entries))
            .map_err(|e| Error::InvalidArgument(format!("style set header: {e}")))?;
        let mut out = Vec::with_capacity(header.len() + 64);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.extend_from_slice(&(header.len() as u32).to_le_bytes());
        out.extend_from_slice(&header);
        for t in &self.tensors {
            out.extend_from_slice(&(t.channels as u32).to_le_bytes());
            t.data
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
        }
        write_atomic(path, &out)
    }

    /// Reads a set written by [`write`](Self::write).
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let mut c = ByteReader::new(&bytes, path);
        c.header(MAGIC, VERSION, "deepcloth style-map set")?;
        let len = c.count(1 << 28)?;
        let (recipe, entries): (StyleMapRecipe, Vec<StyleMapEntry>) =
            serde_json::from_slice(c.take(len)?)
                .map_err(|e| Error::parse(path, Place::Entry("header".into()), e.to_string()))?;
        let res = MapResolution::from_texels(recipe.res)
            .map_err(|e| Error::parse(path, Place::Entry("res".into()), e.to_string()))?
            .texels();
        let mut tensors = Vec::with_capacity(entries.len());
        for _ in &entries {
            let channels = c.count(8)?;
            let mut data = Vec::with_capacity(channels * res * res);
            for _ in 0..channels * res * res {
                let x = c.f32()?;
                if !x.is_finite() {
                    return Err(c.error("a map value is not finite"));
                }
                data.push(x);
            }
            tensors.push(MapTensor::new(res, channels, data)?);
        }
        if c.take(1).is_ok() {
            return Err(c.error("bytes after the last map"));
        }
        Ok(StyleMapSet {
            recipe,
            entries,
            tensors,
        })
    }

    /// Reads the set at `path` if it holds `recipe`, else builds it and writes it there.
    pub fn load_or_build(
        path: &Path,
        recipe: &StyleMapRecipe,
        model: &BodyModel,
        body: &ShapedBody,
    ) -> Result<Self> {
        if path.exists() {
            let set = Self::read(path)?;
            if &set.recipe == recipe {
                return Ok(set);
            }
            return Err(Error::InvalidArgument(format!(
                "{} holds the recipe {:?}, not {recipe:?}: remove it or choose another folder",
                path.display(),
                set.recipe
            )));
        }
        let set = build(recipe, model, body)?;
        set.write(path)?;
        Ok(set)
    }
}
