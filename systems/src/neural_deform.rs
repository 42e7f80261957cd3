//! The neural deformer: AnimNet in the AnimNetDecode stage. Each frame it gathers every
//! body-UV garment the model takes, builds one batch (the garment's rest map, cached per
//! garment; its body's normal map from NormalMapRender; the garment skinned through its
//! binding as a shift map), runs one forward pass, and writes vertices. A garment whose output
//! is not finite is faulted alone. Garments the model cannot take (skirts, which live on their
//! cylinder, or a garment without a map plan at the model's resolution) are skinned.
//!
//! A model that reads the body's motion gets it from a short history of each body kept here
//! (its surface over the last few frames, by the frames' `dt`), as training gets it from the
//! stored poses before a frame.

use crate::deform::{DeformInput, DeformResult, GarmentDeformer, par_garments};
use bevy_ecs::entity::Entity;
use deepcloth::body::MeshId;
use deepcloth::dataset::anim_samples::{
    AnimInput, FrameInputs, frame_inputs, predicted_offsets, world_positions,
};
use deepcloth::garment::MapTensor;
use deepcloth::garment::library::GarmentMapping;
use deepcloth::uv::{BodyHistory, BodyUvRaster, MapResolution, MaskEncoding};
use deepcloth_nets::animnet_eval::AnimModel;
use std::collections::HashMap;
use std::sync::Arc;

/// AnimNet behind the [`GarmentDeformer`] interface.
pub struct NeuralDeformer {
    model: AnimModel,
    encoding: MaskEncoding,
    rest: HashMap<Entity, Arc<Vec<f32>>>,
    /// Each body's clock and recent surface, when the model reads motion.
    history: HashMap<Entity, (f64, BodyHistory)>,
    raster: Option<BodyUvRaster>,
    /// Seconds a frame: building the inputs, the forward pass, reading vertices back.
    phases: [Vec<f64>; 3],
}

impl std::fmt::Debug for NeuralDeformer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NeuralDeformer")
            .field("res", &self.model.run.net.res)
            .field("garments", &self.rest.len())
            .finish()
    }
}

impl NeuralDeformer {
    /// A deformer running `model`.
    pub fn new(model: AnimModel) -> deepcloth::Result<Self> {
        let encoding = MaskEncoding::parse(&model.run.data.encoding, model.run.data.tau)?;
        Ok(NeuralDeformer {
            model,
            encoding,
            rest: HashMap::new(),
            history: HashMap::new(),
            raster: None,
            phases: Default::default(),
        })
    }

    /// Texels per side of the maps the model reads: the runtime must render body maps at it.
    pub fn res(&self) -> usize {
        self.model.run.net.res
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
        let mut seen: HashMap<Entity, Vec<f32>> = HashMap::new();
        for f in picked {
            if seen.contains_key(&f.body_entity) {
                continue;
            }
            let (clock, history) = self.history.entry(f.body_entity).or_default();
            *clock += f.dt as f64;
            history.push(*clock, f.posed.mesh_positions(f.model, MeshId::Body));
            let heading = f.posed.root.map_or(glam::Quat::IDENTITY, |r| r.heading);
            seen.insert(f.body_entity, history.motion(raster, heading));
        }
        self.history.retain(|b, _| seen.contains_key(b));
        seen
    }

    /// Whether the model takes this garment this frame.
    fn takes(&self, f: &DeformInput<'_>) -> bool {
        let res = self.res();
        f.garment.mapping == GarmentMapping::Body
            && f.plan.is_some_and(|p| p.res == res)
            && f.maps.res == res
            && f.maps.normals.len() == res * res
    }
}

impl GarmentDeformer for NeuralDeformer {
    fn deform(&mut self, frame: &[DeformInput<'_>]) -> Vec<DeformResult> {
        let taken: Vec<usize> = (0..frame.len())
            .filter(|&i| self.takes(&frame[i]))
            .collect();
        for &i in &taken {
            let f = &frame[i];
            let plan = f.plan.expect("taken garments have a plan");
            let encoding = self.encoding;
            self.rest.entry(f.entity).or_insert_with(|| {
                let map = plan.rest_map(&f.garment.correspondences);
                Arc::new(MapTensor::from_rest_map(&map, encoding).data)
            });
        }
        let picked: Vec<DeformInput<'_>> = taken.iter().map(|&i| frame[i]).collect();
        let t0 = std::time::Instant::now();
        let motion = if self.model.run.net.motion {
            self.body_motion(&picked)
        } else {
            HashMap::new()
        };
        let inputs: Vec<FrameInputs> = par_garments(&picked, |f| {
            let mut x = frame_inputs(
                f.model,
                f.body,
                f.posed,
                f.garment,
                f.plan.expect("taken garments have a plan"),
                &f.maps.normals,
            );
            if let Some(m) = motion.get(&f.body_entity) {
                x.body.extend_from_slice(m);
            }
            x
        });
        let batch: Vec<AnimInput<'_>> = picked
            .iter()
            .zip(&inputs)
            .map(|(f, x)| AnimInput {
                rest: &self.rest[&f.entity],
                body: &x.body,
                skinned: &x.skinned_map,
            })
            .collect();
        let mut out: Vec<Option<DeformResult>> = (0..frame.len()).map(|_| None).collect();
        let t1 = std::time::Instant::now();
        let preds = if batch.is_empty() {
            Ok(Vec::new())
        } else {
            self.model.predict(&batch)
        };
        let t2 = std::time::Instant::now();
        match preds {
            Ok(preds) => {
                let (res, residual) = (self.res(), self.model.run.net.residual);
                for ((&i, x), pred) in taken.iter().zip(&inputs).zip(&preds) {
                    let f = &frame[i];
                    out[i] = Some(if pred.iter().all(|v| v.is_finite()) {
                        let offsets = predicted_offsets(f.garment, pred, x, res, residual);
                        Ok(world_positions(f.model, f.posed, f.garment, &offsets))
                    } else {
                        Err("AnimNet's output is not finite".into())
                    });
                }
            }
            Err(e) => {
                for &i in &taken {
                    out[i] = Some(Err(format!("AnimNet: {e}")));
                }
            }
        }
        self.phases[0].push((t1 - t0).as_secs_f64());
        self.phases[1].push((t2 - t1).as_secs_f64());
        self.phases[2].push(t2.elapsed().as_secs_f64());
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
        self.rest.remove(&garment);
    }

    fn name(&self) -> &'static str {
        "neural"
    }

    fn states(&self) -> usize {
        self.rest.len()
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
