//! The rig below both the body and the motion: a skeleton, a pose on it (root translation and
//! parent-relative rotations) and forward kinematics. The body skins meshes with it; motion
//! retargets clips into poses of it.

mod pose;
mod skeleton;

pub use pose::Pose;
pub use skeleton::{PosedSkeleton, RootFrame, Skeleton, bone_frame, z_up_to_y_up};
