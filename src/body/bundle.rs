//! The compact body bundle (`assets/body/hm08.dcbody`): hm08's meshes, rig, skin weights and
//! macro shape targets in metres, Y up, in one zstd-compressed binary file.
//!
//! Layout: the magic `DCBODY`, a little-endian u16 format version, then one zstd frame whose
//! content is a sequence of length-prefixed fields (see `encode`). Targets are dense, planar
//! (all x, then all y, then all z) i16 in units of 0.1 mm, which is the precision of the
//! MakeHuman text targets, so the quantization loses nothing.

use crate::error::Place;
use crate::rig::{Skeleton, bone_frame};
use crate::{Error, Result};
use glam::{Vec2, Vec3};
use std::path::Path;

const MAGIC: &[u8; 6] = b"DCBODY";
/// Format version written by this build.
pub const BUNDLE_VERSION: u16 = 1;
/// Metres per quantization step of a target delta.
pub const TARGET_STEP_M: f32 = 1e-4;

/// A mesh of the bundle: a contiguous range of rows with its triangles and UVs.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshPart {
    /// `body`, `helper-tights` or `helper-skirt`.
    pub name: String,
    /// First row of this mesh.
    pub row_start: u32,
    /// Number of rows (vertices).
    pub row_count: u32,
    /// Triangles, indices local to the mesh.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates.
    pub uvs: Vec<Vec2>,
    /// Per-triangle indices into `uvs`.
    pub triangle_uvs: Vec<[u32; 3]>,
}

/// One macro shape target, dense over all rows.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeTarget {
    /// MakeHuman name, e.g. `universal-male-young-averagemuscle-averageweight`.
    pub name: String,
    /// Planar deltas: `rows` x values, then y, then z, in [`TARGET_STEP_M`] units.
    pub deltas: Vec<i16>,
}

/// One segment of a macro variable (MakeHuman `macro.json`).
#[derive(Debug, Clone, PartialEq)]
pub struct MacroPart {
    /// Lower end as written in `macro.json`.
    pub lowest: f32,
    /// Upper end as written in `macro.json`.
    pub highest: f32,
    /// Target label weighted at the lower end (empty: no target).
    pub low: String,
    /// Target label weighted at the upper end (empty: no target).
    pub high: String,
}

/// A macro variable (gender, age, muscle, weight, height, proportions).
#[derive(Debug, Clone, PartialEq)]
pub struct MacroVariable {
    /// Variable name.
    pub name: String,
    /// Its segments, in increasing order.
    pub parts: Vec<MacroPart>,
}

/// A bone of the rig; its ends are means of rows, re-evaluated after every change of shape.
#[derive(Debug, Clone, PartialEq)]
pub struct BoneDef {
    /// Bone name (cmu_mb rig).
    pub name: String,
    /// Parent bone index; parents come before children.
    pub parent: Option<u16>,
    /// Rows whose mean is the head.
    pub head_rows: Vec<u32>,
    /// Rows whose mean is the tail.
    pub tail_rows: Vec<u32>,
    /// Blender roll, radians, in the rig's Z-up frame.
    pub roll: f32,
}

/// Skin weights over rows, compressed sparse rows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkinWeights {
    /// `offsets[r]..offsets[r + 1]` index the influences of row `r`.
    pub offsets: Vec<u32>,
    /// Bone of each influence.
    pub bones: Vec<u16>,
    /// Weight of each influence; each row sums to 1.
    pub weights: Vec<f32>,
}

/// Everything the body model needs.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyBundle {
    /// Rest positions of all rows, metres, Y up: the meshes' vertices, then joint anchors.
    pub rest: Vec<Vec3>,
    /// hm08 vertex number of each row (`u32::MAX` for anchors, which are means of joint cubes).
    pub source_index: Vec<u32>,
    /// The meshes.
    pub meshes: Vec<MeshPart>,
    /// Joint anchors: cube name and row.
    pub anchors: Vec<(String, u32)>,
    /// Macro shape targets.
    pub targets: Vec<ShapeTarget>,
    /// Macro variables.
    pub macros: Vec<MacroVariable>,
    /// The rig.
    pub bones: Vec<BoneDef>,
    /// Skin weights of every row.
    pub skin: SkinWeights,
}

