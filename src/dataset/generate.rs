//! `deepcloth dataset`: simulate garments × body shapes × motions and write the dataset.
//! Every file is written atomically and each sequence leaves a record beside its file, so an
//! interrupted run resumes where it stopped.

use crate::body::{BodyModel, MacroParams, MeshId, SkinningMethod};
use crate::dataset::format::{
    DatasetManifest, FORMAT_VERSION, GarmentRecord, SequenceRecord, encode_garment, encode_sequence,
};
use crate::garment::BodySurface;
use crate::garment::library::{GarmentMapping, PreparedGarment, prepare};
use crate::io::write_atomic;
use crate::motion::{Bvh, JointMap, PoseSampler, RetargetedClip, Retargeter};
use crate::sim::drive::{DriveParams, simulate_clip};
use crate::sim::outfit_sim::{OutfitFrame, simulate_outfit};
use crate::{Error, Result};
use glam::Vec3;
use rand::{Rng, SeedableRng};
use std::path::Path;

/// A motion of the dataset.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionSource {
    /// A BVH clip (name for the manifest, path to read).
    Clip {
        /// Clip name (`01_01`).
        name: String,
        /// Its file.
        path: std::path::PathBuf,
    },
    /// The k-th random pose sequence (seeded key poses every half second, slerped).
    Random(usize),
}

/// What to generate.
#[derive(Debug, Clone)]
pub struct DatasetRecipe {
    /// Garment spec (see `garment::library::prepare`).
    pub garments: String,
    /// Motions.
    pub motions: Vec<MotionSource>,
    /// Output frames a sequence (30 fps).
    pub frames: usize,
    /// Body shapes: the default one, then seeded random ones.
    pub shapes: usize,
    /// Seed of shapes and random poses.
    pub seed: u64,
    /// The command line, for the manifest.
    pub command: String,
}

/// How a run went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GenerateStats {
    /// Sequences simulated in this run.
    pub simulated: usize,
    /// Sequences found complete from an earlier run.
    pub reused: usize,
    /// Sequences skipped (with a record of why).
    pub skipped: usize,
}

/// One output frame of one garment, whether simulated alone or with its outfit.
struct GarmentFrame {
    garment: Vec<Vec3>,
    pose: crate::motion::Pose,
    penetration: f32,
    stretch: f32,
    layer_penetration: Option<f32>,
}

fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

fn random_shape(rng: &mut rand_chacha::ChaCha8Rng) -> MacroParams {
    MacroParams {
        gender: rng.random_range(0.0..1.0),
        age: rng.random_range(0.4..0.7),
        muscle: rng.random_range(0.2..0.8),
        weight: rng.random_range(0.2..0.8),
        height: rng.random_range(0.2..0.8),
        proportions: 0.5,
        ..Default::default()
    }
}

fn random_clip(sampler: &mut PoseSampler, frames_120: usize) -> RetargetedClip {
    let key_every = 60; // half a second at 120 fps
    let keys: Vec<_> = (0..frames_120 / key_every + 2)
        .map(|_| sampler.next_pose())
        .collect();
    let poses = (0..frames_120)
        .map(|f| {
            let (k, t) = (f / key_every, (f % key_every) as f32 / key_every as f32);
            // Smoothstep between keys: no velocity jumps at the keys.
            keys[k].interpolate(&keys[k + 1], t * t * (3.0 - 2.0 * t))
        })
        .collect();
    RetargetedClip {
        poses,
        frame_time: 1.0 / 120.0,
    }
}

