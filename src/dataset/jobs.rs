//! One simulation job of the generator: a garment alone, or a real outfit's garments together
//! (in layers), on one motion; it writes each sequence's file and record and returns the
//! records. Jobs are independent, so the generator runs them in parallel.

use crate::Result;
use crate::body::{BodyModel, MeshId, ShapedBody, SkinningMethod};
use crate::dataset::format::{SequenceRecord, encode_sequence};
use crate::dataset::generate::sha256_hex;
use crate::garment::{GarmentMapping, PreparedGarment};
use crate::io::write_atomic;
use crate::motion::RetargetedClip;
use crate::rig::Pose;
use crate::sim::simulate_outfit;
use crate::sim::{ClothMeasure, edge_stretch};
use crate::sim::{DriveParams, simulate_clip};
use glam::Vec3;
use std::path::Path;

/// Removes the records of the sequences of one shape an earlier run made of a garment that
/// `changed` since (or of one simulated in layers with such a garment), so that they are
/// simulated again; returns how many it removed. `wanted` is the shape's (garment, motion,
/// split) slots, whose records are `sequences/{base + slot}.json` under `out`.
pub(crate) fn forget_stale_sequences(
    out: &Path,
    base: usize,
    wanted: &[(usize, usize, crate::dataset::Split)],
    changed: &[bool],
    groups: &[Vec<usize>],
    group_of: &[Option<(usize, usize)>],
) -> Result<usize> {
    let mut removed = 0;
    for (slot, &(gi, _, _)) in wanted.iter().enumerate() {
        let stale = match group_of[gi] {
            Some((k, _)) => groups[k].iter().any(|&g| changed[g]),
            None => changed[gi],
        };
        if !stale {
            continue;
        }
        let path = out.join(format!("sequences/{:05}.json", base + slot));
        match std::fs::remove_file(&path) {
            Ok(()) => removed += 1,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(crate::Error::io(&path, e)),
        }
    }
    Ok(removed)
}

/// One sequence a job must produce: its slot in the shape's (garment, motion) grid, its
/// garment and motion, and its record so far.
#[derive(Debug, Clone)]
pub(crate) struct SequenceSlot {
    pub slot: usize,
    pub gi: usize,
    pub mi: usize,
    pub record: SequenceRecord,
}

/// What the jobs of one body shape share.
pub(crate) struct ShapeJobs<'a> {
    pub model: &'a BodyModel,
    pub body: &'a ShapedBody,
    pub garments: &'a [PreparedGarment],
    /// Garment indices of each real outfit in the spec.
    pub groups: &'a [Vec<usize>],
    /// (outfit, position in it) of each garment simulated with its outfit.
    pub group_of: &'a [Option<(usize, usize)>],
    pub clips: &'a [RetargetedClip],
    pub frames: usize,
    /// Output frames simulated before the stored ones and dropped (the recipe's lead-in).
    pub lead_in: usize,
    pub params: DriveParams,
    pub out: &'a Path,
}

/// One output frame of one garment, whether simulated alone or with its outfit.
struct GarmentFrame {
    garment: Vec<Vec3>,
    pose: Pose,
    measure: ClothMeasure,
    layer_penetration: Option<f32>,
}

