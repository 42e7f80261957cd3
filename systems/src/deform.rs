//! Stage AnimNetDecode: the frame-level garment deformer. The system gathers every garment of
//! the frame, calls the deformer once (so a network can batch them into one forward pass) and
//! writes the vertices back. Two deformers: skinned (the game-engine default and fidelity
//! baseline) and simulated (XPBD, the physics baseline).

use crate::resources::{BodyModelResource, RuntimeConfig};
use crate::{BodyMapsState, BodyShape, CurrentPose, PosedBodyState};
use crate::{GarmentFault, GarmentLayer, GarmentModel, GarmentOf, GarmentVertices, RuntimeFault};
use bevy_ecs::prelude::*;
use bevy_tasks::{ComputeTaskPool, ParallelSlice, ParallelSliceMut};
use deepcloth::body::{BodyModel, PosedBody, ShapedBody};
use deepcloth::garment::GarmentMapPlan;
use deepcloth::garment::PreparedGarment;
use deepcloth::rig::Pose;
use deepcloth::sim::{Collisions, DriveParams, GarmentSim, GarmentStepper};
use deepcloth::uv::BodyMaps;
use glam::Vec3;
use std::collections::HashMap;

/// One garment of the frame, as a deformer sees it.
#[derive(Clone, Copy)]
pub struct DeformInput<'a> {
    /// The garment entity (a stateful deformer keys its state by it).
    pub entity: Entity,
    /// Its body's entity (garments of one body share its posing and collider).
    pub body_entity: Entity,
    /// The garment.
    pub garment: &'a PreparedGarment,
    /// Its body's shape.
    pub body: &'a ShapedBody,
    /// Its body this frame (posed skeleton, vertices, root frame).
    pub posed: &'a PosedBody,
    /// The body model.
    pub model: &'a BodyModel,
    /// Its body's maps this frame (normals and positions, root frame).
    pub maps: &'a BodyMaps,
    /// The garment's map plan on the body chart, when it has one (body-UV garments).
    pub plan: Option<&'a GarmentMapPlan>,
    /// Seconds since the previous frame.
    pub dt: f32,
}

impl DeformInput<'_> {
    pub(crate) fn skeleton(&self) -> &deepcloth::rig::PosedSkeleton {
        &self.posed.skeleton
    }
}

/// A garment's vertices this frame, or why it could not be deformed.
pub type DeformResult = Result<Vec<Vec3>, RuntimeFault>;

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

    /// Seconds each frame spent in each of its phases, by phase name, for benchmarks (none
    /// for a deformer without phases).
    fn phases(&self) -> Vec<(&'static str, Vec<f64>)> {
        Vec::new()
    }
}

/// Maps `f` over the frame's garments on bevy's compute pool (one task a chunk of garments).
pub(crate) fn par_garments<T: Send + 'static>(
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

