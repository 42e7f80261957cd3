//! The neural deformer: AnimNet in the AnimNetDecode stage. It holds one model or several (one
//! for the body-UV kinds and one for skirts, say); each frame it gathers every garment a model
//! takes, builds one batch per model (the garment's rest map, cached per garment; its body's
//! normal map from NormalMapRender; the garment skinned through its binding as a map), runs one
//! forward pass per model, and writes vertices. A garment whose output is not finite is faulted
//! alone. Garments no model takes (or without a map plan at the models' resolution) are
//! skinned.
//!
//! The network's residual over the skinned map may be smoothed over frames
//! ([`smooth_residual`]): each garment keeps its last frame's residual.
//!
//! A model that reads the body's motion gets it from a short history of each body kept here
//! (its surface over the last few frames, by the frames' `dt`), as training gets it from the
//! stored poses before a frame. An autoregressive model (`previous`) reads each garment's own
//! raw residual of the frame before, kept here too (zeros on a garment's first frame).

use crate::RuntimeFault;
use crate::deform::{DeformInput, DeformResult, GarmentDeformer, par_garments, par_map_mut};
use bevy_ecs::entity::Entity;
use deepcloth::body::MeshId;
use deepcloth::dataset::{
    AnimInput, AnimLayout, FrameInputs, frame_inputs, masked_residual, predicted_offsets,
};
use deepcloth::garment::GarmentKind;
use deepcloth::garment::GarmentMapping;
use deepcloth::garment::{CylinderFrame, CylinderMapPlan};
use deepcloth::uv::{
    BodyHistory, BodyUvRaster, MapResolution, MaskEncoding, motion_lags_in_seconds,
    position_channels,
};
use deepcloth_nets::animnet_model::AnimModel;
use deepcloth_nets::residual_smoothing::{ResidualSmoothing, smooth_residual};
use std::collections::HashMap;
use std::sync::Arc;

/// What the deformer keeps of a garment: its rest map tensor and, for a skirt, its cylinder.
struct GarmentCache {
    rest: Arc<Vec<f32>>,
    cylinder: Option<(CylinderFrame, CylinderMapPlan)>,
    /// The network's residual over the skinned map last frame, smoothed.
    residual: Option<Vec<f32>>,
    /// The network's raw residual last frame in the map's region, for a model that reads it.
    previous: Option<Vec<f32>>,
    /// The map's region (`AnimLayout::region`), kept for a model that reads its previous
    /// frame, which masks each frame's residual by it.
    region: Option<Vec<f32>>,
}

/// What a garment's forward pass leaves for its next frame.
struct Kept {
    garment: Entity,
    /// The smoothed residual, when its kind smooths.
    smoothed: Option<Vec<f32>>,
    /// The raw residual, when its model reads it (`None` after a fault: it starts afresh).
    previous: Option<Vec<f32>>,
}

/// AnimNet behind the [`GarmentDeformer`] interface.
pub struct NeuralDeformer {
    models: Vec<(AnimModel, MaskEncoding, Option<GarmentKind>)>,
    garments: HashMap<Entity, GarmentCache>,
    /// Each body's clock and recent surface, when a model reads motion.
    history: HashMap<Entity, (f64, BodyHistory)>,
    /// Every lag a model reads motion maps at, frames at 30 fps, sorted: the maps are rendered
    /// once a body at all of them, and each model takes its own.
    motion_lag_frames: Vec<usize>,
    raster: Option<BodyUvRaster>,
    /// The share of a garment's last residual kept each frame, by garment kind (0: none).
    smooth: ResidualSmoothing,
    /// Seconds a frame: building the inputs, the forward passes, reading vertices back.
    phases: [Vec<f64>; 3],
}

impl std::fmt::Debug for NeuralDeformer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NeuralDeformer")
            .field("res", &self.res())
            .field("models", &self.models.len())
            .field("garments", &self.garments.len())
            .finish()
    }
}

