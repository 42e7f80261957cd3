//! Stage AnimNetDecode: the frame-level garment deformer. The system gathers every garment of
//! the frame, calls the deformer once (so a network can batch them into one forward pass) and
//! writes the vertices back. Two deformers: skinned (the game-engine default and fidelity
//! baseline) and simulated (XPBD, the physics baseline).

use crate::components::{BodyShape, CurrentPose, PosedBodyState};
use crate::garment_stages::{GarmentFault, GarmentModel, GarmentOf, GarmentVertices};
use crate::plugin::{BodyModelResource, RuntimeConfig};
use bevy_ecs::prelude::*;
use bevy_tasks::{ComputeTaskPool, ParallelSlice};
use deepcloth::body::{BodyModel, PosedBody, ShapedBody};
use deepcloth::garment::library::PreparedGarment;
use deepcloth::sim::drive::DriveParams;
use deepcloth::sim::garment_sim::{GarmentSim, root_frame_inputs_posed};
use glam::Vec3;
use std::collections::HashMap;

/// One garment of the frame, as a deformer sees it.
pub struct DeformInput<'a> {
    /// The garment entity (a stateful deformer keys its state by it).
    pub entity: Entity,
    /// The garment.
    pub garment: &'a PreparedGarment,
    /// Its body's shape.
    pub body: &'a ShapedBody,
    /// Its body this frame (posed skeleton, vertices, root frame).
    pub posed: &'a PosedBody,
    /// The body model.
    pub model: &'a BodyModel,
    /// Seconds since the previous frame.
    pub dt: f32,
}

impl DeformInput<'_> {
    fn skeleton(&self) -> &deepcloth::body::PosedSkeleton {
        self.posed
            .skeleton
            .as_ref()
            .expect("deform_garments only passes posed bodies")
    }
}

/// A garment's vertices this frame, or why it could not be deformed.
pub type DeformResult = Result<Vec<Vec3>, String>;

