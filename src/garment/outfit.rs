//! A MakeHuman outfit (`.obj` + `.mhclo`) fitted to a body, and its split into garments.
//!
//! The geometry is the `.mhclo` fit on the current body; faces and UVs come from the `.obj`
//! (the raw OBJ positions were authored on other bodies). [`Outfit::split`] makes garments of
//! its connected pieces by what each covers on the body (`coverage.rs`).

use crate::body::{BodyModel, MeshId, ShapedBody};
use crate::error::Place;
use crate::garment::GarmentKind;
use crate::garment::Mhclo;
use crate::garment::coverage::{BodyLandmarks, LegCover, piece_cover};
use crate::garment::cut_islands::absorb_cut_islands;
use crate::io::read_obj;
use crate::mesh::triangulate_polygon;
use crate::{Error, Result};
use glam::{Vec2, Vec3};
use std::path::{Path, PathBuf};

/// A MakeHuman outfit bound to hm08.
#[derive(Debug, Clone)]
pub struct Outfit {
    /// Outfit name (the `.mhclo` name).
    pub name: String,
    /// The binding file.
    pub mhclo: Mhclo,
    /// The OBJ the faces and UVs came from.
    pub obj_path: PathBuf,
    /// Triangles over garment vertices.
    pub triangles: Vec<[u32; 3]>,
    /// Texture coordinates.
    pub uvs: Vec<Vec2>,
    /// Per-triangle UV indices.
    pub triangle_uvs: Vec<[u32; 3]>,
    /// Bundle row of every hm08 vertex the bindings use (same order as `mhclo.bindings`).
    rows: Vec<[u32; 3]>,
    scale_rows: [[u32; 2]; 3],
}

/// One garment of an outfit: a subset of its vertices and triangles.
#[derive(Debug, Clone, PartialEq)]
pub struct Garment {
    /// `outfit/upper`, `outfit/lower`, `outfit/jumpsuit`.
    pub name: String,
    /// Its kind.
    pub kind: GarmentKind,
    /// Outfit vertex of each garment vertex.
    pub vertices: Vec<u32>,
    /// Triangles over garment vertices.
    pub triangles: Vec<[u32; 3]>,
    /// Triangles' UV indices into the outfit's UVs.
    pub triangle_uvs: Vec<[u32; 3]>,
}

/// Garment of a vertex while splitting: indices into the split's kinds.
const UPPER: u8 = 0;
const LOWER: u8 = 1;
const JUMPSUIT: u8 = 2;
const SKIRT: u8 = 3;
/// A vertex of a small piece, not placed yet.
const SMALL: u8 = u8::MAX;

/// Share of an outfit's vertices that may be in no face: artists' files use every vertex, and
/// a file cut short (its faces after its vertices) leaves most of them unused.
const MAX_LOOSE_VERTICES: f32 = 0.01;

/// Refuses an outfit OBJ with more than [`MAX_LOOSE_VERTICES`] of its vertices in no face: a
/// truncated file would otherwise lose whole garments without a word.
fn check_every_vertex_in_a_face(path: &Path, obj: &crate::io::ObjData) -> Result<()> {
    let mut used = vec![false; obj.positions.len()];
    for f in &obj.faces {
        for &v in &f.positions {
            if let Some(u) = used.get_mut(v as usize) {
                *u = true;
            }
        }
    }
    let loose = used.iter().filter(|u| !**u).count();
    if loose as f32 > MAX_LOOSE_VERTICES * obj.positions.len() as f32 {
        return Err(Error::parse(
            path,
            Place::Whole,
            format!(
                "{loose} of its {} vertices are in no face ({} faces): is the file cut short?",
                obj.positions.len(),
                obj.faces.len()
            ),
        ));
    }
    Ok(())
}

