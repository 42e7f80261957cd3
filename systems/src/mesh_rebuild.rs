//! Stage MeshRebuild: the final garment meshes (the artist topology with vertex normals over the
//! resolved positions) and each body's visible skin (triangles its garments do not hide).

use crate::garment_stages::{BodyMesh, GarmentMesh, GarmentModel, GarmentOf};
use crate::plugin::BodyModelResource;
use bevy_ecs::prelude::*;
use deepcloth::body::MeshId;
use deepcloth::mesh::vertex_normals_into;
use std::collections::{HashMap, HashSet};
use std::sync::Arc;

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
    let mut hidden: HashMap<Entity, HashSet<u32>> = HashMap::new();
    for (owner, g) in garments.iter() {
        hidden
            .entry(owner.0)
            .or_default()
            .extend(g.0.hidden_body.iter().copied());
    }
    let tris = &model.model.mesh(MeshId::Body).triangles;
    for (e, mut mesh) in bodies.iter_mut() {
        let h = hidden.remove(&e).unwrap_or_default();
        let visible: Vec<[u32; 3]> = tris
            .iter()
            .filter(|t| !t.iter().any(|v| h.contains(v)))
            .copied()
            .collect();
        *mesh = BodyMesh {
            visible_triangles: Arc::new(visible),
            hidden_vertices: h.len(),
        };
    }
}
