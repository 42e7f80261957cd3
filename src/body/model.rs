//! The body model: shape a body from macro parameters, then pose it.

use crate::Result;
use crate::body::MacroParams;
use crate::body::{BodyBundle, MeshPart, TARGET_STEP_M};
use crate::body::{BoneTransforms, SkinningMethod, skin_dual_quaternion, skin_linear};
use crate::mesh::vertex_normals_into;
use crate::rig::Pose;
use crate::rig::{PosedSkeleton, RootFrame, Skeleton};
use glam::Vec3;
use std::path::Path;
use std::sync::Arc;

/// The meshes of the body bundle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshId {
    /// The skin (hm08 vertices 0–13379).
    Body,
    /// `helper-tights`, a full-body suit that MakeHuman outfits bind to.
    Tights,
    /// `helper-skirt`, hip to shin.
    Skirt,
}

impl MeshId {
    /// The bundle's name for this mesh.
    pub fn name(self) -> &'static str {
        match self {
            MeshId::Body => "body",
            MeshId::Tights => "helper-tights",
            MeshId::Skirt => "helper-skirt",
        }
    }
    /// All meshes, in row order.
    pub const ALL: [MeshId; 3] = [MeshId::Body, MeshId::Tights, MeshId::Skirt];
}

/// The loaded body bundle, shared by every shaped body.
#[derive(Debug, Clone)]
pub struct BodyModel {
    bundle: Arc<BodyBundle>,
    mesh_index: [usize; 3],
}

impl BodyModel {
    /// Wraps a bundle; fails if a mesh is missing.
    pub fn new(bundle: BodyBundle) -> Result<Self> {
        let mut mesh_index = [0; 3];
        for (k, id) in MeshId::ALL.iter().enumerate() {
            mesh_index[k] = bundle
                .meshes
                .iter()
                .position(|m| m.name == id.name())
                .ok_or_else(|| {
                    crate::Error::InvalidArgument(format!(
                        "body bundle has no mesh `{}`",
                        id.name()
                    ))
                })?;
        }
        Ok(BodyModel {
            bundle: Arc::new(bundle),
            mesh_index,
        })
    }

    /// Loads a bundle file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::new(BodyBundle::read(path)?)
    }

    /// Loads the committed bundle (`assets/body/hm08.dcbody`).
    pub fn load_default() -> Result<Self> {
        Self::load(&crate::assets::body_bundle_path())
    }

    /// The underlying bundle.
    pub fn bundle(&self) -> &BodyBundle {
        &self.bundle
    }

    /// One of the meshes.
    pub fn mesh(&self, id: MeshId) -> &MeshPart {
        &self.bundle.meshes[self.mesh_index[id as usize]]
    }

    /// For each triangle of mesh `id`, the bone with the largest summed skin weight over its
    /// corners: the part of the body that carries it (colliders group their trees by it).
    pub fn triangle_bones(&self, id: MeshId) -> Vec<u32> {
        let mesh = self.mesh(id);
        let w = &self.bundle().skin;
        mesh.triangles
            .iter()
            .map(|t| {
                let mut best: Vec<(u16, f32)> = Vec::with_capacity(12);
                for &v in t {
                    let r = mesh.row_start as usize + v as usize;
                    for i in w.offsets[r] as usize..w.offsets[r + 1] as usize {
                        match best.iter_mut().find(|b| b.0 == w.bones[i]) {
                            Some(b) => b.1 += w.weights[i],
                            None => best.push((w.bones[i], w.weights[i])),
                        }
                    }
                }
                best.iter()
                    .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                    .map_or(0, |b| b.0 as u32)
            })
            .collect()
    }

    /// Rows of all meshes (the anchors follow them).
    pub fn mesh_rows(&self) -> usize {
        self.bundle
            .meshes
            .iter()
            .map(|m| (m.row_start + m.row_count) as usize)
            .max()
            .unwrap_or(0)
    }

    /// Row of hm08 vertex `v`, if one of the kept meshes has it.
    pub fn row_of_source_vertex(&self, v: u32) -> Option<usize> {
        self.bundle.source_index.iter().position(|&s| s == v)
    }

    /// Shapes the body: blends the macro targets and places the joints.
    pub fn shape(&self, params: &MacroParams) -> Result<ShapedBody> {
        params.validate()?;
        let b = &*self.bundle;
        let n = b.rest.len();
        let labels = params.label_weights(&b.macros);
        let mut acc = vec![[0f32; 3]; n];
        for t in &b.targets {
            let w = MacroParams::target_weight(&labels, &t.name);
            if w.abs() < 1e-6 {
                continue;
            }
            let w = w * TARGET_STEP_M;
            let (xs, rest) = t.deltas.split_at(n);
            let (ys, zs) = rest.split_at(n);
            for (r, a) in acc.iter_mut().enumerate() {
                a[0] += w * xs[r] as f32;
                a[1] += w * ys[r] as f32;
                a[2] += w * zs[r] as f32;
            }
        }
        let rest: Vec<Vec3> = b
            .rest
            .iter()
            .zip(&acc)
            .map(|(p, d)| *p + Vec3::from_array(*d))
            .collect();
        let skeleton = crate::body::place_skeleton(&b.bones, &rest);
        let body = self.mesh(MeshId::Body);
        let s = body.row_start as usize;
        let mut rest_normals = Vec::new();
        vertex_normals_into(
            &rest[s..s + body.row_count as usize],
            &body.triangles,
            &mut rest_normals,
        );
        Ok(ShapedBody {
            model: self.clone(),
            params: *params,
            rest,
            skeleton,
            body_rest_normals: rest_normals,
        })
    }
}

