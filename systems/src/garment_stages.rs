//! Components of garment entities, and of body entities for the garment stages
//! (AnimNetDecode in `deform.rs`, CollisionResolve in `collision_resolve.rs`, MeshRebuild in
//! `mesh_rebuild.rs`).

use bevy_ecs::prelude::*;
use deepcloth::garment::library::PreparedGarment;
use deepcloth::garment::uv_map::GarmentMapPlan;
use deepcloth::sim::MeshCollider;
use deepcloth::sim::layering::LayerReport;
use deepcloth::sim::resolve::{BodyContact, ResolveReport};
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
    /// What collision resolve did this frame against the body.
    pub collisions: ResolveReport,
    /// What the layer resolve did this frame (against the outfit's inner garments).
    pub layers: LayerReport,
    /// Each vertex's signed distance and body normal after collision resolve.
    pub contacts: Vec<BodyContact>,
    /// In [`MeshRebuildMode::Regenerated`], the mesh regenerated from the garment's posed map
    /// (its own topology, world frame); `None` otherwise or for garments without a layer plan.
    pub regenerated: Option<deepcloth::garment::regenerate::RegeneratedMesh>,
}

/// What the mesh rebuild stage produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MeshRebuildMode {
    /// The artist topology over the resolved vertices, with vertex normals.
    #[default]
    Artist,
    /// Also a mesh regenerated from the posed shift map and the mask alone (what an edited or
    /// interpolated garment, which has no artist mesh, is drawn with).
    Regenerated,
}

/// Why the deformer could not deform this garment this frame (it keeps its last vertices).
#[derive(Component, Debug, Clone, Default)]
pub struct GarmentFault(pub Option<String>);

/// Where a garment sits in its outfit's layers, and its map plan on the body chart (the layer
/// resolve works texel by texel). Garments without one are not layered.
#[derive(Component, Debug, Clone)]
pub struct GarmentLayer {
    /// Larger is further out (`GarmentKind::layer_rank` gives the default order of kinds);
    /// equal ranks keep their spawn order.
    pub rank: u8,
    /// The garment's map plan on the body chart at the runtime's resolution.
    pub plan: Arc<GarmentMapPlan>,
}

/// Everything a garment entity needs: `world.spawn(GarmentBundle::new(body, prepared, layer))`.
#[derive(Bundle)]
pub struct GarmentBundle {
    /// Its body.
    pub of: GarmentOf,
    /// The prepared garment.
    pub model: GarmentModel,
    /// Deformed vertices.
    pub vertices: GarmentVertices,
    /// Final mesh.
    pub mesh: GarmentMesh,
    /// Deformer fault.
    pub fault: GarmentFault,
}

impl GarmentBundle {
    /// A garment of body `body`.
    pub fn new(body: Entity, garment: Arc<PreparedGarment>) -> Self {
        GarmentBundle {
            of: GarmentOf(body),
            model: GarmentModel(garment),
            vertices: GarmentVertices::default(),
            mesh: GarmentMesh::default(),
            fault: GarmentFault::default(),
        }
    }
}

/// The body's mesh for rendering and export: its triangles without the skin its garments hide
/// (their outfits' `delete_verts`), refreshed when garments come or go.
#[derive(Component, Debug, Clone, Default)]
pub struct BodyMesh {
    /// Visible body triangles (indices into the body mesh).
    pub visible_triangles: Arc<Vec<[u32; 3]>>,
    /// Body-mesh vertices hidden.
    pub hidden_vertices: usize,
}

/// The posed body as a collider, rebuilt every frame (none before the first posed frame).
#[derive(Component, Debug, Clone, Default)]
pub struct BodyCollider(pub Option<Arc<MeshCollider>>);