impl Outfit {
    /// Loads `path` (a `.mhclo`) and its OBJ, checking every binding against `model`.
    pub fn load(path: &Path, model: &BodyModel) -> Result<Outfit> {
        let mhclo = Mhclo::read(path)?;
        let obj_path = path
            .parent()
            .unwrap_or(Path::new("."))
            .join(mhclo.obj_file.trim());
        let obj = read_obj(&obj_path)?;
        if obj.positions.len() != mhclo.bindings.len() {
            return Err(Error::parse(
                &obj_path,
                Place::Whole,
                format!(
                    "{} vertices, but {} binds {}",
                    obj.positions.len(),
                    path.display(),
                    mhclo.bindings.len()
                ),
            ));
        }
        check_every_vertex_in_a_face(&obj_path, &obj)?;
        let source = &model.bundle().source_index;
        let max = source
            .iter()
            .filter(|&&s| s != u32::MAX)
            .max()
            .copied()
            .unwrap_or(0);
        let mut row_of = vec![u32::MAX; max as usize + 1];
        for (r, &s) in source.iter().enumerate() {
            if s != u32::MAX {
                row_of[s as usize] = r as u32;
            }
        }
        let lookup = |v: u32, line: usize| -> Result<u32> {
            row_of
                .get(v as usize)
                .copied()
                .filter(|&r| r != u32::MAX)
                .ok_or_else(|| {
                    Error::parse(
                        path,
                        if line > 0 {
                            Place::Line(line)
                        } else {
                            Place::Whole
                        },
                        format!("vertex {v} is past the base mesh's body and helpers"),
                    )
                })
        };
        let mut rows = Vec::with_capacity(mhclo.bindings.len());
        for (b, &line) in mhclo.bindings.iter().zip(&mhclo.binding_lines) {
            rows.push([
                lookup(b.verts[0], line)?,
                lookup(b.verts[1], line)?,
                lookup(b.verts[2], line)?,
            ]);
        }
        let mut scale_rows = [[0; 2]; 3];
        for (rows, s) in scale_rows.iter_mut().zip(&mhclo.scales) {
            *rows = [lookup(s.a, 0)?, lookup(s.b, 0)?];
        }
        let mut triangles = Vec::new();
        let mut triangle_uvs = Vec::new();
        for f in &obj.faces {
            triangles.extend(triangulate_polygon(&f.positions));
            match &f.uvs {
                Some(t) => triangle_uvs.extend(triangulate_polygon(t)),
                None => {
                    return Err(Error::parse(
                        &obj_path,
                        Place::Whole,
                        "a face has no texture coordinates",
                    ));
                }
            }
        }
        Ok(Outfit {
            name: mhclo.name.clone(),
            mhclo,
            obj_path,
            triangles,
            uvs: obj.uvs,
            triangle_uvs,
            rows,
            scale_rows,
        })
    }

    /// Garment vertex positions fitted to a body whose rows are at `rows` (rest or posed).
    pub fn fit_rows(&self, rows: &[Vec3]) -> Vec<Vec3> {
        let axis = |k: usize| {
            let [a, b] = self.scale_rows[k];
            (rows[a as usize][k] - rows[b as usize][k]).abs() / self.mhclo.scales[k].length
        };
        let s = Vec3::new(axis(0), axis(1), axis(2));
        self.mhclo
            .bindings
            .iter()
            .zip(&self.rows)
            .map(|(b, r)| {
                (0..3)
                    .map(|k| rows[r[k] as usize] * b.weights[k])
                    .sum::<Vec3>()
                    + b.offset * s
            })
            .collect()
    }

    /// The outfit fitted to a shaped body in its rest pose.
    pub fn fit(&self, body: &ShapedBody) -> Vec<Vec3> {
        self.fit_rows(&body.rest)
    }

    /// Body-mesh vertices hidden under the outfit (`delete_verts` that fall on the body).
    pub fn hidden_body_vertices(&self, model: &BodyModel) -> Vec<u32> {
        let body = model.mesh(MeshId::Body);
        let src = &model.bundle().source_index
            [body.row_start as usize..(body.row_start + body.row_count) as usize];
        let del: std::collections::HashSet<u32> = self.mhclo.delete_verts.iter().copied().collect();
        (0..src.len() as u32)
            .filter(|&i| del.contains(&src[i as usize]))
            .collect()
    }

    /// Connected pieces (by shared vertices): a piece index a vertex.
    pub fn pieces(&self) -> (Vec<u32>, usize) {
        let n = self.mhclo.bindings.len();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        fn find(p: &mut [u32], mut x: u32) -> u32 {
            while p[x as usize] != x {
                p[x as usize] = p[p[x as usize] as usize];
                x = p[x as usize];
            }
            x
        }
        for t in &self.triangles {
            for k in 1..3 {
                let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
                if a != b {
                    parent[a as usize] = b;
                }
            }
        }
        let mut label = vec![u32::MAX; n];
        let mut ids = std::collections::HashMap::new();
        for v in 0..n as u32 {
            let r = find(&mut parent, v);
            let next = ids.len() as u32;
            label[v as usize] = *ids.entry(r).or_insert(next);
        }
        (label, ids.len())
    }

    /// The bundle rows and weights of outfit vertex `v`'s binding.
    pub fn binding_rows(&self, v: usize) -> ([u32; 3], [f32; 3]) {
        (self.rows[v], self.mhclo.bindings[v].weights)
    }

    /// Splits the outfit into garments on `body` (rest pose), as fitted, before any push-out
    /// (`prepare_outfit` and `deepcloth garments` split the pushed-out fit).
    pub fn split(&self, body: &ShapedBody) -> Vec<Garment> {
        self.split_positions(body, &self.fit(body))
    }