impl BodyBundle {
    /// The mesh named `name`.
    pub fn mesh(&self, name: &str) -> Option<&MeshPart> {
        self.meshes.iter().find(|m| m.name == name)
    }

    /// Serialises and compresses the bundle.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::default();
        w.vec3s(&self.rest);
        w.u32s(&self.source_index);
        w.u32(self.meshes.len() as u32);
        for m in &self.meshes {
            w.str(&m.name);
            w.u32(m.row_start);
            w.u32(m.row_count);
            w.u32s(m.triangles.as_flattened());
            w.f32s(&m.uvs.iter().flat_map(|v| v.to_array()).collect::<Vec<_>>());
            w.u32s(m.triangle_uvs.as_flattened());
        }
        w.u32(self.anchors.len() as u32);
        for (n, r) in &self.anchors {
            w.str(n);
            w.u32(*r);
        }
        w.u32(self.targets.len() as u32);
        for t in &self.targets {
            w.str(&t.name);
            w.i16s(&t.deltas);
        }
        w.u32(self.macros.len() as u32);
        for m in &self.macros {
            w.str(&m.name);
            w.u32(m.parts.len() as u32);
            for p in &m.parts {
                w.f32s(&[p.lowest, p.highest]);
                w.str(&p.low);
                w.str(&p.high);
            }
        }
        w.u32(self.bones.len() as u32);
        for b in &self.bones {
            w.str(&b.name);
            w.u32(b.parent.map(u32::from).unwrap_or(u32::MAX));
            w.u32s(&b.head_rows);
            w.u32s(&b.tail_rows);
            w.f32s(&[b.roll]);
        }
        w.u32s(&self.skin.offsets);
        w.u16s(&self.skin.bones);
        w.f32s(&self.skin.weights);
        // The frame carries a content checksum, so a corrupted file fails to load.
        let payload = (|| {
            let mut c = zstd::bulk::Compressor::new(19)?;
            c.include_checksum(true)?;
            c.compress(&w.0)
        })()
        .expect("zstd compression of a memory buffer");
        let mut out = Vec::with_capacity(payload.len() + 16);
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&BUNDLE_VERSION.to_le_bytes());
        out.extend_from_slice(&(w.0.len() as u64).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Decodes a bundle; `path` only names the source in errors.
    pub fn decode(bytes: &[u8], path: &Path) -> Result<Self> {
        let bad = |m: String| Error::parse(path, Place::Whole, m);
        if bytes.len() < 16 || &bytes[..6] != MAGIC {
            return Err(bad("not a deepcloth body bundle (bad magic)".into()));
        }
        let version = u16::from_le_bytes([bytes[6], bytes[7]]);
        if version != BUNDLE_VERSION {
            return Err(bad(format!(
                "bundle format {version}, this build reads {BUNDLE_VERSION}: rebuild it with `deepcloth assets import-body`"
            )));
        }
        let size = u64::from_le_bytes(bytes[8..16].try_into().unwrap()) as usize;
        if size > 1 << 30 {
            return Err(bad(format!("declared size {size} is implausible")));
        }
        let raw = zstd::bulk::decompress(&bytes[16..], size)
            .map_err(|e| bad(format!("corrupt payload: {e}")))?;
        let mut r = Reader {
            b: &raw,
            at: 0,
            path,
        };
        let rest = r.vec3s()?;
        let source_index = r.u32s()?;
        let mut meshes = Vec::new();
        for _ in 0..r.count()? {
            meshes.push(MeshPart {
                name: r.str()?,
                row_start: r.u32()?,
                row_count: r.u32()?,
                triangles: r.triples()?,
                uvs: r.f32s()?.chunks_exact(2).map(Vec2::from_slice).collect(),
                triangle_uvs: r.triples()?,
            });
        }
        let mut anchors = Vec::new();
        for _ in 0..r.count()? {
            anchors.push((r.str()?, r.u32()?));
        }
        let mut targets = Vec::new();
        for _ in 0..r.count()? {
            targets.push(ShapeTarget {
                name: r.str()?,
                deltas: r.i16s()?,
            });
        }
        let mut macros = Vec::new();
        for _ in 0..r.count()? {
            let name = r.str()?;
            let mut parts = Vec::new();
            for _ in 0..r.count()? {
                let lh = r.f32s()?;
                if lh.len() != 2 {
                    return Err(r.error("macro part bounds"));
                }
                parts.push(MacroPart {
                    lowest: lh[0],
                    highest: lh[1],
                    low: r.str()?,
                    high: r.str()?,
                });
            }
            macros.push(MacroVariable { name, parts });
        }
        let mut bones = Vec::new();
        for _ in 0..r.count()? {
            let name = r.str()?;
            let parent = r.u32()?;
            bones.push(BoneDef {
                name,
                parent: (parent != u32::MAX).then_some(parent as u16),
                head_rows: r.u32s()?,
                tail_rows: r.u32s()?,
                roll: *r.f32s()?.first().ok_or_else(|| r.error("bone roll"))?,
            });
        }
        let skin = SkinWeights {
            offsets: r.u32s()?,
            bones: r.u16s()?,
            weights: r.f32s()?,
        };
        let bundle = BodyBundle {
            rest,
            source_index,
            meshes,
            anchors,
            targets,
            macros,
            bones,
            skin,
        };
        bundle.validate(path)?;
        Ok(bundle)
    }

    /// Reads a bundle file.
    pub fn read(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                Error::MissingAsset {
                    path: path.to_path_buf(),
                    hint: "run `deepcloth assets import-body --anny-wheel PATH` (see assets/body/PROVENANCE.md)".into(),
                }
            } else {
                Error::io(path, e)
            }
        })?;
        Self::decode(&bytes, path)
    }

    /// Checks every index against the sizes, so later code can index without checks.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let n = self.rest.len();
        let bad = |m: String| Error::parse(path, Place::Whole, m);
        if self.source_index.len() != n {
            return Err(bad("source index count differs from row count".into()));
        }
        for m in &self.meshes {
            let end = m.row_start as usize + m.row_count as usize;
            if end > n {
                return Err(bad(format!("mesh {} runs past the rows", m.name)));
            }
            if m.triangles.iter().flatten().any(|&i| i >= m.row_count) {
                return Err(bad(format!(
                    "mesh {} has a triangle past its vertices",
                    m.name
                )));
            }
            if m.triangle_uvs.len() != m.triangles.len()
                || m.triangle_uvs
                    .iter()
                    .flatten()
                    .any(|&i| i as usize >= m.uvs.len())
            {
                return Err(bad(format!("mesh {} has bad UV indices", m.name)));
            }
        }
        if self.anchors.iter().any(|(_, r)| *r as usize >= n) {
            return Err(bad("an anchor points past the rows".into()));
        }
        if let Some(t) = self.targets.iter().find(|t| t.deltas.len() != 3 * n) {
            return Err(bad(format!("target {} has the wrong length", t.name)));
        }
        for (i, b) in self.bones.iter().enumerate() {
            if b.parent.is_some_and(|p| p as usize >= i) {
                return Err(bad(format!("bone {} comes before its parent", b.name)));
            }
            if b.head_rows.is_empty() || b.tail_rows.is_empty() {
                return Err(bad(format!("bone {} has an empty joint rule", b.name)));
            }
            if b.head_rows
                .iter()
                .chain(&b.tail_rows)
                .any(|&r| r as usize >= n)
            {
                return Err(bad(format!("bone {} points past the rows", b.name)));
            }
        }
        let s = &self.skin;
        if s.offsets.len() != n + 1
            || s.bones.len() != s.weights.len()
            || s.offsets.last().copied() != Some(s.bones.len() as u32)
            || s.offsets.windows(2).any(|w| w[0] > w[1])
            || s.bones.iter().any(|&b| b as usize >= self.bones.len())
        {
            return Err(bad("skin weights are inconsistent".into()));
        }
        Ok(())
    }
}