impl NeuralDeformer {
    /// A deformer running `model`.
    pub fn new(model: AnimModel) -> deepcloth::Result<Self> {
        Self::with_models(vec![model])
    }

    /// A deformer running several models of one resolution; a garment goes to the first of its
    /// own kind, else to the first of every body-UV kind (`all`), whatever their order.
    pub fn with_models(models: Vec<AnimModel>) -> deepcloth::Result<Self> {
        let Some(first) = models.first() else {
            return Err(deepcloth::Error::InvalidArgument(
                "the neural deformer needs at least one AnimNet".into(),
            ));
        };
        let res = first.run.net.res;
        let mut out = Vec::with_capacity(models.len());
        for m in models {
            if m.run.net.recurrent > 0 {
                return Err(deepcloth::Error::InvalidArgument(
                    "a recurrent AnimNet (`train animnet --recurrent`) is not run by the runtime \
                     yet: it needs a state a garment; evaluate it with `eval animnet`"
                        .into(),
                ));
            }
            if m.run.net.res != res {
                return Err(deepcloth::Error::InvalidArgument(format!(
                    "AnimNet models of {}² and {res}² maps: the runtime renders one resolution",
                    m.run.net.res
                )));
            }
            let encoding = MaskEncoding::parse(&m.run.data.encoding, m.run.data.tau)?;
            let kind = m.run.data.garment_kind()?;
            out.push((m, encoding, kind));
        }
        let mut motion_lag_frames: Vec<usize> = out
            .iter()
            .filter(|(m, _, _)| m.run.net.motion)
            .flat_map(|(m, _, _)| m.run.net.motion_lag_frames.iter().copied())
            .collect();
        motion_lag_frames.sort_unstable();
        motion_lag_frames.dedup();
        Ok(NeuralDeformer {
            models: out,
            garments: HashMap::new(),
            history: HashMap::new(),
            motion_lag_frames,
            raster: None,
            smooth: ResidualSmoothing::uniform(0.0),
            phases: Default::default(),
        })
    }

    /// The deformer smoothing each garment's residual over frames, keeping the share `keep`
    /// of its kind of the last one ([`smooth_residual`]); each share must lie in [0, 1).
    pub fn with_smoothing(mut self, keep: ResidualSmoothing) -> deepcloth::Result<Self> {
        self.smooth = keep.checked()?;
        Ok(self)
    }

    /// Texels per side of the maps the models read: the runtime must render body maps at it.
    pub fn res(&self) -> usize {
        self.models[0].0.run.net.res
    }

    /// The model that takes this garment this frame, if one does.
    fn model_for(&self, f: &DeformInput<'_>) -> Option<usize> {
        let res = self.res();
        if f.maps.res != res || f.maps.normals.len() != res * res {
            return None;
        }
        let skirt = matches!(f.garment.mapping, GarmentMapping::Cylinder(_));
        if !skirt && f.plan.is_none_or(|p| p.res != res) {
            return None;
        }
        let kinds = self.models.iter().map(|m| m.2);
        pick_model(kinds, f.garment.garment.kind, skirt)
    }

    /// Caches what a garment's batches need, on first sight.
    fn cache(&mut self, f: &DeformInput<'_>, model: usize) {
        let res = self.res();
        let encoding = self.models[model].1;
        let previous = self.models[model].0.run.net.previous;
        self.garments.entry(f.entity).or_insert_with(|| {
            let cylinder = match f.garment.mapping {
                GarmentMapping::Cylinder(frame) => {
                    let r = MapResolution::from_texels(res).expect("the model's resolution");
                    let plan = CylinderMapPlan::new(
                        &frame,
                        &f.garment.rest,
                        &f.garment.garment.triangles,
                        r,
                    );
                    Some((frame, plan))
                }
                GarmentMapping::Body => None,
            };
            let layout = layout_of(f, &cylinder);
            GarmentCache {
                rest: Arc::new(layout.rest_tensor(f.garment, encoding).data),
                region: previous.then(|| layout.region()),
                cylinder,
                residual: None,
                previous: None,
            }
        });
    }

