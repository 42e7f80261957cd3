//! Driving a garment simulation with a body in motion: fit and push out (done by the garment
//! preparation), drape in the rest pose, blend from the rest pose to the first frame, then
//! follow the clip. Waistbands, collars and shoulder straps are attached to their skinned
//! positions, and every other vertex hangs from its nearest attachment by a long-range limit.

use crate::body::{BodyModel, RootFrame, ShapedBody};
use crate::garment::library::PreparedGarment;
use crate::motion::{Pose, RetargetedClip};
use crate::sim::garment_sim::{ClothMeasure, GarmentSim, root_frame_inputs};
use crate::sim::{ClothParams, MeshCollider};
use crate::{Error, Result};
use glam::Vec3;

/// Settings of a garment simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveParams {
    /// Cloth settings. Default: 6 substeps a source frame, 4 constraint iterations a substep,
    /// damping 1/s, 2 mm thickness, friction 0.2 (cloth on skin).
    pub cloth: ClothParams,
    /// Area density, kg/m². Default: `0.15`.
    pub density: f32,
    /// Stretch compliance. Default: `1e-7`.
    pub stretch_compliance: f32,
    /// Bending stiffness of the fabric, N·m. Default: `1e-5` (cotton jersey; KES bending
    /// rigidities of shirting and knits are 1e-6 to 1e-5 N·m).
    pub bend_stiffness: f32,
    /// Seconds of draping in the rest pose. Default: `0.5`.
    pub drape_s: f32,
    /// Seconds of blending from the rest pose to the first frame. Default: `0.5`.
    pub blend_s: f32,
    /// Output frames per second. Default: `30.0`.
    pub output_fps: f32,
}

impl Default for DriveParams {
    fn default() -> Self {
        DriveParams {
            cloth: ClothParams {
                substeps: 6,
                iterations: 4,
                damping: 1.0,
                thickness: 0.002,
                friction: 0.2,
                ..Default::default()
            },
            density: 0.15,
            stretch_compliance: 1e-7,
            bend_stiffness: 1e-5,
            drape_s: 0.5,
            blend_s: 0.5,
            output_fps: 30.0,
        }
    }
}

/// One output frame of a garment simulation.
#[derive(Debug, Clone)]
pub struct SimFrame {
    /// Garment vertices, world frame (simulated in the root frame).
    pub garment: Vec<Vec3>,
    /// The pose of this frame.
    pub pose: Pose,
    /// Penetration and stretch of this frame.
    pub measure: ClothMeasure,
    /// Mean distance from the linear-blend-skinned garment (through its binding) to the
    /// simulated one, metres: the fidelity of the game-engine baseline.
    pub skinned_error: f32,
}

/// A particle faster than this means the simulation has become unstable.
pub const MAX_SPEED_M_S: f32 = 50.0;
/// More than this fraction of a garment's vertices inside the body in an output frame means
/// the garment could not be kept out of it (a failed push-out, tunnelling): the sequence is
/// refused rather than stored.
pub const MAX_PENETRATION: f32 = 0.05;

/// Refuses a frame with more than [`MAX_PENETRATION`] of the garment inside the body.
pub(crate) fn check_penetration(garment: &str, penetration: f32, frame: usize) -> Result<()> {
    if penetration > MAX_PENETRATION {
        return Err(Error::InvalidPose {
            frame: Some(frame),
            message: format!(
                "{:.1} % of {garment} is inside the body (more than {:.0} %): it cannot be kept out",
                penetration * 100.0,
                MAX_PENETRATION * 100.0
            ),
        });
    }
    Ok(())
}

/// A joint moving further than this between two source frames is a broken pose stream.
pub const MAX_JOINT_JUMP_M: f32 = 0.5;

/// Refuses a pose stream whose joints jump between consecutive frames (a metre in 1/120 s is
/// not motion capture, it is a cut or a glitch).
pub(crate) fn check_continuity(body: &ShapedBody, a: &Pose, b: &Pose, frame: usize) -> Result<()> {
    let (pa, pb) = (body.skeleton.forward(a), body.skeleton.forward(b));
    let jump = pa
        .heads
        .iter()
        .zip(&pb.heads)
        .map(|(x, y)| x.distance(*y))
        .fold(0.0f32, f32::max);
    if jump > MAX_JOINT_JUMP_M {
        return Err(Error::InvalidPose {
            frame: Some(frame),
            message: format!("a joint jumps {jump:.2} m from the previous frame"),
        });
    }
    Ok(())
}

/// Simulates `prep` on `body` through the first `frames` output frames of `clip`. A pose
/// stream with a jump, or a simulation that diverges, is an error naming the source frame.
pub fn simulate_clip(
    prep: &PreparedGarment,
    model: &BodyModel,
    body: &ShapedBody,
    clip: &RetargetedClip,
    frames: usize,
    params: &DriveParams,
) -> Result<Vec<SimFrame>> {
    if clip.poses.is_empty() {
        return Err(Error::InvalidArgument("the clip has no frames".into()));
    }
    let mut sim = GarmentSim::new(prep, params);
    let dt_src = clip.frame_time;
    sim.settle(prep, model, body, &clip.poses[0], dt_src)?;
    let step = |sim: &mut GarmentSim, pose: &Pose| -> Result<(MeshCollider, RootFrame)> {
        let (collider, targets, rf) = root_frame_inputs(prep, model, body, pose)?;
        sim.step(dt_src, &collider, &targets)?;
        Ok((collider, rf))
    };
    let per_output = ((1.0 / params.output_fps) / dt_src).round().max(1.0) as usize;
    let mut out = Vec::new();
    let mut src = 0usize;
    while out.len() < frames && src < clip.poses.len() {
        let mut collider = None;
        for _ in 0..per_output {
            if src >= clip.poses.len() {
                break;
            }
            if src > 0 {
                check_continuity(body, &clip.poses[src - 1], &clip.poses[src], src)?;
            }
            let frame = src;
            collider = Some(step(&mut sim, &clip.poses[src]).map_err(|e| match e {
                Error::InvalidArgument(m) => Error::InvalidPose {
                    frame: Some(frame),
                    message: m,
                },
                other => other,
            })?);
            src += 1;
        }
        let (collider, rf) = collider.expect("at least one step");
        let measure = sim.measure(&collider);
        check_penetration(&prep.garment.name, measure.penetration, src - 1)?;
        let garment: Vec<Vec3> = sim
            .positions()
            .iter()
            .map(|p| rf.point_to_world(*p))
            .collect();
        let pose = clip.poses[src - 1].clone();
        let (_, skinned_error) =
            prep.skinned_baseline(body, &body.skeleton.forward(&pose), &garment);
        out.push(SimFrame {
            garment,
            pose,
            measure,
            skinned_error,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_with_too_much_of_the_garment_inside_is_refused_with_its_frame() {
        assert!(check_penetration("shirt", 0.01, 3).is_ok());
        match check_penetration("shirt", 0.2, 7) {
            Err(Error::InvalidPose {
                frame: Some(7),
                message,
            }) => assert!(
                message.contains("20.0 % of shirt is inside the body"),
                "{message}"
            ),
            other => panic!("{other:?}"),
        }
    }
}