    /// Splits the outfit with its vertices at `pos` (fitted to `body`, rest pose), piece by
    /// piece by what each covers ([`piece_cover`]): sleeves make a top however long it hangs;
    /// a loop round each leg makes trousers or shorts, or with the chest a jumpsuit; one loop
    /// round both legs makes a skirt. Only a piece that truly spans two garments is cut, at the
    /// waist: one with sleeves and legs (a one-piece suit) into a top and trousers, a dress into
    /// a top and a skirt. Small pieces (belts, pockets, cuffs) go with the garment they sit on,
    /// and a strip a cut leaves on the wrong side (a hem below the waist) with its own garment.
    pub fn split_positions(&self, body: &ShapedBody, pos: &[Vec3]) -> Vec<Garment> {
        let s = &body.skeleton;
        let marks = BodyLandmarks::new(
            |name| s.bone(name).map(|b| s.heads[b].y),
            s.bone("LeftArm").map(|b| s.heads[b].x.abs()),
            body.mesh_rest(MeshId::Body),
        );
        let (label, count) = self.pieces();
        let n = pos.len();
        let mut members: Vec<Vec<usize>> = vec![Vec::new(); count];
        for v in 0..n {
            members[label[v] as usize].push(v);
        }
        let mut piece_triangles: Vec<Vec<[u32; 3]>> = vec![Vec::new(); count];
        let mut local = vec![0u32; n];
        for vs in &members {
            for (i, &v) in vs.iter().enumerate() {
                local[v] = i as u32;
            }
        }
        for t in &self.triangles {
            piece_triangles[label[t[0] as usize] as usize].push(t.map(|v| local[v as usize]));
        }
        // A piece under 5 % of the outfit is a belt, a pocket, a cuff.
        let small = |vs: &[usize]| vs.len() * 20 < n;
        let mut part = vec![SMALL; n];
        for (piece, vs) in members.iter().enumerate() {
            if small(vs) {
                continue; // a belt, a pocket, a cuff: placed below
            }
            let piece_pos: Vec<Vec3> = vs.iter().map(|&v| pos[v]).collect();
            let cover = piece_cover(&piece_pos, &piece_triangles[piece], &marks);
            let whole = match cover.legs {
                LegCover::Separately if cover.has_sleeves() => None,
                _ if cover.has_sleeves() => Some(UPPER),
                LegCover::Separately if cover.reaches_chest => Some(JUMPSUIT),
                LegCover::Separately => Some(LOWER),
                LegCover::Together if cover.reaches_chest => None,
                LegCover::Together => Some(SKIRT),
                LegCover::None if cover.above_waist > 0.5 => Some(UPPER),
                LegCover::None => Some(LOWER),
            };
            let below = if cover.legs == LegCover::Together {
                SKIRT
            } else {
                LOWER
            };
            for &v in vs {
                part[v] = whole.unwrap_or(if pos[v].y > marks.waist_y {
                    UPPER
                } else {
                    below
                });
            }
        }
        // Small pieces join the garment of the nearest vertex of a large one.
        let placed: Vec<usize> = (0..n).filter(|&v| part[v] != SMALL).collect();
        for vs in members.iter().filter(|vs| small(vs)) {
            let nearest = vs
                .iter()
                .flat_map(|&v| {
                    placed
                        .iter()
                        .map(move |&u| (pos[v].distance_squared(pos[u]), u))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let to = nearest.map_or(LOWER, |(_, u)| part[u]);
            for &v in vs {
                part[v] = to;
            }
        }
        let kinds = [
            GarmentKind::Upper,
            GarmentKind::Lower,
            GarmentKind::Jumpsuit,
            GarmentKind::Skirt,
        ];
        let mut out = Vec::new();
        // A triangle goes where most of its corners are (the first corner breaks a tie).
        let mut tri_part: Vec<u8> = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| part[v as usize]);
                if b == c { b } else { a }
            })
            .collect();
        // A strip the waist cut left on the wrong side goes back to the garment it is sewn to.
        absorb_cut_islands(&self.triangles, n, &mut tri_part);
        for p in 0..4u8 {
            let tris: Vec<usize> = (0..self.triangles.len())
                .filter(|&t| tri_part[t] == p)
                .collect();
            if tris.is_empty() {
                continue;
            }
            let mut local = vec![u32::MAX; n];
            let mut vertices = Vec::new();
            let mut triangles = Vec::new();
            for &t in &tris {
                triangles.push(self.triangles[t].map(|v| {
                    if local[v as usize] == u32::MAX {
                        local[v as usize] = vertices.len() as u32;
                        vertices.push(v);
                    }
                    local[v as usize]
                }));
            }
            out.push(Garment {
                name: format!("{}/{}", self.name, kinds[p as usize].name()),
                kind: kinds[p as usize],
                vertices,
                triangles,
                triangle_uvs: tris.iter().map(|&t| self.triangle_uvs[t]).collect(),
            });
        }
        out
    }
}
