//! Cloth simulation by XPBD (Macklin, Müller, Chentanez 2016, "XPBD: Position-Based Simulation
//! of Compliant Constrained Dynamics"), with small substeps (Macklin et al. 2019): the ground
//! truth the networks learn from and the physics baseline they are measured against.

mod cloth;
mod collider;
mod coloring;
mod constraints;
mod contact_side;
mod drive;
mod garment_collider;
mod garment_sim;
mod layering;
mod outfit_sim;
mod resolve;
mod stepper;

pub use cloth::{Cloth, ClothParams, energy};
pub use collider::{Collider, MeshCollider, SphereCollider};
pub use coloring::color_constraints;
pub use constraints::{Attachment, Dihedral, Distance, LongRange};
pub use contact_side::{SIDE_MAX_RETURN_M, SIDE_MEMORY_RANGE_M, SurfaceSide};
pub use drive::{SimFrame, simulate_clip};
pub use garment_collider::{GarmentSurfaceCollider, MAX_LAYER_DEPTH_M, outward_winding};
pub use garment_sim::{ClothMeasure, DriveParams, GarmentSim, MAX_SPEED_M_S, edge_stretch};
pub use layering::{DEFAULT_LAYER_GAP_M, LayerReport, LayeredGarment, resolve_layers};
pub use outfit_sim::{OutfitFrame, simulate_outfit};
pub use resolve::{
    BodyContact, DEFAULT_EPSILON_M, ResolveReport, resolve_body_collisions,
    resolve_body_collisions_into,
};
pub use stepper::{BodyStep, Collisions, GarmentStepper, MAX_JOINT_JUMP_M, MAX_PENETRATION};