impl ShapeJobs<'_> {
    /// What a job costs, as garment vertices simulated: an outfit's garments are simulated
    /// together, whichever of them the job's slots ask for.
    pub fn cost(&self, slots: &[SequenceSlot]) -> usize {
        let Some(first) = slots.first() else {
            return 0;
        };
        match self.group_of[first.gi] {
            Some((g, _)) => self.groups[g]
                .iter()
                .map(|&i| self.garments[i].rest.len())
                .sum(),
            None => self.garments[first.gi].rest.len(),
        }
    }

    /// Simulates the job (all `slots` share one motion, and one outfit if several) and writes
    /// its sequences: (slot, record, simulated rather than skipped) for each.
    pub fn run(&self, slots: Vec<SequenceSlot>) -> Result<Vec<(usize, SequenceRecord, bool)>> {
        let first = &slots[0];
        let clip = &self.clips[first.mi];
        // Each slot's frames, or why its simulation was refused.
        let per_slot: Vec<Result<Vec<GarmentFrame>>> = match self.group_of[first.gi] {
            Some((g, _)) => {
                let members: Vec<&PreparedGarment> =
                    self.groups[g].iter().map(|&i| &self.garments[i]).collect();
                let run = simulate_outfit(
                    &members,
                    self.model,
                    self.body,
                    clip,
                    self.frames + self.lead_in,
                    &self.params,
                );
                slots
                    .iter()
                    .map(|s| {
                        let k = self.group_of[s.gi].expect("an outfit member").1;
                        run.as_ref().map_err(crate::Error::clone).map(|fs| {
                            fs.iter()
                                .skip(self.lead_in)
                                .map(|f| GarmentFrame {
                                    garment: f.garments[k].clone(),
                                    pose: f.pose.clone(),
                                    measure: f.measures[k],
                                    layer_penetration: Some(f.layer_penetration[k]),
                                })
                                .collect()
                        })
                    })
                    .collect()
            }
            None => vec![
                simulate_clip(
                    &self.garments[first.gi],
                    self.model,
                    self.body,
                    clip,
                    self.frames + self.lead_in,
                    &self.params,
                )
                .map(|fs| {
                    fs.into_iter()
                        .skip(self.lead_in)
                        .map(|f| GarmentFrame {
                            garment: f.garment,
                            pose: f.pose,
                            measure: f.measure,
                            layer_penetration: None,
                        })
                        .collect()
                }),
            ],
        };
        let mut out = Vec::new();
        for (s, frames) in slots.into_iter().zip(per_slot) {
            let mut rec = s.record;
            let simulated = match frames {
                Err(why) => {
                    rec.skipped = Some(why.to_string());
                    false
                }
                Ok(frames) => {
                    self.write_sequence(&self.garments[s.gi], &frames, &mut rec)?;
                    true
                }
            };
            let record_path = self.out.join(format!("sequences/{:05}.json", rec.index));
            write_atomic(
                &record_path,
                serde_json::to_string_pretty(&rec)
                    .expect("plain struct")
                    .as_bytes(),
            )?;
            out.push((s.slot, rec, simulated));
        }
        Ok(out)
    }

    /// Stores the frames as root-frame offsets from each vertex's body sub-vertex (positions
    /// for cylindrical garments) and fills the record's file, checksum and checks.
    fn write_sequence(
        &self,
        prep: &PreparedGarment,
        frames: &[GarmentFrame],
        rec: &mut SequenceRecord,
    ) -> Result<()> {
        let mesh_tris = &self.model.mesh(MeshId::Body).triangles;
        let edges = crate::mesh::unique_edges(&prep.garment.triangles);
        let mut poses = Vec::new();
        let mut offsets = Vec::new();
        let (mut skinned_error, mut skinned_stretch) = (0f64, 0f64);
        for f in frames {
            // The game-engine baseline on the same frame: the garment skinned through its
            // binding, its distance to the simulation and its own stretch.
            let (skinned, error) =
                prep.skinned_baseline(self.body, &self.body.skeleton.forward(&f.pose), &f.garment);
            skinned_error += error as f64;
            skinned_stretch += edge_stretch(edges.iter().map(|&(a, b)| {
                let (a, b) = (a as usize, b as usize);
                (
                    prep.rest[a].distance(prep.rest[b]),
                    skinned[a].distance(skinned[b]),
                )
            }))
            .0 as f64;
            let posed = self.body.pose(&f.pose, SkinningMethod::Linear)?;
            let rf = posed.root;
            let pb = posed.mesh_positions(self.model, MeshId::Body);
            let o: Vec<Vec3> = match prep.mapping {
                GarmentMapping::Body => f
                    .garment
                    .iter()
                    .zip(&prep.correspondences)
                    .map(|(g, c)| {
                        let [a, b, d] = mesh_tris[c.triangle as usize].map(|i| pb[i as usize]);
                        rf.dir_to_root(*g - (a * c.bary.x + b * c.bary.y + d * c.bary.z))
                    })
                    .collect(),
                GarmentMapping::Cylinder(_) => {
                    f.garment.iter().map(|g| rf.point_to_root(*g)).collect()
                }
            };
            poses.push(f.pose.clone());
            offsets.push(o);
        }
        let file = format!("sequences/{:05}.dcseq", rec.index);
        let bytes = encode_sequence(
            rec.garment,
            &rec.shape,
            self.params.output_fps,
            &poses,
            &offsets,
        );
        write_atomic(&self.out.join(&file), &bytes)?;
        rec.sha256 = Some(sha256_hex(&bytes));
        rec.file = Some(file);
        let sequence = ClothMeasure::over_frames(frames.iter().map(|f| f.measure));
        rec.penetration = (!frames.is_empty()).then_some(sequence.penetration);
        rec.stretch = Some(sequence.stretch);
        rec.stretch_per_edge = Some(sequence.stretch_per_edge);
        rec.layer_penetration = frames
            .iter()
            .filter_map(|f| f.layer_penetration)
            .reduce(f32::max);
        let n = frames.len().max(1) as f64;
        rec.skinned_error = (!frames.is_empty()).then_some((skinned_error / n) as f32);
        rec.skinned_stretch = (!frames.is_empty()).then_some((skinned_stretch / n) as f32);
        Ok(())
    }
}