    /// Each body's motion maps this frame, after recording it in its history. Bodies not in
    /// this frame are forgotten.
    fn body_motion(&mut self, picked: &[DeformInput<'_>]) -> HashMap<Entity, Vec<f32>> {
        let Some(first) = picked.first() else {
            return HashMap::new();
        };
        let res = self.res();
        if self.raster.is_none() {
            let r = MapResolution::from_texels(res).expect("the model's resolution was checked");
            self.raster = Some(BodyUvRaster::new(first.model, r));
        }
        let raster = self.raster.as_ref().expect("made above");
        let lags_s = motion_lags_in_seconds(&self.motion_lag_frames);
        let longest = lags_s.last().copied().unwrap_or(0.0);
        let mut seen: HashMap<Entity, Vec<f32>> = HashMap::new();
        for f in picked {
            if seen.contains_key(&f.body_entity) {
                continue;
            }
            let (clock, history) = self
                .history
                .entry(f.body_entity)
                .or_insert_with(|| (0.0, BodyHistory::new(longest)));
            *clock += f.dt as f64;
            history.push(*clock, f.posed.mesh_positions(f.model, MeshId::Body));
            let heading = f.posed.root.heading;
            seen.insert(f.body_entity, history.motion(raster, heading, &lags_s));
        }
        self.history.retain(|b, _| seen.contains_key(b));
        seen
    }

    /// Runs model `m` on the garments `picked` (all of its kind), writing `out`; returns what
    /// each garment keeps for the next frame.
    fn run_model(
        &self,
        m: usize,
        picked: &[(usize, DeformInput<'_>)],
        motion: &HashMap<Entity, Vec<f32>>,
        out: &mut [Option<DeformResult>],
        timing: &mut [f64; 3],
    ) -> Vec<Kept> {
        let (model, _, _) = &self.models[m];
        let previous = model.run.net.previous;
        let t0 = std::time::Instant::now();
        let frames: Vec<DeformInput<'_>> = picked.iter().map(|(_, f)| *f).collect();
        let inputs: Vec<FrameInputs> = par_garments(&frames, |f| {
            let cache = &self.garments[&f.entity];
            let mut x = frame_inputs(
                f.model,
                f.body,
                f.posed,
                f.garment,
                layout_of(f, &cache.cylinder),
                &f.maps.normals,
            );
            if model.run.net.positions {
                x.body
                    .extend(position_channels(f.maps, f.posed.root.rest_root));
            }
            if model.run.net.motion
                && let Some(mo) = motion.get(&f.body_entity)
            {
                extend_with_lags(
                    &mut x.body,
                    mo,
                    &self.motion_lag_frames,
                    &model.run.net.motion_lag_frames,
                );
            }
            if previous {
                // The garment's own last residual, which is a map of the model's resolution.
                let n = x.skinned_map.len();
                match &cache.previous {
                    Some(p) if p.len() == n => x.body.extend_from_slice(p),
                    _ => x.body.resize(x.body.len() + n, 0.0),
                }
            }
            x
        });
        let batch: Vec<AnimInput<'_>> = frames
            .iter()
            .zip(&inputs)
            .map(|(f, x)| AnimInput {
                rest: &self.garments[&f.entity].rest,
                body: &x.body,
                skinned: &x.skinned_map,
            })
            .collect();
        let t1 = std::time::Instant::now();
        let preds = model.predict(&batch);
        let t2 = std::time::Instant::now();
        let mut kept = Vec::new();
        match preds {
            Ok(preds) => {
                let residual = model.run.net.residual;
                // Read back in parallel: each garment's map to vertices (and its smoothed
                // residual, to keep).
                let mut work: Vec<(&DeformInput<'_>, &FrameInputs, Vec<f32>)> = frames
                    .iter()
                    .zip(&inputs)
                    .zip(preds)
                    .map(|((f, x), p)| (f, x, p))
                    .collect();
                let results = par_map_mut(&mut work, |(f, x, pred)| {
                    let cache = &self.garments[&f.entity];
                    let mut keep = Kept {
                        garment: f.entity,
                        smoothed: None,
                        previous: None,
                    };
                    if !pred.iter().all(|v| v.is_finite()) {
                        return (Err(RuntimeFault::NotFinite { network: "AnimNet" }), keep);
                    }
                    let layout = layout_of(f, &cache.cylinder);
                    if let Some(region) = &cache.region {
                        // Before smoothing: the network reads back what it said, as in training.
                        keep.previous = Some(masked_residual(pred, &x.skinned_map, region));
                    }
                    let share = self.smooth.share(f.garment.garment.kind);
                    if share > 0.0 {
                        keep.smoothed = Some(smooth_residual(
                            pred,
                            &x.skinned_map,
                            cache.residual.as_deref(),
                            share,
                        ));
                    }
                    let values = predicted_offsets(f.garment, layout, pred, x, residual);
                    (Ok(layout.world(f.model, f.posed, f.garment, &values)), keep)
                });
                for ((i, _), (result, keep)) in picked.iter().zip(results) {
                    out[*i] = Some(result);
                    kept.push(keep);
                }
            }
            Err(e) => {
                for (i, f) in picked {
                    out[*i] = Some(Err(RuntimeFault::Network {
                        network: "AnimNet",
                        source: e.clone(),
                    }));
                    kept.push(Kept {
                        garment: f.entity,
                        smoothed: None,
                        previous: None,
                    });
                }
            }
        }
        timing[0] += (t1 - t0).as_secs_f64();
        timing[1] += (t2 - t1).as_secs_f64();
        timing[2] += t2.elapsed().as_secs_f64();
        kept
    }
}

/// The map layout of a garment: its cylinder when it has one, else its body-chart plan.
fn layout_of<'a>(
    f: &DeformInput<'a>,
    cylinder: &'a Option<(CylinderFrame, CylinderMapPlan)>,
) -> AnimLayout<'a> {
    match cylinder {
        Some((frame, plan)) => AnimLayout::Cylinder(frame, plan),
        None => AnimLayout::Body(
            f.plan
                .expect("body-UV garments the models take have a plan"),
        ),
    }
}

impl GarmentDeformer for NeuralDeformer {
    fn deform(&mut self, frame: &[DeformInput<'_>]) -> Vec<DeformResult> {
        let owner: Vec<Option<usize>> = frame.iter().map(|f| self.model_for(f)).collect();
        for (f, m) in frame.iter().zip(&owner) {
            if let Some(m) = m {
                self.cache(f, *m);
            }
        }
        let t0 = std::time::Instant::now();
        let taken: Vec<DeformInput<'_>> = frame
            .iter()
            .zip(&owner)
            .filter(|(_, m)| m.is_some())
            .map(|(f, _)| *f)
            .collect();
        let motion = if self.models.iter().any(|(m, _, _)| m.run.net.motion) {
            self.body_motion(&taken)
        } else {
            HashMap::new()
        };
        let mut timing = [t0.elapsed().as_secs_f64(), 0.0, 0.0];
        let mut out: Vec<Option<DeformResult>> = (0..frame.len()).map(|_| None).collect();
        for m in 0..self.models.len() {
            let picked: Vec<(usize, DeformInput<'_>)> = (0..frame.len())
                .filter(|&i| owner[i] == Some(m))
                .map(|i| (i, frame[i]))
                .collect();
            if !picked.is_empty() {
                for k in self.run_model(m, &picked, &motion, &mut out, &mut timing) {
                    if let Some(c) = self.garments.get_mut(&k.garment) {
                        if k.smoothed.is_some() {
                            c.residual = k.smoothed;
                        }
                        c.previous = k.previous;
                    }
                }
            }
        }
        for (log, t) in self.phases.iter_mut().zip(timing) {
            log.push(t);
        }
        // The rest are skinned, as the skinned deformer does.
        let rest: Vec<usize> = (0..frame.len()).filter(|i| out[*i].is_none()).collect();
        let skinned = par_garments(&rest.iter().map(|&i| frame[i]).collect::<Vec<_>>(), |f| {
            Ok(f.garment.skinned(f.body, f.skeleton()))
        });
        for (&i, r) in rest.iter().zip(skinned) {
            out[i] = Some(r);
        }
        out.into_iter()
            .map(|r| r.expect("every garment has a result"))
            .collect()
    }

    fn forget(&mut self, garment: Entity) {
        self.garments.remove(&garment);
    }

    fn name(&self) -> &'static str {
        "neural"
    }

    fn states(&self) -> usize {
        self.garments.len()
    }

    fn phases(&self) -> Vec<(&'static str, Vec<f64>)> {
        let [inputs, forward, read_back] = self.phases.clone();
        vec![
            ("inputs", inputs),
            ("forward", forward),
            ("read_back", read_back),
        ]
    }
}

/// Which of the models of `kinds` (`None`: every body-UV kind) takes a garment of `kind` (on
/// the skirt cylinder or not): the first of its own kind, else the first of every body-UV kind,
/// whatever their order.
fn pick_model(
    kinds: impl Iterator<Item = Option<GarmentKind>> + Clone,
    kind: GarmentKind,
    skirt: bool,
) -> Option<usize> {
    let own = kinds
        .clone()
        .position(|k| k.is_some_and(|k| k == kind && k.uses_cylinder() == skirt));
    own.or_else(|| {
        (!skirt)
            .then(|| kinds.clone().position(|k| k.is_none()))
            .flatten()
    })
}

/// Appends to `body` the planes of `maps` (motion maps rendered at every lag of `rendered`,
/// sorted, three planes a lag) that belong to the lags `wanted`, in `wanted`'s order.
fn extend_with_lags(body: &mut Vec<f32>, maps: &[f32], rendered: &[usize], wanted: &[usize]) {
    let per_lag = maps.len() / rendered.len().max(1);
    for lag in wanted {
        if let Ok(j) = rendered.binary_search(lag) {
            body.extend_from_slice(&maps[j * per_lag..(j + 1) * per_lag]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_takes_its_own_lags_out_of_the_maps_rendered_for_all() {
        // Lags 1, 4 and 12 rendered, two values a lag's planes.
        let maps = [1.0, 1.5, 4.0, 4.5, 12.0, 12.5];
        let mut body = vec![0.0];
        extend_with_lags(&mut body, &maps, &[1, 4, 12], &[1, 12]);
        assert_eq!(body, vec![0.0, 1.0, 1.5, 12.0, 12.5]);
        let mut all = Vec::new();
        extend_with_lags(&mut all, &maps, &[1, 4, 12], &[1, 4, 12]);
        assert_eq!(all, maps);
    }

    #[test]
    fn a_garment_goes_to_a_model_of_its_own_kind_before_one_of_every_kind() {
        use GarmentKind::{Jumpsuit, Lower, Skirt, Upper};
        let pick = |kinds: &[Option<GarmentKind>], kind, skirt| {
            pick_model(kinds.iter().copied(), kind, skirt)
        };
        let models = [None, Some(Lower), Some(Skirt)];
        assert_eq!(
            pick(&models, Lower, false),
            Some(1),
            "its own kind, though listed later"
        );
        assert_eq!(
            pick(&models, Upper, false),
            Some(0),
            "else every body-UV kind"
        );
        assert_eq!(pick(&models, Skirt, true), Some(2));
        assert_eq!(
            pick(&[None], Skirt, true),
            None,
            "no body-UV model takes a skirt"
        );
        assert_eq!(pick(&[Some(Upper)], Jumpsuit, false), None);
    }
}
