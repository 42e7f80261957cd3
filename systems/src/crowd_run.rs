//! Stepping a spawned crowd: frames, stage timings, penetration statistics, the output
//! checksum, and (for export) a record of every character's poses and garment meshes.

use crate::crowd::{CrowdEntities, checksum_hex, hash_frame};
use crate::stage_timing::StageTimings;
use crate::{BodyMesh, GarmentFault, GarmentMesh};
use crate::{CurrentPose, PosedBodyState};
use bevy_app::App;
use deepcloth::body::MeshId;
use deepcloth::rig::Pose;
use glam::Vec3;
use sha2::{Digest, Sha256};
use std::sync::Arc;

/// What a run measured (timed frames only: warm-up frames are left out).
#[derive(Debug, Clone, serde::Serialize)]
pub struct CrowdRunStats {
    /// Frames timed.
    pub frames: u64,
    /// Garments in the crowd.
    pub garments: usize,
    /// Mean milliseconds a frame: pose update, normal map, decode, collision, mesh rebuild.
    pub stage_ms: [f64; crate::stage_timing::STAGE_COUNT],
    /// Garment-frames a second over the timed frames (all five stages).
    pub garment_frames_per_s: f64,
    /// Mean fraction of garment vertices inside the body before collision resolve.
    pub penetration_before: f64,
    /// The same after.
    pub penetration_after: f64,
    /// Mean fraction of garment vertices collision resolve moved (inside or within ε).
    pub moved_by_collision: f64,
    /// Mean fraction of outer-garment vertices under an inner garment before the layer resolve.
    pub layer_penetration_before: f64,
    /// The same after.
    pub layer_penetration_after: f64,
    /// Garment-frames the deformer could not deform.
    pub faults: usize,
    /// The first few distinct reasons (`garment: why`).
    pub fault_reasons: Vec<String>,
    /// Checksum of the quantized final vertex buffers of every garment of every timed frame.
    pub output_checksum: String,
}

/// Everything needed to export the run: per character its poses, its visible skin and per
/// garment its meshes, one entry a frame; body vertices on the frames asked for.
#[derive(Debug, Clone, Default)]
pub struct CrowdRecord {
    /// Poses, `[character][frame]`.
    pub poses: Vec<Vec<Pose>>,
    /// Garment positions, `[character][garment][frame]`.
    pub garment_positions: Vec<Vec<Vec<Vec<Vec3>>>>,
    /// Garment normals, same layout.
    pub garment_normals: Vec<Vec<Vec<Vec<Vec3>>>>,
    /// Visible body triangles of each character (after the first frame).
    pub visible_triangles: Vec<Arc<Vec<[u32; 3]>>>,
    /// Posed body-mesh vertices `[frame in body_frames][character]`.
    pub body_positions: Vec<Vec<Vec<Vec3>>>,
    /// Which frames `body_positions` holds.
    pub body_frames: Vec<usize>,
}

/// Steps `app` `warmup` untimed frames, then `frames` timed ones; records into `record` if
/// given (body vertices on `body_frames`, counted from the first timed frame).
pub fn run_crowd(
    app: &mut App,
    crowd: &CrowdEntities,
    warmup: usize,
    frames: usize,
    mut record: Option<&mut CrowdRecord>,
    body_frames: &[usize],
    mut on_frame: impl FnMut(usize),
) -> CrowdRunStats {
    for _ in 0..warmup {
        app.update();
    }
    app.world_mut().resource_mut::<StageTimings>().reset();
    let mut hasher = Sha256::new();
    let n_chars = crowd.characters.len();
    if let Some(r) = record.as_deref_mut() {
        *r = CrowdRecord {
            poses: vec![Vec::new(); n_chars],
            garment_positions: crowd
                .characters
                .iter()
                .map(|(_, g)| vec![Vec::new(); g.len()])
                .collect(),
            garment_normals: crowd
                .characters
                .iter()
                .map(|(_, g)| vec![Vec::new(); g.len()])
                .collect(),
            body_frames: body_frames.to_vec(),
            ..Default::default()
        };
    }
    let garments: usize = crowd.characters.iter().map(|(_, g)| g.len()).sum();
    let (mut pen_b, mut pen_a, mut lay_b, mut lay_a, mut samples, mut faults) =
        (0f64, 0f64, 0f64, 0f64, 0usize, 0usize);
    let mut reasons = Vec::new();
    let mut moved = 0f64;
    for f in 0..frames {
        app.update();
        let world = app.world();
        hash_frame(world, crowd, &mut hasher);
        for (ci, (body, gs)) in crowd.characters.iter().enumerate() {
            for (gi, &g) in gs.iter().enumerate() {
                if let Some(why) = world.get::<GarmentFault>(g).and_then(|x| x.0.as_ref()) {
                    faults += 1;
                    let name = world
                        .get::<crate::GarmentModel>(g)
                        .map(|m| m.0.garment.name.clone())
                        .unwrap_or_default();
                    let reason = format!("character {ci} {name}: {why}");
                    if reasons.len() < 8 && !reasons.contains(&reason) {
                        reasons.push(reason);
                    }
                }
                if let Some(m) = world.get::<GarmentMesh>(g) {
                    pen_b += m.collisions.inside_before as f64;
                    pen_a += m.collisions.inside_after as f64;
                    moved += m.collisions.moved as f64 / m.positions.len().max(1) as f64;
                    lay_b += m.layers.inside_before as f64;
                    lay_a += m.layers.inside_after as f64;
                    samples += 1;
                    if let Some(r) = record.as_deref_mut() {
                        r.garment_positions[ci][gi].push(m.positions.clone());
                        r.garment_normals[ci][gi].push(m.normals.clone());
                    }
                }
            }
            if let Some(r) = record.as_deref_mut()
                && let Some(p) = world.get::<CurrentPose>(*body)
            {
                r.poses[ci].push(p.pose.clone());
            }
        }
        if let Some(r) = record.as_deref_mut() {
            if f == 0 {
                r.visible_triangles = crowd
                    .characters
                    .iter()
                    .map(|(b, _)| {
                        world
                            .get::<BodyMesh>(*b)
                            .map(|m| m.visible_triangles.clone())
                            .unwrap_or_default()
                    })
                    .collect();
            }
            if body_frames.contains(&f) {
                let model = &world
                    .resource::<crate::resources::BodyModelResource>()
                    .model;
                r.body_positions.push(
                    crowd
                        .characters
                        .iter()
                        .map(|(b, _)| {
                            world
                                .get::<PosedBodyState>(*b)
                                .and_then(|p| p.0.as_ref())
                                .map(|p| p.mesh_positions(model, MeshId::Body).to_vec())
                                .unwrap_or_default()
                        })
                        .collect(),
                );
            }
        }
        on_frame(f);
    }
    let t = app.world().resource::<StageTimings>();
    let total: f64 = t.seconds.iter().sum();
    let s = samples.max(1) as f64;
    CrowdRunStats {
        frames: t.frames,
        garments,
        stage_ms: t.mean_ms(),
        garment_frames_per_s: (garments * frames) as f64 / total.max(1e-12),
        penetration_before: pen_b / s,
        penetration_after: pen_a / s,
        moved_by_collision: moved / s,
        layer_penetration_before: lay_b / s,
        layer_penetration_after: lay_a / s,
        faults,
        fault_reasons: reasons,
        output_checksum: checksum_hex(hasher),
    }
}

/// Peak resident memory of this process so far (VmHWM), MiB; `None` where /proc is missing.
pub fn peak_rss_mb() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}