/// Generates the dataset into `out` and returns its manifest; `progress(done, total)`.
pub fn generate(
    recipe: &DatasetRecipe,
    model: &BodyModel,
    out: &Path,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<(DatasetManifest, GenerateStats)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(recipe.seed);
    let shapes: Vec<MacroParams> = (0..recipe.shapes.max(1))
        .map(|i| {
            if i == 0 {
                MacroParams::default()
            } else {
                random_shape(&mut rng)
            }
        })
        .collect();
    let params = DriveParams::default();
    let mut manifest = DatasetManifest {
        format_version: FORMAT_VERSION,
        recipe: serde_json::json!({
            "command": recipe.command, "garments": recipe.garments, "frames": recipe.frames, "shapes": recipe.shapes,
            "seed": recipe.seed, "motions": recipe.motions.iter().map(|m| match m { MotionSource::Clip { name, .. } => name.clone(), MotionSource::Random(k) => format!("random:{k}") }).collect::<Vec<_>>(),
            "simulator": {"substeps": params.cloth.substeps, "density": params.density, "bend_stiffness": params.bend_stiffness, "output_fps": params.output_fps},
        }),
        garments: Vec::new(),
        sequences: Vec::new(),
    };
    let mut stats = GenerateStats::default();
    let mut total = 0;
    let mut done = 0;
    for (si, shape) in shapes.iter().enumerate() {
        let body = model.shape(shape)?;
        let surface = BodySurface::new(model, &body);
        let garments = prepare(&recipe.garments, model, &body, &surface)?;
        if total == 0 {
            total = garments.len() * shapes.len() * recipe.motions.len();
        }
        // Motions on this body.
        let mut clips = Vec::new();
        for m in &recipe.motions {
            let clip = match m {
                MotionSource::Clip { path, .. } => {
                    let bvh = Bvh::read(path)?;
                    let rt = Retargeter::new(&bvh, JointMap::detect(&bvh), &body.skeleton)?;
                    let mut c = rt.clip(&bvh)?;
                    c.poses.drain(..1.min(c.poses.len().saturating_sub(1))); // cgspeed frame 0 is a T-pose
                    c
                }
                MotionSource::Random(k) => {
                    let mut sampler = PoseSampler::new(
                        &body.skeleton,
                        recipe.seed.wrapping_add(1000 + *k as u64),
                    );
                    sampler.random_heading = false;
                    random_clip(&mut sampler, recipe.frames * 4 + 4)
                }
            };
            clips.push(clip);
        }
        // Garments of one real outfit in the spec are simulated together, in layers; each
        // (outfit, motion) simulation is shared by its garments' sequences.
        let mut group_of: Vec<Option<(usize, usize)>> = vec![None; garments.len()];
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for (gi, prep) in garments.iter().enumerate() {
            if prep.spec.is_some() {
                continue;
            }
            match groups
                .iter()
                .position(|g| garments[g[0]].source == prep.source)
            {
                Some(k) => groups[k].push(gi),
                None => groups.push(vec![gi]),
            }
        }
        for (k, g) in groups.iter().enumerate() {
            if g.len() > 1 {
                for (pos, &gi) in g.iter().enumerate() {
                    group_of[gi] = Some((k, pos));
                }
            }
        }
        let mut outfit_runs: std::collections::HashMap<
            (usize, usize),
            std::result::Result<Vec<OutfitFrame>, String>,
        > = Default::default();
        let n_garments = garments.len();
        for (gi, prep) in garments.iter().enumerate() {
            let g_index = manifest.garments.len();
            let file = format!("garments/{g_index:04}.dcgar");
            let corrs = (prep.mapping == GarmentMapping::Body).then_some(&prep.correspondences[..]);
            let bytes = encode_garment(&prep.rest, &prep.garment.triangles, corrs);
            write_atomic(&out.join(&file), &bytes)?;
            manifest.garments.push(GarmentRecord {
                name: format!("{}@shape{si}", prep.garment.name),
                kind: serde_json::to_value(prep.garment.kind)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default(),
                file,
                parameters: prep
                    .spec
                    .map(|s| serde_json::to_value(s).expect("plain struct"))
                    .unwrap_or(serde_json::Value::Null),
                sha256: sha256_hex(&bytes),
            });
            for (mi, (m, clip)) in recipe.motions.iter().zip(&clips).enumerate() {
                let index = manifest.sequences.len();
                let motion = match m {
                    MotionSource::Clip { name, .. } => name.clone(),
                    MotionSource::Random(k) => format!("random:{k}"),
                };
                // CMU 01_03 is for evaluation only; one garment style in ten is held out (the
                // last one of a spec with fewer than ten, so that val is never empty).
                let split = if motion == "01_03" {
                    "test"
                } else if gi % 10 == 9
                    || (n_garments > 1 && n_garments < 10 && gi == n_garments - 1)
                {
                    "val"
                } else {
                    "train"
                };
                let record_path = out.join(format!("sequences/{index:05}.json"));
                if let Ok(text) = std::fs::read_to_string(&record_path)
                    && let Ok(rec) = serde_json::from_str::<SequenceRecord>(&text)
                    && rec.garment == g_index
                    && rec.motion == motion
                    && rec.file.as_ref().is_none_or(|f| {
                        std::fs::read(out.join(f)).is_ok_and(|b| Some(sha256_hex(&b)) == rec.sha256)
                    })
                {
                    stats.reused += 1;
                    manifest.sequences.push(rec);
                    done += 1;
                    progress(done, total, &motion);
                    continue;
                }
                let mut rec = SequenceRecord {
                    index,
                    garment: g_index,
                    motion: motion.clone(),
                    shape: *shape,
                    split: split.into(),
                    file: None,
                    sha256: None,
                    penetration: None,
                    stretch: None,
                    layer_penetration: None,
                    skipped: None,
                };
                let result: std::result::Result<Vec<GarmentFrame>, String> = match group_of[gi] {
                    Some((g, k)) => {
                        let run = outfit_runs.entry((g, mi)).or_insert_with(|| {
                            let members: Vec<&PreparedGarment> =
                                groups[g].iter().map(|&i| &garments[i]).collect();
                            simulate_outfit(&members, model, &body, clip, recipe.frames, &params)
                                .map_err(|e| e.to_string())
                        });
                        run.as_ref().map_err(Clone::clone).map(|fs| {
                            fs.iter()
                                .map(|f| GarmentFrame {
                                    garment: f.garments[k].clone(),
                                    pose: f.pose.clone(),
                                    penetration: f.penetration[k],
                                    stretch: f.stretch[k],
                                    layer_penetration: Some(f.layer_penetration[k]),
                                })
                                .collect()
                        })
                    }
                    None => simulate_clip(prep, model, &body, clip, recipe.frames, &params)
                        .map_err(|e| e.to_string())
                        .map(|fs| {
                            fs.into_iter()
                                .map(|f| GarmentFrame {
                                    garment: f.garment,
                                    pose: f.pose,
                                    penetration: f.penetration,
                                    stretch: f.stretch,
                                    layer_penetration: None,
                                })
                                .collect()
                        }),
                };
                match result {
                    Err(e) => {
                        rec.skipped = Some(e);
                        stats.skipped += 1;
                    }
                    Ok(frames) => {
                        let mesh_tris = &model.mesh(MeshId::Body).triangles;
                        let mut poses = Vec::new();
                        let mut offsets = Vec::new();
                        for f in &frames {
                            let posed = body.pose(&f.pose, SkinningMethod::Linear)?;
                            let rf = posed.root.expect("posed body has its root frame");
                            let pb = posed.mesh_positions(model, MeshId::Body);
                            let o: Vec<Vec3> = match prep.mapping {
                                GarmentMapping::Body => f
                                    .garment
                                    .iter()
                                    .zip(&prep.correspondences)
                                    .map(|(g, c)| {
                                        let [a, b, d] =
                                            mesh_tris[c.triangle as usize].map(|i| pb[i as usize]);
                                        rf.dir_to_root(
                                            *g - (a * c.bary.x + b * c.bary.y + d * c.bary.z),
                                        )
                                    })
                                    .collect(),
                                GarmentMapping::Cylinder(_) => {
                                    f.garment.iter().map(|g| rf.point_to_root(*g)).collect()
                                }
                            };
                            poses.push(f.pose.clone());
                            offsets.push(o);
                        }
                        let file = format!("sequences/{index:05}.dcseq");
                        let bytes =
                            encode_sequence(g_index, shape, params.output_fps, &poses, &offsets);
                        write_atomic(&out.join(&file), &bytes)?;
                        rec.sha256 = Some(sha256_hex(&bytes));
                        rec.file = Some(file);
                        rec.penetration = frames.iter().map(|f| f.penetration).reduce(f32::max);
                        rec.stretch = Some(
                            frames.iter().map(|f| f.stretch).sum::<f32>()
                                / frames.len().max(1) as f32,
                        );
                        rec.layer_penetration = frames
                            .iter()
                            .filter_map(|f| f.layer_penetration)
                            .reduce(f32::max);
                        stats.simulated += 1;
                    }
                }
                write_atomic(
                    &record_path,
                    serde_json::to_string_pretty(&rec)
                        .expect("plain struct")
                        .as_bytes(),
                )?;
                manifest.sequences.push(rec);
                done += 1;
                progress(done, total, &motion);
            }
        }
    }
    if manifest.sequences.is_empty() {
        return Err(Error::InvalidArgument(
            "the recipe makes no sequence (no garments or no motions)".into(),
        ));
    }
    write_atomic(
        &out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)
            .expect("plain struct")
            .as_bytes(),
    )?;
    Ok((manifest, stats))
}
