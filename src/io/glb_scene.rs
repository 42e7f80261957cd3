//! An animated glTF scene: bodies as skinned meshes driven by joint animation, garments as
//! morph targets (one a frame after the first, weights animated one-hot), all on one clock.
//!
//! The skeleton follows the rig's convention (rest-aligned rotations, `body::rig`): a joint
//! node's translation is its rest offset from its parent, its rotation the pose's local
//! rotation, and its inverse bind matrix the translation by minus its rest head, so a viewer's
//! skinning reproduces `world[b] (v - head[b]) + head'[b]`. Each body hangs under a placement
//! node that puts it on the crowd's grid.

use crate::io::glb::{check_mesh, material};
use crate::io::gltf_builder::GltfBuilder;
use crate::rig::Pose;
use crate::rig::Skeleton;
use crate::{Error, Result};
use glam::{Mat4, Vec3};
use serde_json::{Value, json};

/// A skinned body and its animation.
pub struct SkinnedBody<'a> {
    /// Node name.
    pub name: &'a str,
    /// Rest positions (the shaped body, before placement).
    pub positions: &'a [Vec3],
    /// Rest normals.
    pub normals: &'a [Vec3],
    /// Triangles to draw (skin under the garments left out).
    pub triangles: &'a [[u32; 3]],
    /// Up to four joints a vertex.
    pub joints: &'a [[u8; 4]],
    /// Their weights (summing to one).
    pub weights: &'a [[f32; 4]],
    /// The rig on this shape.
    pub skeleton: &'a Skeleton,
    /// Where the character stands.
    pub placement: Vec3,
    /// One pose a frame.
    pub poses: &'a [Pose],
    /// Base colour, linear RGB.
    pub colour: [f32; 3],
}

/// A mesh whose vertices move freely: one vertex list a frame (world frame).
pub struct AnimatedMesh<'a> {
    /// Node name.
    pub name: &'a str,
    /// Triangles.
    pub triangles: &'a [[u32; 3]],
    /// Positions of every frame.
    pub positions: &'a [Vec<Vec3>],
    /// Normals of every frame.
    pub normals: &'a [Vec<Vec3>],
    /// Base colour, linear RGB.
    pub colour: [f32; 3],
}

/// A scene of skinned bodies and animated meshes sharing `frame_time`.
pub struct AnimatedScene<'a> {
    /// Bodies.
    pub bodies: Vec<SkinnedBody<'a>>,
    /// Garments.
    pub meshes: Vec<AnimatedMesh<'a>>,
    /// Seconds a frame.
    pub frame_time: f32,
}

impl AnimatedScene<'_> {
    /// Bytes the `.glb` will take, roughly (binary data only; the JSON adds a few kB).
    pub fn estimated_bytes(&self) -> usize {
        let bodies: usize = self
            .bodies
            .iter()
            .map(|b| {
                skinned_body_bytes(
                    b.positions.len(),
                    b.triangles.len(),
                    b.skeleton.len(),
                    b.poses.len(),
                )
            })
            .sum();
        let meshes: usize = self
            .meshes
            .iter()
            .map(|m| {
                let n = m.positions.first().map_or(0, Vec::len);
                animated_mesh_bytes(n, m.triangles.len(), m.positions.len())
            })
            .sum();
        bodies + meshes
    }
}

/// Binary bytes a skinned body takes: positions, normals, joints and weights a vertex, indices,
/// and a rotation a bone plus the root translation and a time a frame.
pub fn skinned_body_bytes(vertices: usize, triangles: usize, bones: usize, frames: usize) -> usize {
    vertices * (12 + 12 + 4 + 16) + triangles * 12 + frames * (bones * 16 + 12 + 4)
}

/// Binary bytes a morphing mesh takes: a position and normal (or their deltas) a vertex a
/// frame, indices, and a weight a target a frame.
pub fn animated_mesh_bytes(vertices: usize, triangles: usize, frames: usize) -> usize {
    frames * vertices * 24 + triangles * 12 + frames * frames.saturating_sub(1) * 4
}

