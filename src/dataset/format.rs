//! Dataset files. All little-endian, each written atomically (temporary file, then rename).
//!
//! `garments/NNNN.dcgar`: magic `DCGAR\0`, u16 version, then u32 vertex count V, V×3 f32 rest
//! positions (metres), u32 triangle count T, T×3 u32, u8 mapping (0 body UV, 1 cylinder), and
//! for body-UV garments V correspondences (u32 triangle, 3 f32 barycentrics, f32 distance,
//! 2 f32 UV).
//!
//! `sequences/NNNNN.dcseq`: magic `DCSEQ\0`, u16 version, u32 garment index, 9 f32 shape
//! parameters, f32 frames per second, u32 frame count F, u32 bone count B, u32 vertex count V,
//! then per frame: 3 f32 root translation, B×4 f32 rotations (x, y, z, w), V×3 f16 offsets:
//! the garment vertex minus its posed body sub-vertex, in the root frame (skirts: the root-frame
//! position itself).

use crate::body::MacroParams;
use crate::dataset::Split;
use crate::error::Place;
use crate::garment::{Correspondence, GarmentKind};
use crate::io::ByteReader;
use crate::rig::Pose;
use crate::{Error, Result};
use glam::{Quat, Vec3};
use half::f16;
use std::path::Path;

/// Version of the dataset format this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// One garment of a dataset, as the manifest lists it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GarmentRecord {
    /// Garment name.
    pub name: String,
    /// Kind (serialised `upper`, `lower`, `skirt`, `jumpsuit`).
    pub kind: GarmentKind,
    /// Its file, relative to the dataset folder.
    pub file: String,
    /// Parameters of a procedural garment (null for real outfits).
    pub parameters: serde_json::Value,
    /// sha256 of the file.
    pub sha256: String,
}

/// One sequence, as the manifest lists it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SequenceRecord {
    /// Sequence index.
    pub index: usize,
    /// Garment index.
    pub garment: usize,
    /// Motion: a clip name or `random:K`.
    pub motion: String,
    /// Body shape.
    pub shape: MacroParams,
    /// Split (serialised `train`, `val` or `test`).
    pub split: Split,
    /// File, relative to the dataset folder (none when skipped).
    pub file: Option<String>,
    /// sha256 of the file.
    pub sha256: Option<String>,
    /// Worst fraction of garment vertices inside the body over the sequence.
    pub penetration: Option<f32>,
    /// Mean relative edge stretch over the sequence, weighted by rest length (Σ|l − l0| / Σ l0
    /// each frame).
    pub stretch: Option<f32>,
    /// Unweighted mean of |l − l0| / l0 over the edges and frames (absent in manifests written
    /// before it was recorded).
    #[serde(default)]
    pub stretch_per_edge: Option<f32>,
    /// Worst fraction of garment vertices under another garment of its outfit (outfits are
    /// simulated together; `None` for a garment simulated alone).
    #[serde(default)]
    pub layer_penetration: Option<f32>,
    /// Mean distance (m) from the garment skinned through its binding (linear blend, the
    /// game-engine deformation) to the simulated one, over vertices and frames: the fidelity
    /// baseline every model must beat (absent in manifests written before it was recorded).
    #[serde(default)]
    pub skinned_error: Option<f32>,
    /// `stretch` of the garment skinned through its binding on the same frames: the strain of
    /// the skin under it, which a garment with no ease cannot avoid (absent in older
    /// manifests).
    #[serde(default)]
    pub skinned_stretch: Option<f32>,
    /// Why the sequence was skipped (a pose jump, a divergence), with its frame.
    pub skipped: Option<String>,
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DatasetManifest {
    /// Format version.
    pub format_version: u32,
    /// The command and settings that made it.
    pub recipe: serde_json::Value,
    /// Garments.
    pub garments: Vec<GarmentRecord>,
    /// Sequences.
    pub sequences: Vec<SequenceRecord>,
}

/// A sequence read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    /// Garment index.
    pub garment: usize,
    /// Body shape.
    pub shape: MacroParams,
    /// Frames per second.
    pub fps: f32,
    /// One pose a frame.
    pub poses: Vec<Pose>,
    /// One offset a garment vertex a frame.
    pub offsets: Vec<Vec<Vec3>>,
}

pub(crate) fn shape_values(p: &MacroParams) -> [f32; 9] {
    [
        p.gender,
        p.age,
        p.muscle,
        p.weight,
        p.height,
        p.proportions,
        p.african,
        p.asian,
        p.caucasian,
    ]
}

