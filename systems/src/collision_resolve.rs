//! Stage CollisionResolve: each body's collider rebuilt from its posed mesh, garment vertices
//! pushed out of the body (or to ε above it), then each outfit's layers put in order texel by
//! texel (`sim::layering`).

use crate::PosedBodyState;
use crate::resources::{BodyModelResource, RuntimeConfig};
use crate::{BodyCollider, GarmentLayer, GarmentMesh, GarmentOf, GarmentVertices};
use bevy_ecs::batching::BatchingStrategy;
use bevy_ecs::prelude::*;
use bevy_tasks::{ComputeTaskPool, ParallelSliceMut};
use deepcloth::body::MeshId;
use deepcloth::garment::Correspondence;
use deepcloth::garment::GarmentMapPlan;
use deepcloth::sim::MeshCollider;
use deepcloth::sim::{BodyContact, resolve_body_collisions_into};
use deepcloth::sim::{LayerReport, LayeredGarment, resolve_layers};
use glam::Vec3;
use std::sync::Arc;

/// Brings each body's collider to its posed mesh of this frame, in parallel across bodies: the
/// first frame builds the tree (grouped by the bone carrying each triangle), later frames refit
/// it to the new vertices (linear time; the body's topology never changes, and bone groups
/// move nearly rigidly, so the boxes stay tight) with the posed normals the pose update
/// already computed.
pub fn build_body_colliders(
    model: Res<BodyModelResource>,
    mut bodies: Query<(&PosedBodyState, &mut BodyCollider)>,
) {
    let m = &model.model;
    let tris = &m.mesh(MeshId::Body).triangles;
    bodies.par_iter_mut().for_each(|(posed, mut collider)| {
        let Some(posed) = &posed.0 else {
            return;
        };
        let positions = posed.mesh_positions(m, MeshId::Body);
        match &mut collider.0 {
            Some(c) if posed.body_normals.len() == positions.len() => {
                Arc::make_mut(c).refit(positions, &posed.body_normals);
            }
            _ => {
                let groups = &model.triangle_bones;
                collider.0 = Some(Arc::new(MeshCollider::new_grouped(positions, tris, groups)))
            }
        }
    });
}

/// Pushes garment vertices out of their body (or to ε above it), in parallel across garments.
pub fn resolve_collisions(
    config: Res<RuntimeConfig>,
    bodies: Query<&BodyCollider>,
    mut garments: Query<(
        &GarmentOf,
        &crate::GarmentModel,
        &GarmentVertices,
        &mut GarmentMesh,
    )>,
) {
    let eps = config.collision_epsilon;
    // One task a garment: garments differ in size by 6x, and small batches let the pool
    // balance them.
    garments
        .par_iter_mut()
        .batching_strategy(BatchingStrategy::fixed(1))
        .for_each(|(owner, model, verts, mut mesh)| {
            let mesh = &mut *mesh;
            mesh.positions.clone_from(&verts.0);
            mesh.layers = LayerReport::default();
            if let Ok(BodyCollider(Some(collider))) = bodies.get(owner.0) {
                // Each vertex's binding triangle starts its search (skinning keeps it close).
                let corrs = &model.0.correspondences;
                let usable = corrs.len() == mesh.positions.len();
                mesh.collisions = resolve_body_collisions_into(
                    &mut mesh.positions,
                    collider,
                    eps,
                    |i| usable.then(|| corrs[i].triangle),
                    &mut mesh.contacts,
                );
            } else {
                mesh.contacts.clear();
            }
        });
}

/// One outfit's garments taken out of their components for the layer resolve.
struct Outfit {
    collider: Arc<MeshCollider>,
    /// Inner first.
    garments: Vec<LayerWork>,
}

struct LayerWork {
    entity: Entity,
    positions: Vec<Vec3>,
    contacts: Vec<BodyContact>,
    garment: Arc<deepcloth::garment::PreparedGarment>,
    plan: Arc<GarmentMapPlan>,
    report: LayerReport,
}

/// Puts each outfit's garments in layer order: gathers each character's layered garments
/// (taking their buffers), resolves the characters in parallel, writes back.
pub fn resolve_garment_layers(
    config: Res<RuntimeConfig>,
    bodies: Query<&BodyCollider>,
    mut garments: Query<(
        Entity,
        &GarmentOf,
        &crate::GarmentModel,
        &GarmentLayer,
        &mut GarmentMesh,
    )>,
) {
    let mut by_body: std::collections::BTreeMap<Entity, Vec<(u8, Entity)>> = Default::default();
    for (e, owner, _, layer, mesh) in garments.iter() {
        if mesh.contacts.len() == mesh.positions.len() && !mesh.positions.is_empty() {
            by_body.entry(owner.0).or_default().push((layer.rank, e));
        }
    }
    let mut outfits: Vec<Outfit> = Vec::new();
    for (body, mut members) in by_body {
        let Ok(BodyCollider(Some(collider))) = bodies.get(body) else {
            continue;
        };
        if members.len() < 2 {
            continue;
        }
        members.sort_by_key(|&(rank, e)| (rank, e));
        let mut work = Vec::new();
        for (_, e) in members {
            let Ok((_, _, model, layer, mut mesh)) = garments.get_mut(e) else {
                continue;
            };
            if model.0.correspondences.len() != mesh.positions.len() {
                continue;
            }
            work.push(LayerWork {
                entity: e,
                positions: std::mem::take(&mut mesh.positions),
                contacts: std::mem::take(&mut mesh.contacts),
                garment: model.0.clone(),
                plan: layer.plan.clone(),
                report: LayerReport::default(),
            });
        }
        outfits.push(Outfit {
            collider: collider.clone(),
            garments: work,
        });
    }
    let gap = config.layer_gap;
    let pool = ComputeTaskPool::get_or_init(Default::default);
    outfits.par_splat_map_mut(pool, None, |_, chunk| {
        for outfit in chunk {
            let mut layered: Vec<LayeredGarment<'_>> = outfit
                .garments
                .iter_mut()
                .map(|g| LayeredGarment {
                    positions: &mut g.positions,
                    contacts: &mut g.contacts,
                    correspondences: &g.garment.correspondences as &[Correspondence],
                    plan: &g.plan,
                })
                .collect();
            let reports = resolve_layers(&mut layered, &outfit.collider, gap);
            drop(layered);
            for (g, r) in outfit.garments.iter_mut().zip(reports) {
                g.report = r;
            }
        }
    });
    for outfit in outfits {
        for g in outfit.garments {
            if let Ok((_, _, _, _, mut mesh)) = garments.get_mut(g.entity) {
                mesh.positions = g.positions;
                mesh.contacts = g.contacts;
                mesh.layers = g.report;
            }
        }
    }
}
