//! Stages AnimNetDecode (garment deformation through a frame-level deformer), CollisionResolve
//! (push garment vertices out of their posed body) and MeshRebuild (final normals).

use crate::components::{BodyShape, CurrentPose, PosedBodyState};
use bevy_ecs::prelude::*;
use deepcloth::body::{PosedSkeleton, ShapedBody};
use deepcloth::garment::library::PreparedGarment;
use deepcloth::mesh::vertex_normals_into;
use deepcloth::sim::MeshCollider;
use deepcloth::sim::resolve::{ResolveReport, resolve_body_collisions};
use glam::Vec3;
use std::sync::Arc;

/// The body entity a garment belongs to.
#[derive(Component, Debug, Clone, Copy)]
pub struct GarmentOf(pub Entity);

/// A garment prepared on its body's shape (rest mesh, correspondences, skin weights).
#[derive(Component, Debug, Clone)]
pub struct GarmentModel(pub Arc<PreparedGarment>);

/// The garment's deformed vertices this frame (world frame), before collision resolve.
#[derive(Component, Debug, Clone, Default)]
pub struct GarmentVertices(pub Vec<Vec3>);

/// The final mesh of this frame: positions after collision resolve and vertex normals.
#[derive(Component, Debug, Clone, Default)]
pub struct GarmentMesh {
    /// Positions (world frame).
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Vec<Vec3>,
    /// What collision resolve did this frame.
    pub collisions: ResolveReport,
}

/// The posed body as a collider, rebuilt every frame (none before the first posed frame).
#[derive(Component, Debug, Clone, Default)]
pub struct BodyCollider(pub Option<Arc<MeshCollider>>);

/// One garment of the frame, as a deformer sees it.
pub struct DeformInput<'a> {
    /// The garment.
    pub garment: &'a PreparedGarment,
    /// Its body's shape.
    pub body: &'a ShapedBody,
    /// Its body's posed skeleton this frame.
    pub skeleton: &'a PosedSkeleton,
}