/// `f` on every item, in parallel on the compute pool; the results in the items' order.
pub(crate) fn par_map_mut<T: Send, U: Send + 'static>(
    mut items: &mut [T],
    f: impl Fn(&mut T) -> U + Send + Sync,
) -> Vec<U> {
    let pool = ComputeTaskPool::get_or_init(Default::default);
    let chunk = items.len().div_ceil(pool.thread_num().max(1) * 4).max(1);
    items
        .par_chunk_map_mut(pool, chunk, |_, c| c.iter_mut().map(&f).collect::<Vec<_>>())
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
/// in the rest pose and blends to its body's current pose; then every frame replays the body's
/// motion since the previous frame in 1/120 s steps (poses interpolated) of 6 substeps each, as
/// the dataset does. Bodies run in parallel on bevy's compute pool, a body's garments one after
/// another against the body posed once a step.
#[derive(Debug)]
pub struct SimulatedDeformer {
    /// Simulation settings (the dataset's by default).
    pub params: DriveParams,
    /// Whether a body's garments share one task (and the body's posing and collider):
    /// `None` (the default) when the frame has at least as many bodies as the pool has
    /// threads, `Some` to force it either way. The output is the same.
    pub share_bodies: Option<bool>,
    sims: HashMap<Entity, SimState>,
}

impl Default for SimulatedDeformer {
    fn default() -> Self {
        Self::new()
    }
}

impl SimulatedDeformer {
    /// A simulated deformer with the dataset's settings, each garment's solve serial (the
    /// default: the deformer runs garments in parallel on bevy's pool).
    pub fn new() -> Self {
        SimulatedDeformer {
            params: DriveParams::default(),
            share_bodies: None,
            sims: HashMap::new(),
        }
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

/// A garment's simulation and the pose of its body on the previous frame.
#[derive(Debug)]
struct SimState {
    sim: GarmentSim,
    previous: Pose,
}

/// A simulated garment after a frame: its state (none once it failed) and its vertices.
type SimOutcome = (Option<SimState>, DeformResult);

/// One runtime frame of one body's simulated garments (every input of `garments` belongs to
/// that body), through the core's [`GarmentStepper`]: a new garment settles at the body's
/// current pose; then the body's motion since the previous frame is replayed in source-rate
/// steps. Garments at the same pose last frame (all but one that just settled) step together,
/// sharing each step's posed body and collider; a garment that diverges is faulted alone.
fn sim_body_frame(
    garments: &[&DeformInput<'_>],
    states: Vec<Option<SimState>>,
    params: &DriveParams,
) -> Vec<SimOutcome> {
    let first = garments[0];
    let (model, body) = (first.model, first.body);
    let current = body.skeleton.pose_of(first.skeleton());
    let mut out: Vec<Option<SimOutcome>> = (0..garments.len()).map(|_| None).collect();
    // (pose the garments are at, their indices and simulations)
    let mut groups: Vec<(Pose, Vec<usize>, Vec<GarmentSim>)> = Vec::new();
    for (i, (f, state)) in garments.iter().zip(states).enumerate() {
        let state = match state {
            Some(s) => Ok(s),
            None => {
                let mut new =
                    GarmentStepper::new(vec![f.garment], params, Collisions::Body, model, body);
                new.settle(model, body, &current, params.max_step_s)
                    .and_then(|()| new.into_sims().remove(0))
                    .map(|sim| SimState {
                        sim,
                        previous: current.clone(),
                    })
            }
        };
        match state {
            Err(e) => out[i] = Some((None, Err(e.into()))),
            Ok(s) => match groups.iter_mut().find(|(p, _, _)| *p == s.previous) {
                Some((_, idx, sims)) => {
                    idx.push(i);
                    sims.push(s.sim);
                }
                None => groups.push((s.previous, vec![i], vec![s.sim])),
            },
        }
    }
    for (previous, idx, sims) in groups {
        let preps = idx.iter().map(|&i| garments[i].garment).collect();
        let mut stepper = GarmentStepper::resume(preps, sims, previous);
        match stepper.replay_to(model, body, &current, first.posed, first.dt) {
            Ok(step) => {
                // A garment the step left far inside the body is faulted alone; its next
                // frame settles it afresh.
                let measures = stepper.measure_each(&step, None);
                for ((&i, sim), measure) in idx.iter().zip(stepper.into_sims()).zip(measures) {
                    out[i] = Some(match sim.and_then(|sim| measure.map(|_| sim)) {
                        Ok(sim) => {
                            let verts = step.to_world(sim.positions());
                            let state = SimState {
                                sim,
                                previous: current.clone(),
                            };
                            (Some(state), Ok(verts))
                        }
                        Err(e) => (None, Err(e.into())),
                    });
                }
            }
            Err(e) => {
                for &i in &idx {
                    out[i] = Some((None, Err(e.clone().into())));
                }
            }
        }
    }
    out.into_iter()
        .map(|o| o.expect("every garment has an outcome"))
        .collect()
}

impl GarmentDeformer for SimulatedDeformer {
    fn deform(&mut self, frame: &[DeformInput<'_>]) -> Vec<DeformResult> {
        let params = self.params;
        let pool = ComputeTaskPool::get_or_init(Default::default);
        // One task a body, its garments in frame order; bodies in order of first appearance.
        let mut bodies: Vec<(Entity, Vec<usize>)> = Vec::new();
        for (i, f) in frame.iter().enumerate() {
            match bodies.iter_mut().find(|(b, _)| *b == f.body_entity) {
                Some((_, members)) => members.push(i),
                None => bodies.push((f.body_entity, vec![i])),
            }
        }
        // With fewer bodies than threads a task a garment keeps the threads busy, which pays
        // more than sharing the body (1 character of 2 garments on 2 threads: 18 garment-frames/s
        // a garment a task, 10 a body a task; 16 characters: 15 and 17). Same output either way.
        if !self
            .share_bodies
            .unwrap_or(bodies.len() >= pool.thread_num())
        {
            bodies = (0..frame.len())
                .map(|i| (frame[i].body_entity, vec![i]))
                .collect();
        }
        let work: Vec<(Vec<usize>, Vec<Option<SimState>>)> = bodies
            .into_iter()
            .map(|(_, members)| {
                let states = members
                    .iter()
                    .map(|&i| self.sims.remove(&frame[i].entity))
                    .collect();
                (members, states)
            })
            .collect();
        let results: Vec<(Vec<usize>, Vec<SimOutcome>)> = pool.scope(|s| {
            for (members, states) in work {
                s.spawn(async move {
                    let inputs: Vec<&DeformInput<'_>> =
                        members.iter().map(|&i| &frame[i]).collect();
                    let out = sim_body_frame(&inputs, states, &params);
                    (members, out)
                });
            }
        });
        let mut out: Vec<DeformResult> = (0..frame.len()).map(|_| Ok(Vec::new())).collect();
        for (members, garments) in results {
            for (i, (sim, r)) in members.into_iter().zip(garments) {
                if let Some(sim) = sim {
                    self.sims.insert(frame[i].entity, sim);
                }
                out[i] = r;
            }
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
        ActiveDeformer::skinned()
    }
}

impl ActiveDeformer {
    /// Skinning through the binding.
    pub fn skinned() -> Self {
        ActiveDeformer(Box::new(SkinnedDeformer))
    }

    /// The XPBD simulator with the dataset's settings.
    pub fn simulated() -> Self {
        ActiveDeformer(Box::new(SimulatedDeformer::new()))
    }
}

/// What [`deform_garments`] reads and writes of a garment.
type DeformedGarment = (
    Entity,
    &'static GarmentOf,
    &'static GarmentModel,
    Option<&'static GarmentLayer>,
    &'static mut GarmentVertices,
    &'static mut GarmentFault,
);

/// Gathers every garment of the frame whose body is posed and not faulted, calls the deformer
/// once, writes the vertices back (a garment the deformer fails keeps its last vertices and
/// carries a [`GarmentFault`]). A garment whose model was removed or replaced (a style decoded
/// again) is forgotten first: the deformer's state for it belongs to the old mesh.
pub fn deform_garments(
    mut deformer: ResMut<ActiveDeformer>,
    model: Res<BodyModelResource>,
    config: Res<RuntimeConfig>,
    mut removed: RemovedComponents<GarmentModel>,
    replaced: Query<Entity, Changed<GarmentModel>>,
    bodies: Query<(&BodyShape, &PosedBodyState, &CurrentPose, &BodyMapsState)>,
    mut garments: Query<DeformedGarment>,
) {
    for e in removed.read().chain(replaced.iter()) {
        deformer.0.forget(e);
    }
    let dt = config.frame_seconds() as f32;
    let runtime_res = config.map_resolution.texels();
    let mut order = Vec::new();
    let mut inputs = Vec::new();
    let mut refused = Vec::new();
    for (e, owner, garment, layer, _, _) in garments.iter() {
        if let Some(plan) = layer.map(|l| l.plan.res).filter(|&r| r != runtime_res) {
            refused.push((e, plan));
            continue;
        }
        let Ok((shape, posed, current, maps)) = bodies.get(owner.0) else {
            continue;
        };
        let (Some(posed), None) = (&posed.0, &current.fault) else {
            continue;
        };
        order.push(e);
        inputs.push(DeformInput {
            entity: e,
            body_entity: owner.0,
            garment: &garment.0,
            body: &shape.0,
            posed,
            model: &model.model,
            maps: &maps.0,
            plan: layer.map(|l| &*l.plan),
            dt,
        });
    }
    let out = deformer.0.deform(&inputs);
    drop(inputs);
    for (e, plan) in refused {
        if let Ok((.., mut fault)) = garments.get_mut(e) {
            fault.0 = Some(RuntimeFault::Resolution {
                plan,
                runtime: runtime_res,
            });
        }
    }
    for (e, result) in order.into_iter().zip(out) {
        if let Ok((_, _, _, _, mut v, mut fault)) = garments.get_mut(e) {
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
