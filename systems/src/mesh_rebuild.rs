//! Stage MeshRebuild: the final garment meshes (the artist topology with vertex normals over the
//! resolved positions, and in regenerate mode a mesh regenerated from the posed map) and each
//! body's visible skin (triangles its garments do not hide).

use crate::resources::{BodyModelResource, RuntimeConfig};
use crate::{BodyMapsState, PosedBodyState};
use crate::{BodyMesh, GarmentLayer, GarmentMesh, GarmentModel, GarmentOf, MeshRebuildMode};
use bevy_ecs::prelude::*;
use deepcloth::body::MeshId;
use deepcloth::garment::regenerate_posed;
use deepcloth::mesh::{triangles_without, vertex_normals_into};
use std::collections::HashMap;
use std::sync::Arc;

/// Final normals of each garment mesh, and in regenerate mode the mesh regenerated from the
/// garment's posed map on its body's maps.
pub fn rebuild_meshes(
    config: Res<RuntimeConfig>,
    model: Res<BodyModelResource>,
    bodies: Query<(&PosedBodyState, &BodyMapsState)>,
    mut garments: Query<(
        &GarmentOf,
        &GarmentModel,
        Option<&GarmentLayer>,
        &mut GarmentMesh,
    )>,
) {
    let regenerate = config.mesh_rebuild == MeshRebuildMode::Regenerated;
    let body_tris = &model.model.mesh(MeshId::Body).triangles;
    garments
        .par_iter_mut()
        .for_each(|(owner, garment, layer, mut mesh)| {
            let mesh = &mut *mesh;
            // A garment faulted on its first frame has no vertices yet.
            if mesh.positions.len() != garment.0.rest.len() {
                mesh.normals.clear();
                mesh.regenerated = None;
                return;
            }
            vertex_normals_into(
                &mesh.positions,
                &garment.0.garment.triangles,
                &mut mesh.normals,
            );
            mesh.regenerated = None;
            if !regenerate || mesh.positions.is_empty() {
                return;
            }
            let (Some(layer), Ok((posed, maps))) = (layer, bodies.get(owner.0)) else {
                return;
            };
            let Some(posed) = &posed.0 else { return };
            let root = posed.root;
            if maps.0.res != layer.plan.res {
                return;
            }
            mesh.regenerated = Some(regenerate_posed(
                &layer.plan,
                &mesh.positions,
                &garment.0.correspondences,
                posed.mesh_positions(&model.model, MeshId::Body),
                body_tris,
                &root,
                &maps.0,
            ));
        });
}

/// Recomputes the visible body triangles of every body when garments were added or removed
/// (a body without garments shows all of its skin).
pub fn update_visible_skin(
    model: Res<BodyModelResource>,
    added: Query<(), Added<GarmentOf>>,
    mut removed: RemovedComponents<GarmentOf>,
    garments: Query<(&GarmentOf, &GarmentModel)>,
    mut bodies: Query<(Entity, &mut BodyMesh)>,
) {
    let changed = !added.is_empty() || removed.read().count() > 0;
    let uninitialised = bodies.iter().any(|(_, m)| m.visible_triangles.is_empty());
    if !changed && !uninitialised {
        return;
    }
    let mut hidden: HashMap<Entity, Vec<u32>> = HashMap::new();
    for (owner, g) in garments.iter() {
        hidden
            .entry(owner.0)
            .or_default()
            .extend(g.0.hidden_body.iter().copied());
    }
    let tris = &model.model.mesh(MeshId::Body).triangles;
    for (e, mut mesh) in bodies.iter_mut() {
        let mut h = hidden.remove(&e).unwrap_or_default();
        h.sort_unstable();
        h.dedup();
        *mesh = BodyMesh {
            visible_triangles: Arc::new(triangles_without(tris, &h)),
            hidden_vertices: h.len(),
        };
    }
}