fn check_frames(name: &str, frames: usize, expected: usize) -> Result<()> {
    if frames != expected {
        return Err(Error::InvalidArgument(format!(
            "`{name}` has {frames} frames, the scene {expected}"
        )));
    }
    Ok(())
}

/// Builds the `.glb` of an animated scene.
pub fn animated_scene_glb(scene: &AnimatedScene<'_>) -> Result<Vec<u8>> {
    let frames = scene
        .bodies
        .first()
        .map(|b| b.poses.len())
        .or_else(|| scene.meshes.first().map(|m| m.positions.len()))
        .unwrap_or(0);
    if frames == 0 {
        return Err(Error::InvalidArgument(
            "an animated scene needs frames".into(),
        ));
    }
    let mut b = GltfBuilder::new();
    let (mut nodes, mut meshes, mut materials, mut skins) = (vec![], vec![], vec![], vec![]);
    let mut roots = Vec::new();
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let times: Vec<f32> = (0..frames).map(|k| k as f32 * scene.frame_time).collect();
    let time_acc = (frames > 1).then(|| {
        b.floats(
            &times,
            "SCALAR",
            None,
            Some((vec![0.0], vec![*times.last().expect("frames")])),
        )
    });
    let mut animate = |b: &mut GltfBuilder, node: usize, path: &str, values: &[f32], kind: &str| {
        if let Some(input) = time_acc {
            let output = b.floats(values, kind, None, None);
            samplers.push(json!({"input": input, "output": output, "interpolation": "LINEAR"}));
            channels.push(
                json!({"sampler": samplers.len() - 1, "target": {"node": node, "path": path}}),
            );
        }
    };
    for body in &scene.bodies {
        check_mesh(body.name, body.positions, body.triangles)?;
        check_frames(body.name, body.poses.len(), frames)?;
        let n = body.positions.len();
        if body.normals.len() != n || body.joints.len() != n || body.weights.len() != n {
            return Err(Error::InvalidArgument(format!(
                "`{}`: attribute counts differ from its {n} vertices",
                body.name
            )));
        }
        let s = body.skeleton;
        let bones = s.len();
        if body.poses.iter().any(|p| p.rotations.len() != bones) {
            return Err(Error::InvalidArgument(format!(
                "`{}`: a pose does not match its {bones}-bone rig",
                body.name
            )));
        }
        // Nodes: placement, then one a joint (parents first, as in the rig), then the mesh.
        let placement = nodes.len();
        roots.push(placement);
        nodes.push(json!({"name": body.name, "translation": body.placement.to_array()}));
        let first_joint = nodes.len();
        for j in 0..bones {
            let offset = match s.parents[j] {
                Some(p) => s.heads[j] - s.heads[p],
                None => s.heads[j],
            };
            nodes.push(json!({"name": format!("{}/{}", body.name, s.names[j]), "translation": offset.to_array()}));
        }
        for j in 0..bones {
            let children: Vec<usize> = s.children(j).map(|c| first_joint + c).collect();
            if !children.is_empty() {
                nodes[first_joint + j]["children"] = json!(children);
            }
            if s.parents[j].is_none() {
                let c = nodes[placement]["children"].as_array().cloned();
                let mut c = c.unwrap_or_default();
                c.push(json!(first_joint + j));
                nodes[placement]["children"] = Value::Array(c);
            }
        }
        let ibm: Vec<f32> = s
            .heads
            .iter()
            .flat_map(|h| Mat4::from_translation(-*h).to_cols_array())
            .collect();
        let ibm = b.floats(&ibm, "MAT4", None, None);
        skins.push(json!({"inverseBindMatrices": ibm, "skeleton": placement,
            "joints": (first_joint..first_joint + bones).collect::<Vec<_>>()}));
        let pos = b.positions(body.positions);
        let nor = b.vectors(body.normals);
        let jnt = b.joints(body.joints);
        let wts: Vec<f32> = body.weights.iter().flatten().copied().collect();
        let wts = b.floats(
            &wts,
            "VEC4",
            Some(crate::io::gltf_builder::ARRAY_BUFFER),
            None,
        );
        let idx = b.indices(body.triangles);
        materials.push(material(body.name, body.colour));
        meshes.push(json!({"name": body.name, "primitives": [{"attributes": {"POSITION": pos, "NORMAL": nor, "JOINTS_0": jnt, "WEIGHTS_0": wts}, "indices": idx, "material": materials.len() - 1, "mode": 4}]}));
        roots.push(nodes.len());
        nodes.push(json!({"name": format!("{}/skin", body.name), "mesh": meshes.len() - 1, "skin": skins.len() - 1}));
        for j in 0..bones {
            let rot: Vec<f32> = body
                .poses
                .iter()
                .flat_map(|p| p.rotations[j].normalize().to_array())
                .collect();
            animate(&mut b, first_joint + j, "rotation", &rot, "VEC4");
            if s.parents[j].is_none() {
                let tr: Vec<f32> = body
                    .poses
                    .iter()
                    .flat_map(|p| (s.heads[j] + p.root_translation).to_array())
                    .collect();
                animate(&mut b, first_joint + j, "translation", &tr, "VEC3");
            }
        }
    }
    for m in &scene.meshes {
        check_frames(m.name, m.positions.len(), frames)?;
        check_frames(m.name, m.normals.len(), frames)?;
        check_mesh(m.name, &m.positions[0], m.triangles)?;
        let n = m.positions[0].len();
        for (k, (p, q)) in m.positions.iter().zip(m.normals.iter()).enumerate() {
            if p.len() != n || q.len() != n || p.iter().any(|x| !x.is_finite()) {
                return Err(Error::InvalidArgument(format!(
                    "`{}` frame {k}: {} positions and {} normals for {n} vertices, or a non-finite one",
                    m.name,
                    p.len(),
                    q.len()
                )));
            }
        }
        let unit = |v: &[Vec3]| -> Vec<Vec3> {
            v.iter()
                .map(|x| x.try_normalize().unwrap_or(Vec3::Y))
                .collect()
        };
        let base_n = unit(&m.normals[0]);
        let pos = b.positions(&m.positions[0]);
        let nor = b.vectors(&base_n);
        let mut targets = Vec::new();
        for k in 1..frames {
            let dp: Vec<Vec3> = m.positions[k]
                .iter()
                .zip(&m.positions[0])
                .map(|(a, z)| *a - *z)
                .collect();
            let dn: Vec<Vec3> = unit(&m.normals[k])
                .iter()
                .zip(&base_n)
                .map(|(a, z)| *a - *z)
                .collect();
            targets.push(json!({"POSITION": b.positions(&dp), "NORMAL": b.vectors(&dn)}));
        }
        let idx = b.indices(m.triangles);
        materials.push(material(m.name, m.colour));
        let mut primitive = json!({"attributes": {"POSITION": pos, "NORMAL": nor}, "indices": idx, "material": materials.len() - 1, "mode": 4});
        let mut mesh = json!({"name": m.name});
        if !targets.is_empty() {
            primitive["targets"] = Value::Array(targets);
            mesh["weights"] = json!(vec![0.0f32; frames - 1]);
        }
        mesh["primitives"] = json!([primitive]);
        meshes.push(mesh);
        let node = nodes.len();
        roots.push(node);
        nodes.push(json!({"name": m.name, "mesh": meshes.len() - 1}));
        let mut w = vec![0.0f32; frames * (frames - 1)];
        for k in 1..frames {
            w[k * (frames - 1) + (k - 1)] = 1.0;
        }
        if frames > 1 {
            animate(&mut b, node, "weights", &w, "SCALAR");
        }
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "deepcloth"},
        "scene": 0,
        "scenes": [{"nodes": roots}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
    });
    if !skins.is_empty() {
        doc["skins"] = Value::Array(skins);
    }
    if !channels.is_empty() {
        doc["animations"] = json!([{"name": "crowd", "samplers": samplers, "channels": channels}]);
    }
    Ok(b.finish(doc))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    fn two_bone() -> Skeleton {
        Skeleton {
            names: vec!["root".into(), "tip".into()],
            parents: vec![None, Some(0)],
            heads: vec![Vec3::ZERO, Vec3::Y],
            tails: vec![Vec3::Y, Vec3::Y * 2.0],
            frames: vec![Quat::IDENTITY; 2],
        }
    }

    fn doc(bytes: &[u8]) -> Value {
        let n = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
        serde_json::from_slice(&bytes[20..20 + n]).unwrap()
    }

    #[test]
    fn skinned_body_and_morphing_mesh_share_one_animation() {
        let s = two_bone();
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let mut bent = Pose::rest(2);
        bent.rotations[1] = Quat::from_rotation_z(0.5);
        let poses = [Pose::rest(2), bent.clone(), bent];
        let frames: Vec<Vec<Vec3>> = (0..3)
            .map(|k| vec![Vec3::X * k as f32, Vec3::Y, Vec3::Z])
            .collect();
        let normals = vec![vec![Vec3::Z; 3]; 3];
        let scene = AnimatedScene {
            bodies: vec![SkinnedBody {
                name: "c0",
                positions: &p,
                normals: &[Vec3::Z; 4],
                triangles: &[[0, 1, 2], [1, 3, 2]],
                joints: &[[0, 0, 0, 0], [0, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]],
                weights: &[[1.0, 0.0, 0.0, 0.0]; 4],
                skeleton: &s,
                placement: Vec3::new(2.0, 0.0, 0.0),
                poses: &poses,
                colour: [0.8; 3],
            }],
            meshes: vec![AnimatedMesh {
                name: "c0/shirt",
                triangles: &[[0, 1, 2]],
                positions: &frames,
                normals: &normals,
                colour: [0.2; 3],
            }],
            frame_time: 1.0 / 30.0,
        };
        let bytes = animated_scene_glb(&scene).unwrap();
        assert_eq!(&bytes[..4], b"glTF");
        let d = doc(&bytes);
        // Placement, two joints, the skinned mesh node, the garment node.
        assert_eq!(d["nodes"].as_array().unwrap().len(), 5);
        assert_eq!(d["nodes"][2]["translation"], json!([0.0, 1.0, 0.0]));
        assert_eq!(d["skins"][0]["joints"], json!([1, 2]));
        // Two rotation channels, one root translation, one weights channel.
        assert_eq!(d["animations"][0]["channels"].as_array().unwrap().len(), 4);
        assert_eq!(
            d["meshes"][1]["primitives"][0]["targets"]
                .as_array()
                .unwrap()
                .len(),
            2
        );
        assert!(scene.estimated_bytes() <= bytes.len());
    }

    #[test]
    fn mismatched_frame_counts_are_refused() {
        let s = two_bone();
        let poses = [Pose::rest(2)];
        let frames = vec![vec![Vec3::X, Vec3::Y, Vec3::Z]; 2];
        let normals = vec![vec![Vec3::Z; 3]; 2];
        let scene = AnimatedScene {
            bodies: vec![SkinnedBody {
                name: "c0",
                positions: &[Vec3::ZERO, Vec3::X, Vec3::Y],
                normals: &[Vec3::Z; 3],
                triangles: &[[0, 1, 2]],
                joints: &[[0; 4]; 3],
                weights: &[[1.0, 0.0, 0.0, 0.0]; 3],
                skeleton: &s,
                placement: Vec3::ZERO,
                poses: &poses,
                colour: [0.8; 3],
            }],
            meshes: vec![AnimatedMesh {
                name: "g",
                triangles: &[[0, 1, 2]],
                positions: &frames,
                normals: &normals,
                colour: [0.2; 3],
            }],
            frame_time: 0.1,
        };
        let e = animated_scene_glb(&scene).unwrap_err().to_string();
        assert!(e.contains("`g` has 2 frames"), "{e}");
    }
}
