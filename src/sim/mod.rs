//! Cloth simulation by XPBD (Macklin, Müller, Chentanez 2016, "XPBD: Position-Based Simulation
//! of Compliant Constrained Dynamics"), with small substeps (Macklin et al. 2019): the ground
//! truth the networks learn from and the physics baseline they are measured against.

mod cloth;
mod collider;
pub mod coloring;
mod constraints;
pub mod drive;
pub mod garment_collider;
pub mod garment_sim;
pub mod layering;
pub mod outfit_sim;
pub mod resolve;

pub use cloth::{Cloth, ClothParams, energy};
pub use collider::{Collider, MeshCollider, SphereCollider};
pub use constraints::{Attachment, Dihedral, Distance, LongRange};
