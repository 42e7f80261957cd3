//! A MakeHuman outfit (`.obj` + `.mhclo`) fitted to a body, and its split into garments.
//!
//! The geometry is the `.mhclo` fit on the current body; faces and UVs come from the `.obj`
//! (the raw OBJ positions were authored on other bodies). An outfit holds a top and a bottom;
//! [`Outfit::split`] labels its connected pieces by where they sit against the rig's waist,
//! cuts a piece that straddles the waist along it, joins small pieces (a belt) to the lower
//! garment, and keeps a piece running from chest to below the knees whole as a jumpsuit.

use crate::body::{BodyModel, MeshId, ShapedBody};
use crate::error::Place;
use crate::garment::GarmentKind;
use crate::garment::Mhclo;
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

    /// Splits the outfit into garments on `body` (rest pose).
    pub fn split(&self, body: &ShapedBody) -> Vec<Garment> {
        self.split_positions(body, &self.fit(body))
    }

    /// Splits the outfit with its vertices at `pos` (fitted to `body`, rest pose).
    pub fn split_positions(&self, body: &ShapedBody, pos: &[Vec3]) -> Vec<Garment> {
        let s = &body.skeleton;
        let y_of = |name: &str| s.bone(name).map(|b| s.heads[b].y);
        // Waist: midway between the lower back and spine joints; chest: the Spine1 joint;
        // knee: the LeftLeg joint.
        let waist = match (y_of("LowerBack"), y_of("Spine")) {
            (Some(a), Some(b)) => 0.5 * (a + b),
            _ => 0.0,
        };
        let chest = y_of("Spine1").unwrap_or(waist + 0.15);
        let knee = y_of("LeftLeg").unwrap_or(waist - 0.5);
        // Sleeves: points further out than the shoulder joints.
        let shoulder_x = s
            .bone("LeftArm")
            .map(|b| s.heads[b].x.abs())
            .unwrap_or(0.17);
        let (label, count) = self.pieces();
        let n = pos.len();
        // Per vertex: 0 upper, 1 lower, 2 jumpsuit.
        let mut part = vec![1u8; n];
        for piece in 0..count as u32 {
            let vs: Vec<usize> = (0..n).filter(|&v| label[v] == piece).collect();
            let above = vs.iter().filter(|&&v| pos[v].y > waist).count() as f32 / vs.len() as f32;
            let (lo, hi) = vs.iter().fold((f32::MAX, f32::MIN), |(lo, hi), &v| {
                (lo.min(pos[v].y), hi.max(pos[v].y))
            });
            let small = vs.len() * 20 < n;
            let whole = if small {
                Some(3) // a belt or a patch: joins the lower garment (or the jumpsuit), below
            } else if above > 0.8 {
                Some(0)
            } else if above < 0.2 {
                Some(1)
            } else if hi > chest
                && lo < knee
                && vs
                    .iter()
                    .filter(|&&v| pos[v].x.abs() > shoulder_x && pos[v].y > waist)
                    .count()
                    * 33
                    < vs.len()
            {
                Some(2) // chest to below the knees without sleeves: overalls
            } else {
                None // straddles the waist: cut along it
            };
            for &v in &vs {
                part[v] = whole.unwrap_or(if pos[v].y > waist { 0 } else { 1 });
            }
        }
        // Small pieces join the lower garment, or the jumpsuit when there is no lower one.
        let has_lower = part.contains(&1);
        let small_to = if !has_lower && part.contains(&2) {
            2
        } else {
            1
        };
        for p in part.iter_mut().filter(|p| **p == 3) {
            *p = small_to;
        }
        let kinds = [
            GarmentKind::Upper,
            GarmentKind::Lower,
            GarmentKind::Jumpsuit,
        ];
        let names = ["upper", "lower", "jumpsuit"];
        let mut out = Vec::new();
        // A triangle goes where most of its corners are (the first corner breaks a tie).
        let tri_part: Vec<u8> = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| part[v as usize]);
                if b == c { b } else { a }
            })
            .collect();
        for p in 0..3u8 {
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
                name: format!("{}/{}", self.name, names[p as usize]),
                kind: kinds[p as usize],
                vertices,
                triangles,
                triangle_uvs: tris.iter().map(|&t| self.triangle_uvs[t]).collect(),
            });
        }
        out
    }
}
