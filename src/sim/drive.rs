//! Driving a garment simulation with a body in motion: fit and push out (done by the garment
//! preparation), drape in the rest pose, blend from the rest pose to the first frame, then
//! follow the clip. Waistbands, collars and shoulder straps are attached to their skinned
//! positions, and every other vertex hangs from its nearest attachment by a long-range limit.

use crate::body::{BodyModel, MeshId, RootFrame, ShapedBody, SkinningMethod};
use crate::garment::GarmentKind;
use crate::garment::library::PreparedGarment;
use crate::motion::{Pose, RetargetedClip};
use crate::sim::{Attachment, Cloth, ClothParams, LongRange, MeshCollider};
use crate::{Error, Result};
use glam::Vec3;

/// Settings of a garment simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveParams {
    /// Cloth settings. Default: 6 substeps a source frame, damping 1/s, 3 mm thickness.
    pub cloth: ClothParams,
    /// Area density, kg/m². Default: `0.15`.
    pub density: f32,
    /// Stretch compliance. Default: `1e-7`.
    pub stretch_compliance: f32,
    /// Bending stiffness of the fabric, N·m. Default: `1e-4`.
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
                damping: 1.0,
                thickness: 0.003,
                friction: 0.5,
                ..Default::default()
            },
            density: 0.15,
            stretch_compliance: 1e-7,
            bend_stiffness: 1e-4,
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
    /// Fraction of garment vertices inside the body.
    pub penetration: f32,
    /// Mean relative edge stretch, |l − l0| / l0.
    pub stretch: f32,
    /// Mean distance from the linear-blend-skinned garment (through its binding) to the
    /// simulated one, metres: the fidelity of the game-engine baseline.
    pub skinned_error: f32,
}

/// Vertices attached to their skinned positions: the top band of a lower garment (waistband),
/// the top band of a top or jumpsuit (collar and shoulders); 4 cm bands.
fn attached_vertices(kind: GarmentKind, rest: &[Vec3]) -> Vec<u32> {
    let top = rest.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    let band = match kind {
        GarmentKind::Lower | GarmentKind::Skirt => 0.03,
        GarmentKind::Upper | GarmentKind::Jumpsuit => 0.05,
    };
    (0..rest.len() as u32)
        .filter(|&v| rest[v as usize].y > top - band)
        .collect()
}

fn measure(cloth: &Cloth, collider: &MeshCollider, rest_len: &[f32]) -> (f32, f32) {
    let inside = cloth
        .x
        .iter()
        .filter(|p| collider.signed_distance(**p).0 < 0.0)
        .count();
    let stretch: f32 = cloth
        .distances
        .iter()
        .zip(rest_len)
        .map(|(d, l0)| {
            (cloth.x[d.a as usize].distance(cloth.x[d.b as usize]) - l0).abs() / l0.max(1e-9)
        })
        .sum::<f32>()
        / rest_len.len().max(1) as f32;
    (inside as f32 / cloth.x.len().max(1) as f32, stretch)
}

/// A particle faster than this means the simulation has become unstable.
pub const MAX_SPEED_M_S: f32 = 50.0;
/// A joint moving further than this between two source frames is a broken pose stream.
pub const MAX_JOINT_JUMP_M: f32 = 0.5;

/// Refuses a pose stream whose joints jump between consecutive frames (a metre in 1/120 s is
/// not motion capture, it is a cut or a glitch).
fn check_continuity(body: &ShapedBody, a: &Pose, b: &Pose, frame: usize) -> Result<()> {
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
    let tris = &prep.garment.triangles;
    let mut cloth = Cloth::from_mesh(
        &prep.rest,
        tris,
        params.density,
        params.stretch_compliance,
        params.bend_stiffness,
    );
    let rest_len: Vec<f32> = cloth.distances.iter().map(|d| d.rest).collect();
    let attached = attached_vertices(prep.garment.kind, &prep.rest);
    for &v in &attached {
        cloth.attachments.push(Attachment {
            v,
            target: prep.rest[v as usize],
            compliance: 1e-7,
        });
    }
    // Every free vertex hangs from its nearest attachment, at most 10 % past its rest distance.
    if !attached.is_empty() {
        for v in 0..prep.rest.len() as u32 {
            let (k, d) = attached
                .iter()
                .enumerate()
                .map(|(k, &a)| (k, prep.rest[a as usize].distance(prep.rest[v as usize])))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("attachments exist");
            if d > 0.0 {
                cloth.long_range.push(LongRange {
                    v,
                    anchor: k as u32,
                    max: d * 1.1,
                });
            }
        }
    }
    let body_tris = &model.mesh(MeshId::Body).triangles;
    let rest_pose = Pose::rest(body.skeleton.len());
    let dt_src = clip.frame_time;
    // The cloth lives in the character's root frame (root translation and heading removed), so
    // locomotion does not fling it: only the body's motion relative to its root drives it.
    let step = |cloth: &mut Cloth, pose: &Pose| -> Result<(MeshCollider, RootFrame)> {
        let posed = body.pose(pose, SkinningMethod::Linear)?;
        let rf = posed.root.expect("a posed body has its root frame");
        let local: Vec<Vec3> = posed
            .mesh_positions(model, MeshId::Body)
            .iter()
            .map(|p| rf.point_to_root(*p))
            .collect();
        let collider = MeshCollider::new(&local, body_tris);
        let targets = prep.skinned(body, &body.skeleton.forward(pose));
        for a in cloth.attachments.iter_mut() {
            a.target = rf.point_to_root(targets[a.v as usize]);
        }
        cloth.step(dt_src, &params.cloth, &[&collider]);
        let fastest = cloth.v.iter().map(|v| v.length()).fold(0.0f32, f32::max);
        if !fastest.is_finite() || cloth.x.iter().any(|p| !p.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "simulation of {} diverged (NaN)",
                prep.garment.name
            )));
        }
        if fastest > MAX_SPEED_M_S {
            return Err(Error::InvalidArgument(format!(
                "simulation of {} is unstable: a particle moves at {fastest:.0} m/s",
                prep.garment.name
            )));
        }
        Ok((collider, rf))
    };
    for _ in 0..(params.drape_s / dt_src).ceil() as usize {
        step(&mut cloth, &rest_pose)?;
    }
    let blend = (params.blend_s / dt_src).ceil() as usize;
    for k in 0..blend {
        step(
            &mut cloth,
            &rest_pose.interpolate(&clip.poses[0], (k + 1) as f32 / blend as f32),
        )?;
    }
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
            collider = Some(step(&mut cloth, &clip.poses[src]).map_err(|e| match e {
                Error::InvalidArgument(m) => Error::InvalidPose {
                    frame: Some(frame),
                    message: m,
                },
                other => other,
            })?);
            src += 1;
        }
        let (collider, rf) = collider.expect("at least one step");
        let (penetration, stretch) = measure(&cloth, &collider, &rest_len);
        let garment: Vec<Vec3> = cloth.x.iter().map(|p| rf.point_to_world(*p)).collect();
        let pose = clip.poses[src - 1].clone();
        let lbs = prep.skinned(body, &body.skeleton.forward(&pose));
        let skinned_error = lbs
            .iter()
            .zip(&garment)
            .map(|(a, b)| a.distance(*b))
            .sum::<f32>()
            / garment.len().max(1) as f32;
        out.push(SimFrame {
            garment,
            pose,
            penetration,
            stretch,
            skinned_error,
        });
    }
    Ok(out)
}