/// A body of one shape in its rest pose.
#[derive(Debug, Clone)]
pub struct ShapedBody {
    /// The model it came from.
    pub model: BodyModel,
    /// Its shape.
    pub params: MacroParams,
    /// Rest positions of all rows (meshes, then anchors).
    pub rest: Vec<Vec3>,
    /// Joints placed on this shape.
    pub skeleton: Skeleton,
    /// Rest normals of the body mesh.
    pub body_rest_normals: Vec<Vec3>,
}

/// A posed body: the meshes' vertices (all mesh rows), body normals and the posed joints.
#[derive(Debug, Clone)]
pub struct PosedBody {
    /// Posed positions of every mesh row (world frame).
    pub positions: Vec<Vec3>,
    /// Area-weighted normals of the body mesh, from the posed triangles.
    pub body_normals: Vec<Vec3>,
    /// The posed skeleton.
    pub skeleton: PosedSkeleton,
    /// The character's root frame in this pose.
    pub root: RootFrame,
}

impl ShapedBody {
    /// Rest positions of one mesh.
    pub fn mesh_rest(&self, id: MeshId) -> &[Vec3] {
        let m = self.model.mesh(id);
        &self.rest[m.row_start as usize..(m.row_start + m.row_count) as usize]
    }

    /// Poses every mesh row. `pose` must match the rig (see [`Pose::validate`]).
    pub fn pose(&self, pose: &Pose, method: SkinningMethod) -> Result<PosedBody> {
        pose.validate(self.skeleton.len())?;
        let skeleton = self.skeleton.forward(pose);
        let mut out = PosedBody {
            positions: Vec::new(),
            body_normals: Vec::new(),
            root: RootFrame::of(&self.skeleton, &skeleton),
            skeleton,
        };
        self.skin_into(method, &mut out);
        Ok(out)
    }

    /// Like [`ShapedBody::pose`], reusing `out`'s buffers (left as they were when the pose is
    /// refused).
    pub fn pose_into(
        &self,
        pose: &Pose,
        method: SkinningMethod,
        out: &mut PosedBody,
    ) -> Result<()> {
        pose.validate(self.skeleton.len())?;
        out.skeleton = self.skeleton.forward(pose);
        out.root = RootFrame::of(&self.skeleton, &out.skeleton);
        self.skin_into(method, out);
        Ok(())
    }

    /// Skins every mesh row and the body normals for `out.skeleton`.
    fn skin_into(&self, method: SkinningMethod, out: &mut PosedBody) {
        let t = BoneTransforms::new(&self.skeleton, &out.skeleton);
        let rows = self.model.mesh_rows();
        out.positions.resize(rows, Vec3::ZERO);
        let weights = &self.model.bundle().skin;
        match method {
            SkinningMethod::Linear => {
                skin_linear(&self.rest, None, weights, 0, &t, &mut out.positions, None)
            }
            SkinningMethod::DualQuaternion => {
                skin_dual_quaternion(&self.rest, weights, 0, &t, &mut out.positions)
            }
        }
        let body = self.model.mesh(MeshId::Body);
        let s = body.row_start as usize;
        vertex_normals_into(
            &out.positions[s..s + body.row_count as usize],
            &body.triangles,
            &mut out.body_normals,
        );
    }
}

impl PosedBody {
    /// Posed positions of one mesh of `model`.
    pub fn mesh_positions<'a>(&'a self, model: &BodyModel, id: MeshId) -> &'a [Vec3] {
        let m = model.mesh(id);
        &self.positions[m.row_start as usize..(m.row_start + m.row_count) as usize]
    }
}