#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.0.extend_from_slice(s.as_bytes());
    }
    fn u32s(&mut self, v: &[u32]) {
        self.u32(v.len() as u32);
        v.iter()
            .for_each(|x| self.0.extend_from_slice(&x.to_le_bytes()));
    }
    fn u16s(&mut self, v: &[u16]) {
        self.u32(v.len() as u32);
        v.iter()
            .for_each(|x| self.0.extend_from_slice(&x.to_le_bytes()));
    }
    fn i16s(&mut self, v: &[i16]) {
        self.u32(v.len() as u32);
        v.iter()
            .for_each(|x| self.0.extend_from_slice(&x.to_le_bytes()));
    }
    fn f32s(&mut self, v: &[f32]) {
        self.u32(v.len() as u32);
        v.iter()
            .for_each(|x| self.0.extend_from_slice(&x.to_le_bytes()));
    }
    fn vec3s(&mut self, v: &[Vec3]) {
        self.f32s(&v.iter().flat_map(|p| p.to_array()).collect::<Vec<_>>());
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
    path: &'a Path,
}

impl Reader<'_> {
    fn error(&self, what: &str) -> Error {
        Error::parse(
            self.path,
            Place::Entry(format!("byte {}", self.at)),
            format!("truncated or corrupt bundle while reading {what}"),
        )
    }
    fn take(&mut self, n: usize, what: &str) -> Result<&[u8]> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.b.len());
        let end = end.ok_or_else(|| self.error(what))?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.take(4, "u32")?.try_into().unwrap()))
    }
    fn count(&mut self) -> Result<u32> {
        let n = self.u32()?;
        if n as usize > self.b.len() {
            return Err(self.error("a count"));
        }
        Ok(n)
    }
    fn str(&mut self) -> Result<String> {
        let n = self.count()? as usize;
        let s = self.take(n, "a string")?;
        String::from_utf8(s.to_vec()).map_err(|_| self.error("a string"))
    }
    fn array<const W: usize, T>(&mut self, f: impl Fn([u8; W]) -> T) -> Result<Vec<T>> {
        let n = self.count()? as usize;
        let bytes = self.take(n * W, "an array")?;
        Ok(bytes
            .chunks_exact(W)
            .map(|c| f(c.try_into().unwrap()))
            .collect())
    }
    fn u32s(&mut self) -> Result<Vec<u32>> {
        self.array(u32::from_le_bytes)
    }
    fn u16s(&mut self) -> Result<Vec<u16>> {
        self.array(u16::from_le_bytes)
    }
    fn i16s(&mut self) -> Result<Vec<i16>> {
        self.array(i16::from_le_bytes)
    }
    fn f32s(&mut self) -> Result<Vec<f32>> {
        self.array(f32::from_le_bytes)
    }
    fn vec3s(&mut self) -> Result<Vec<Vec3>> {
        Ok(self.f32s()?.chunks_exact(3).map(Vec3::from_slice).collect())
    }
    fn triples(&mut self) -> Result<Vec<[u32; 3]>> {
        let v = self.u32s()?;
        if v.len() % 3 != 0 {
            return Err(self.error("triangles"));
        }
        Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    }
}

/// Places the joints of `bones` on rows `rows` (the shaped rest positions of all rows).
pub fn place_skeleton(bones: &[BoneDef], rows: &[Vec3]) -> Skeleton {
    let mean = |r: &[u32]| r.iter().map(|&i| rows[i as usize]).sum::<Vec3>() / r.len() as f32;
    let heads: Vec<Vec3> = bones.iter().map(|b| mean(&b.head_rows)).collect();
    let tails: Vec<Vec3> = bones.iter().map(|b| mean(&b.tail_rows)).collect();
    let frames = bones
        .iter()
        .enumerate()
        .map(|(i, b)| bone_frame(heads[i], tails[i], b.roll))
        .collect();
    Skeleton {
        names: bones.iter().map(|b| b.name.clone()).collect(),
        parents: bones.iter().map(|b| b.parent.map(usize::from)).collect(),
        heads,
        tails,
        frames,
    }
}