/// Bytes of a sequence file.
pub(crate) fn encode_sequence(
    garment: usize,
    shape: &MacroParams,
    fps: f32,
    poses: &[Pose],
    offsets: &[Vec<Vec3>],
) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(b"DCSEQ\0");
    out.extend_from_slice(&(FORMAT_VERSION as u16).to_le_bytes());
    let u32s = |out: &mut Vec<u8>, v: u32| out.extend_from_slice(&v.to_le_bytes());
    u32s(&mut out, garment as u32);
    shape_values(shape)
        .iter()
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    out.extend_from_slice(&fps.to_le_bytes());
    u32s(&mut out, poses.len() as u32);
    u32s(
        &mut out,
        poses.first().map(|p| p.rotations.len()).unwrap_or(0) as u32,
    );
    u32s(&mut out, offsets.first().map(Vec::len).unwrap_or(0) as u32);
    for (p, o) in poses.iter().zip(offsets) {
        p.root_translation
            .to_array()
            .iter()
            .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
        p.rotations
            .iter()
            .flat_map(|q| q.to_array())
            .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
        o.iter()
            .flat_map(|v| v.to_array())
            .for_each(|x| out.extend_from_slice(&f16::from_f32(x).to_le_bytes()));
    }
    out
}

/// Reads a sequence file.
pub fn read_sequence(path: &Path) -> Result<Sequence> {
    let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut c = ByteReader::new(&b, path);
    c.header(b"DCSEQ\0", FORMAT_VERSION as u16, "deepcloth sequence")?;
    let garment = c.u32()? as usize;
    let mut s = [0f32; 9];
    for x in &mut s {
        *x = c.f32()?;
    }
    let shape = MacroParams {
        gender: s[0],
        age: s[1],
        muscle: s[2],
        weight: s[3],
        height: s[4],
        proportions: s[5],
        african: s[6],
        asian: s[7],
        caucasian: s[8],
    };
    let fps = c.f32()?;
    let frames = c.count(1 << 20)?;
    let bones = c.count(1024)?;
    let verts = c.count(1 << 22)?;
    let mut poses = Vec::with_capacity(frames);
    let mut offsets = Vec::with_capacity(frames);
    for _ in 0..frames {
        let root = Vec3::new(c.f32()?, c.f32()?, c.f32()?);
        let mut rotations = Vec::with_capacity(bones);
        for _ in 0..bones {
            rotations.push(Quat::from_xyzw(c.f32()?, c.f32()?, c.f32()?, c.f32()?));
        }
        poses.push(Pose {
            root_translation: root,
            rotations,
        });
        let raw = c.take(verts * 6)?;
        offsets.push(
            raw.chunks_exact(6)
                .map(|v| {
                    let h = |i: usize| f16::from_le_bytes([v[i], v[i + 1]]).to_f32();
                    Vec3::new(h(0), h(2), h(4))
                })
                .collect(),
        );
    }
    Ok(Sequence {
        garment,
        shape,
        fps,
        poses,
        offsets,
    })
}

/// Bytes of a garment file.
pub(crate) fn encode_garment(
    rest: &[Vec3],
    triangles: &[[u32; 3]],
    corrs: Option<&[Correspondence]>,
) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(b"DCGAR\0");
    out.extend_from_slice(&(FORMAT_VERSION as u16).to_le_bytes());
    out.extend_from_slice(&(rest.len() as u32).to_le_bytes());
    rest.iter()
        .flat_map(|p| p.to_array())
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    out.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    triangles
        .iter()
        .flatten()
        .for_each(|i| out.extend_from_slice(&i.to_le_bytes()));
    out.push(corrs.is_none() as u8);
    for c in corrs.unwrap_or(&[]) {
        crate::garment::encode_correspondence(&mut out, c);
    }
    out
}

/// A garment file read back.
#[derive(Debug, Clone, PartialEq)]
pub struct StoredGarment {
    /// Rest positions.
    pub rest: Vec<Vec3>,
    /// Triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Body sub-vertex of each vertex as (body triangle, barycentrics), for body-UV garments.
    pub body_points: Option<Vec<(u32, Vec3)>>,
}

/// Reads a garment file.
pub fn read_garment(path: &Path) -> Result<StoredGarment> {
    let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut c = ByteReader::new(&b, path);
    c.header(b"DCGAR\0", FORMAT_VERSION as u16, "deepcloth garment")?;
    let n = c.count(1 << 22)?;
    let rest = (0..n)
        .map(|_| Ok(Vec3::new(c.f32()?, c.f32()?, c.f32()?)))
        .collect::<Result<Vec<_>>>()?;
    let t = c.count(1 << 23)?;
    let tris = (0..t)
        .map(|_| {
            let tri = [c.u32()?, c.u32()?, c.u32()?];
            if tri.iter().any(|&v| v as usize >= n) {
                return Err(Error::parse(
                    path,
                    Place::Whole,
                    "a triangle points past the vertices",
                ));
            }
            Ok(tri)
        })
        .collect::<Result<Vec<_>>>()?;
    let cylinder = c.u8()? != 0;
    let corrs = if cylinder {
        None
    } else {
        Some(
            (0..n)
                .map(|_| {
                    let t = c.u32()?;
                    let bary = Vec3::new(c.f32()?, c.f32()?, c.f32()?);
                    c.take(12)?; // distance and UV
                    Ok((t, bary))
                })
                .collect::<Result<Vec<_>>>()?,
        )
    };
    Ok(StoredGarment {
        rest,
        triangles: tris,
        body_points: corrs,
    })
}