/// Deforms all garments of a frame at once.
pub trait GarmentDeformer: Send + Sync {
    /// One vertex list (world frame) a garment, in the order of `frame`, or why that garment
    /// could not be deformed this frame (it keeps its last vertices and is flagged).
    fn deform(&mut self, frame: &[DeformInput<'_>]) -> Vec<DeformResult>;

    /// Drops any state kept for a garment that no longer exists.
    fn forget(&mut self, _garment: Entity) {}

    /// A short name for reports (`skin`, `sim`, `animnet`).
    fn name(&self) -> &'static str;

    /// Garments it keeps state for (none for a stateless deformer).
    fn states(&self) -> usize {
        0
    }
}

/// Maps `f` over the frame's garments on bevy's compute pool (one task a chunk of garments).
fn par_garments<T: Send + 'static>(
    frame: &[DeformInput<'_>],
    f: impl Fn(&DeformInput<'_>) -> T + Send + Sync,
) -> Vec<T> {
    let pool = ComputeTaskPool::get_or_init(Default::default);
    let chunk = frame.len().div_ceil(pool.thread_num().max(1) * 4).max(1);
    frame
        .par_chunk_map(pool, chunk, |_, c| c.iter().map(&f).collect::<Vec<_>>())
        .into_iter()
        .flatten()
        .collect()
}

/// Linear blend skinning through each garment's body binding.
#[derive(Debug, Clone, Copy, Default)]
pub struct SkinnedDeformer;

impl GarmentDeformer for SkinnedDeformer {
    fn deform(&mut self, frame: &[DeformInput<'_>]) -> Vec<DeformResult> {
        par_garments(frame, |f| Ok(f.garment.skinned(f.body, f.skeleton())))
    }

    fn name(&self) -> &'static str {
        "skin"
    }
}

/// The XPBD simulator stepping each garment with the dataset's settings: a new garment drapes
/// in the rest pose and blends to its body's current pose, then every frame is one step of the
/// frame's length whose substeps keep the dataset's substep length (6 a 1/120 s source frame).
#[derive(Debug, Default)]
pub struct SimulatedDeformer {
    /// Simulation settings (the dataset's by default).
    pub params: DriveParams,
    sims: HashMap<Entity, GarmentSim>,
}

/// The dataset's source frame length (CMU at 120 fps), which fixes the substep length.
const SOURCE_FRAME_S: f32 = 1.0 / 120.0;

impl SimulatedDeformer {
    /// A simulated deformer with the dataset's settings.
    pub fn new() -> Self {
        Self::default()
    }

    /// Garments with a simulation state.
    pub fn len(&self) -> usize {
        self.sims.len()
    }

    /// True when no garment is being simulated.
    pub fn is_empty(&self) -> bool {
        self.sims.is_empty()
    }
}

fn sim_frame(
    f: &DeformInput<'_>,
    sim: Option<GarmentSim>,
    params: &DriveParams,
) -> (Option<GarmentSim>, DeformResult) {
    let mut sim = match sim {
        Some(s) => s,
        None => {
            let mut s = GarmentSim::new(f.garment, params);
            let pose = deepcloth::motion::Pose {
                root_translation: Vec3::ZERO,
                rotations: f.skeleton().rotations.clone(),
            };
            // The first pose's local rotations, from the posed world rotations.
            let local = local_pose(f.body, f.skeleton(), pose);
            if let Err(e) = s.settle(f.garment, f.model, f.body, &local, SOURCE_FRAME_S) {
                return (None, Err(e.to_string()));
            }
            s
        }
    };
    let (collider, targets, rf) = root_frame_inputs_posed(f.garment, f.model, f.body, f.posed);
    let substeps = ((f.dt / SOURCE_FRAME_S).round().max(1.0) as usize) * params.cloth.substeps;
    match sim.step_with(f.dt, substeps, &collider, &targets) {
        Ok(()) => {
            let out = sim
                .positions()
                .iter()
                .map(|p| rf.point_to_world(*p))
                .collect();
            (Some(sim), Ok(out))
        }
        Err(e) => (None, Err(e.to_string())),
    }
}

/// Local (parent-relative) rotations of a posed skeleton, without root translation: the pose
/// the simulation blends to from the rest pose when a garment appears.
fn local_pose(
    body: &ShapedBody,
    posed: &deepcloth::body::PosedSkeleton,
    mut pose: deepcloth::motion::Pose,
) -> deepcloth::motion::Pose {
    for (b, parent) in body.skeleton.parents.iter().enumerate() {
        pose.rotations[b] = match parent {
            Some(p) => (posed.rotations[*p].inverse() * posed.rotations[b]).normalize(),
            None => posed.rotations[b],
        };
    }
    pose
}

impl GarmentDeformer for SimulatedDeformer {
    fn deform(&mut self, frame: &[DeformInput<'_>]) -> Vec<DeformResult> {
        let params = self.params;
        let states: Vec<Option<GarmentSim>> =
            frame.iter().map(|f| self.sims.remove(&f.entity)).collect();
        let work: Vec<(usize, Option<GarmentSim>)> = states.into_iter().enumerate().collect();
        let pool = ComputeTaskPool::get_or_init(Default::default);
        let results: Vec<(usize, Option<GarmentSim>, DeformResult)> = pool.scope(|s| {
            for (i, state) in work {
                let f = &frame[i];
                s.spawn(async move {
                    let (sim, out) = sim_frame(f, state, &params);
                    (i, sim, out)
                });
            }
        });
        let mut out: Vec<DeformResult> = (0..frame.len()).map(|_| Ok(Vec::new())).collect();
        for (i, sim, r) in results {
            if let Some(sim) = sim {
                self.sims.insert(frame[i].entity, sim);
            }
            out[i] = r;
        }
        out
    }

    fn forget(&mut self, garment: Entity) {
        self.sims.remove(&garment);
    }

    fn states(&self) -> usize {
        self.sims.len()
    }

    fn name(&self) -> &'static str {
        "sim"
    }
}

/// The deformer the AnimNetDecode stage uses. Default: [`SkinnedDeformer`].
#[derive(Resource)]
pub struct ActiveDeformer(pub Box<dyn GarmentDeformer>);

impl Default for ActiveDeformer {
    fn default() -> Self {
        ActiveDeformer(Box::new(SkinnedDeformer))
    }
}

/// Gathers every garment of the frame whose body is posed and not faulted, calls the deformer
/// once, writes the vertices back (a garment the deformer fails keeps its last vertices and
/// carries a [`GarmentFault`]).
pub fn deform_garments(
    mut deformer: ResMut<ActiveDeformer>,
    model: Res<BodyModelResource>,
    config: Res<RuntimeConfig>,
    mut removed: RemovedComponents<GarmentModel>,
    bodies: Query<(&BodyShape, &PosedBodyState, &CurrentPose)>,
    mut garments: Query<(
        Entity,
        &GarmentOf,
        &GarmentModel,
        &mut GarmentVertices,
        &mut GarmentFault,
    )>,
) {
    for e in removed.read() {
        deformer.0.forget(e);
    }
    let dt = (1.0 / config.frame_rate) as f32;
    let mut order = Vec::new();
    let mut inputs = Vec::new();
    for (e, owner, garment, _, _) in garments.iter() {
        let Ok((shape, posed, current)) = bodies.get(owner.0) else {
            continue;
        };
        if posed.0.skeleton.is_none() || current.fault.is_some() {
            continue;
        }
        order.push(e);
        inputs.push(DeformInput {
            entity: e,
            garment: &garment.0,
            body: &shape.0,
            posed: &posed.0,
            model: &model.model,
            dt,
        });
    }
    let out = deformer.0.deform(&inputs);
    drop(inputs);
    for (e, result) in order.into_iter().zip(out) {
        if let Ok((_, _, _, mut v, mut fault)) = garments.get_mut(e) {
            match result {
                Ok(verts) => {
                    v.0 = verts;
                    fault.0 = None;
                }
                Err(why) => fault.0 = Some(why),
            }
        }
    }
}