/// Deforms all garments of a frame at once (so a network can batch them).
pub trait GarmentDeformer: Send + Sync {
    /// One vertex list a garment, in the order of `frame`.
    fn deform(&self, frame: &[DeformInput<'_>]) -> Vec<Vec<Vec3>>;
}

/// Linear blend skinning through each garment's body binding: the game-engine default and
/// the fidelity baseline.
#[derive(Debug, Clone, Copy, Default)]
pub struct SkinnedDeformer;

impl GarmentDeformer for SkinnedDeformer {
    fn deform(&self, frame: &[DeformInput<'_>]) -> Vec<Vec<Vec3>> {
        frame
            .iter()
            .map(|f| f.garment.skinned(f.body, f.skeleton))
            .collect()
    }
}

/// The deformer the AnimNetDecode stage uses. Default: [`SkinnedDeformer`].
#[derive(Resource)]
pub struct ActiveDeformer(pub Box<dyn GarmentDeformer>);

impl Default for ActiveDeformer {
    fn default() -> Self {
        ActiveDeformer(Box::new(SkinnedDeformer))
    }
}

/// Gathers every garment of the frame, calls the deformer once, writes the vertices back.
pub fn deform_garments(
    deformer: Res<ActiveDeformer>,
    bodies: Query<(&BodyShape, &PosedBodyState, &CurrentPose)>,
    mut garments: Query<(Entity, &GarmentOf, &GarmentModel, &mut GarmentVertices)>,
) {
    let mut order = Vec::new();
    let mut inputs = Vec::new();
    for (e, owner, model, _) in garments.iter() {
        let Ok((shape, posed, current)) = bodies.get(owner.0) else {
            continue;
        };
        let Some(skeleton) = posed.0.skeleton.as_ref() else {
            continue;
        };
        if current.fault.is_some() {
            continue;
        }
        order.push(e);
        inputs.push(DeformInput {
            garment: &model.0,
            body: &shape.0,
            skeleton,
        });
    }
    let out = deformer.0.deform(&inputs);
    drop(inputs);
    for (e, verts) in order.into_iter().zip(out) {
        if let Ok((_, _, _, mut v)) = garments.get_mut(e) {
            v.0 = verts;
        }
    }
}

/// Rebuilds each body's collider from its posed mesh, in parallel across bodies.
pub fn build_body_colliders(
    model: Res<crate::plugin::BodyModelResource>,
    mut bodies: Query<(&PosedBodyState, &mut BodyCollider)>,
) {
    let m = &model.model;
    let tris = &m.mesh(deepcloth::body::MeshId::Body).triangles;
    bodies.par_iter_mut().for_each(|(posed, mut collider)| {
        if !posed.0.positions.is_empty() {
            collider.0 = Some(Arc::new(MeshCollider::new(
                posed.0.mesh_positions(m, deepcloth::body::MeshId::Body),
                tris,
            )));
        }
    });
}

/// Pushes garment vertices out of their body (or to ε above it), in parallel across garments.
pub fn resolve_collisions(
    config: Res<crate::plugin::RuntimeConfig>,
    bodies: Query<&BodyCollider>,
    mut garments: Query<(&GarmentOf, &GarmentVertices, &mut GarmentMesh)>,
) {
    let eps = config.collision_epsilon;
    garments
        .par_iter_mut()
        .for_each(|(owner, verts, mut mesh)| {
            mesh.positions.clone_from(&verts.0);
            if let Ok(BodyCollider(Some(collider))) = bodies.get(owner.0) {
                mesh.collisions = resolve_body_collisions(&mut mesh.positions, collider, eps);
            }
        });
}

/// Final normals of each garment mesh.
pub fn rebuild_meshes(mut garments: Query<(&GarmentModel, &mut GarmentMesh)>) {
    garments.par_iter_mut().for_each(|(model, mut mesh)| {
        let mesh = &mut *mesh;
        vertex_normals_into(
            &mesh.positions,
            &model.0.garment.triangles,
            &mut mesh.normals,
        );
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::*;
    use bevy_app::App;
    use deepcloth::body::{BodyModel, MacroParams};
    use deepcloth::garment::BodySurface;
    use deepcloth::garment::library::prepare;
    use deepcloth::motion::{Bvh, JointMap, Retargeter};

    #[test]
    fn garments_are_deformed_resolved_and_rebuilt_every_frame() {
        let model = BodyModel::load_default().unwrap();
        let body = Arc::new(model.shape(&MacroParams::default()).unwrap());
        let surface = BodySurface::new(&model, &body);
        let bvh = Bvh::read(&deepcloth::assets::pose_clip_path("01_01")).unwrap();
        let rt = Retargeter::new(&bvh, JointMap::detect(&bvh), &body.skeleton).unwrap();
        let mut clip = rt.clip(&bvh).unwrap();
        clip.poses.drain(..600);
        clip.poses.truncate(120);
        let mut app = App::new();
        app.add_plugins(two_core_task_pools());
        app.add_plugins(DeepClothPlugin {
            model: model.clone(),
            config: RuntimeConfig::default(),
        });
        app.finish();
        app.cleanup();
        let b = app
            .world_mut()
            .spawn(CharacterBundle::new(
                body.clone(),
                PoseSource::Clip {
                    clip: Arc::new(clip),
                    offset: 0.0,
                    looping: true,
                },
            ))
            .id();
        let garments: Vec<Entity> = prepare("female_casualsuit01", &model, &body, &surface)
            .unwrap()
            .into_iter()
            .map(|p| {
                app.world_mut()
                    .spawn((
                        GarmentOf(b),
                        GarmentModel(Arc::new(p)),
                        GarmentVertices::default(),
                        GarmentMesh::default(),
                    ))
                    .id()
            })
            .collect();
        assert_eq!(garments.len(), 2);
        for _ in 0..5 {
            app.update();
        }
        let w = app.world();
        let posed = &w.get::<PosedBodyState>(b).unwrap().0;
        let collider = MeshCollider::new(
            posed.mesh_positions(&model, deepcloth::body::MeshId::Body),
            &model.mesh(deepcloth::body::MeshId::Body).triangles,
        );
        for &g in &garments {
            let mesh = w.get::<GarmentMesh>(g).unwrap();
            let model_g = &w.get::<GarmentModel>(g).unwrap().0;
            assert_eq!(mesh.positions.len(), model_g.rest.len());
            assert!(mesh.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-3));
            // In the armpit crease a push along one side's normal can end inside the other side
            // (measured: 7 of 1,311 T-shirt vertices, 1–2 mm deep).
            let c = mesh.collisions;
            assert!(
                c.inside_after < 0.01 && c.inside_after <= c.inside_before,
                "{}: {c:?}",
                model_g.garment.name
            );
            let inside = mesh
                .positions
                .iter()
                .filter(|p| collider.signed_distance(**p).0 < 0.0)
                .count();
            assert_eq!(
                inside as f32 / mesh.positions.len() as f32,
                c.inside_after,
                "the report matches the mesh"
            );
            // Skinned garments follow the body: every vertex within 10 cm of the skin.
            let far = mesh
                .positions
                .iter()
                .map(|p| collider.signed_distance(*p).0)
                .fold(0.0f32, f32::max);
            assert!(far < 0.1, "{}: {far} m off the body", model_g.garment.name);
        }
    }
}
