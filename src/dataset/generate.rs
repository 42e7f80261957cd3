//! `deepcloth dataset`: simulate garments × body shapes × motions and write the dataset.
//! Every file is written atomically and each sequence leaves a record beside its file, so an
//! interrupted run resumes where it stopped.

use crate::body::{BodyModel, MacroParams};
use crate::dataset::Split;
use crate::dataset::format::{
    DatasetManifest, FORMAT_VERSION, GarmentRecord, SequenceRecord, encode_garment,
};
use crate::dataset::jobs::{SequenceSlot, ShapeJobs, forget_stale_sequences};
use crate::dataset::{PlannedSequence, Sampling, spread_shapes};
use crate::garment::BodySurface;
use crate::garment::{GarmentMapping, expand_spec, prepare};
use crate::io::write_atomic;
use crate::motion::{Bvh, PoseSampler, RetargetedClip, Retargeter};
use crate::sim::DriveParams;
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use std::path::Path;

/// A motion of the dataset.
#[derive(Debug, Clone, PartialEq)]
pub enum MotionSource {
    /// A window of a BVH clip (name for the manifest, path to read, first frame).
    Clip {
        /// Clip name (`01_01`).
        name: String,
        /// Its file.
        path: std::path::PathBuf,
        /// First source frame of the window (at least 1: cgspeed frame 0 is a T-pose).
        start: usize,
        /// Whether the window is played mirrored left to right (more motion from few clips).
        mirrored: bool,
        /// How many times as fast the window is played (1: as recorded): the same poses at
        /// other speeds give the cloth other dynamics.
        tempo: f32,
    },
    /// The k-th random pose sequence (seeded key poses every half second, slerped).
    Random(usize),
}

impl MotionSource {
    /// The motion's name in the manifest: `01_01` (a window from frame 1), `01_01@600`,
    /// `01_01~mirror@600` (mirrored), `01_01~x1.25@600` (played 1.25 times as fast), or
    /// `random:3`.
    pub fn name(&self) -> String {
        match self {
            MotionSource::Clip {
                name,
                start,
                mirrored,
                tempo,
                ..
            } => {
                let mut side = if *mirrored { "~mirror" } else { "" }.to_string();
                if *tempo != 1.0 {
                    side += &format!("~x{tempo:.2}");
                }
                let at = if *start > 1 {
                    format!("@{start}")
                } else {
                    String::new()
                };
                format!("{name}{side}{at}")
            }
            MotionSource::Random(k) => format!("random:{k}"),
        }
    }

    /// Whether it comes from CMU `01_03`, which only the test split may hold: by its name, or
    /// by its file's content (a renamed copy of the clip is still the test clip).
    pub fn is_evaluation_clip(&self) -> bool {
        match self {
            MotionSource::Clip { name, path, .. } => {
                name == "01_03" || same_content(path, &crate::assets::pose_clip_path("01_03"))
            }
            MotionSource::Random(_) => false,
        }
    }
}

/// Whether two files hold the same bytes (false when either cannot be read).
fn same_content(a: &std::path::Path, b: &std::path::Path) -> bool {
    let len = |p: &std::path::Path| std::fs::metadata(p).map(|m| m.len()).ok();
    match (len(a), len(b)) {
        (Some(x), Some(y)) if x == y => {
            matches!((std::fs::read(a), std::fs::read(b)), (Ok(x), Ok(y)) if x == y)
        }
        _ => false,
    }
}

/// First source frames of `windows` windows of `frames` output frames (30 fps), spread evenly
/// over a clip of `clip_frames` source frames of `frame_time` seconds, the first at frame 1
/// (fewer when the clip is too short to hold them apart).
pub fn clip_windows(
    clip_frames: usize,
    frame_time: f32,
    frames: usize,
    windows: usize,
) -> Vec<usize> {
    let need = ((frames as f32 / 30.0) / frame_time.max(1e-6)).ceil() as usize + 1;
    let last = clip_frames.saturating_sub(need).max(1);
    match windows {
        0 | 1 => vec![1],
        k => {
            let mut starts: Vec<usize> = (0..k).map(|i| 1 + i * (last - 1) / (k - 1)).collect();
            starts.dedup();
            starts
        }
    }
}

/// The window of `clip` from source frame `start` (at least 1: cgspeed frame 0 is a T-pose)
/// played `tempo` times as fast, preceded by `lead_in` output frames (of `params`) of the
/// clip's motion before it. Where the clip has fewer frames before `start`, the lead-in holds the
/// window's first pose instead ([`held_lead_in`]), so the stored frames are the same window
/// whatever the lead-in.
pub fn with_lead_in(
    clip: &RetargetedClip,
    start: usize,
    tempo: f32,
    lead_in: usize,
    params: &DriveParams,
) -> RetargetedClip {
    let clamp = |f: usize| f.max(1).min(clip.poses.len().saturating_sub(1));
    let window = |from: usize| {
        let mut c = clip.clone();
        c.poses.drain(..clamp(from));
        c.at_tempo(tempo)
    };
    let before = (lead_in * params.source_frames_per_output(clip.frame_time)) as f32 * tempo;
    // Only a whole number of source frames keeps the window's poses those of the plain one.
    if lead_in > 0 && before.fract() == 0.0 && start > before as usize {
        let from = start - before as usize;
        if clamp(from) == from && clamp(start) == start {
            return window(from);
        }
    }
    held_lead_in(window(start), lead_in, params)
}

/// `clip` with its first pose held for `lead_in` output frames (of `params`) before it.
pub fn held_lead_in(
    mut clip: RetargetedClip,
    lead_in: usize,
    params: &DriveParams,
) -> RetargetedClip {
    let Some(first) = clip.poses.first().cloned() else {
        return clip;
    };
    let per_output = params.source_frames_per_output(clip.frame_time);
    let held = std::iter::repeat_n(first, lead_in * per_output);
    clip.poses.splice(0..0, held);
    clip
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
    /// The sampled recipe: each sequence one draw of (garment, shape, motion window), and
    /// `motions` unused. `None`: every garment on every motion and shape.
    pub sampling: Option<Sampling>,
    /// Simulate with the side-keeping contact ([`ClothParams::keep_sides`](crate::sim::ClothParams::keep_sides)).
    pub keep_contact_sides: bool,
    /// Output frames simulated before each sequence's first stored one and not stored: the
    /// clip's own motion before the window ([`with_lead_in`]), so that the cloth at frame 0
    /// carries the motion that led to it rather than the settle's blend out of the rest pose.
    /// 0: the settle ends at the window's first frame.
    pub lead_in_frames: usize,
}

/// How a run went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GenerateStats {
    /// Sequences simulated in this run.
    pub simulated: usize,
    /// Sequences found complete from an earlier run.
    pub reused: usize,
    /// Sequences an earlier run made of a garment prepared differently today (the code
    /// changed in between), or of a layer simulated with one: forgotten and made again.
    pub stale: usize,
    /// Sequences skipped (with a record of why).
    pub skipped: usize,
    /// Sequences left for a later run (the deadline passed before they started, or their
    /// split was left out).
    pub pending: usize,
}

/// What became of a sequence this run.
enum Outcome {
    Simulated,
    Skipped,
    Pending,
}

/// The `skipped` text of a sequence left for a later run.
pub const PENDING: &str = "pending: not made in this run (past its deadline, or its split left out by --splits); run the command again, without --splits, to go on";

pub(crate) fn sha256_hex(bytes: &[u8]) -> String {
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

/// The dataset's `k`-th random pose sequence on `skeleton` for a recipe seeded `seed`, long
/// enough for `frames` output frames at 30 fps: random key poses (no random heading) every
/// half second, eased between. The same sequence the generator simulates as `random:k`.
pub fn random_pose_clip(
    skeleton: &crate::rig::Skeleton,
    seed: u64,
    k: usize,
    frames: usize,
) -> RetargetedClip {
    let mut sampler = PoseSampler::new(skeleton, seed.wrapping_add(1000 + k as u64));
    sampler.random_heading = false;
    random_clip(&mut sampler, frames * 4 + 4)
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
    generate_within(recipe, model, out, progress, &GenerateLimits::default())
}

/// What one run of the generator makes of its recipe's plan; the rest is left pending.
#[derive(Debug, Clone, Default)]
pub struct GenerateLimits {
    /// Start no simulation after this instant.
    pub deadline: Option<std::time::Instant>,
    /// Simulate only sequences of these splits (`None`: every split). The plan, its seeds and
    /// its indices are the recipe's whole plan either way, so a later run without the filter
    /// makes the rest and the folder ends up as one full run would have made it.
    pub splits: Option<Vec<Split>>,
}

impl GenerateLimits {
    /// Whether a job of sequences in these splits waits for a later run. An outfit's garments
    /// are simulated together, so a job is made when any of its splits is asked for.
    fn leaves(&self, mut splits: impl Iterator<Item = Split>) -> bool {
        self.deadline
            .is_some_and(|d| std::time::Instant::now() >= d)
            || self
                .splits
                .as_ref()
                .is_some_and(|wanted| !splits.any(|s| wanted.contains(&s)))
    }
}

/// [`generate`] within `limits`: the manifest lists the sequences not made as skipped with
/// [`PENDING`] (no file), and a later run makes them.
pub fn generate_within(
    recipe: &DatasetRecipe,
    model: &BodyModel,
    out: &Path,
    progress: &mut dyn FnMut(usize, usize, &str),
    limits: &GenerateLimits,
) -> Result<(DatasetManifest, GenerateStats)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(recipe.seed);
    let shapes: Vec<MacroParams> = match &recipe.sampling {
        Some(_) => spread_shapes(recipe.shapes.max(1), recipe.seed),
        None => (0..recipe.shapes.max(1))
            .map(|i| {
                if i == 0 {
                    MacroParams::default()
                } else {
                    random_shape(&mut rng)
                }
            })
            .collect(),
    };
    let units = expand_spec(&recipe.garments)?;
    let plan: Option<Vec<PlannedSequence>> = match &recipe.sampling {
        Some(s) => {
            s.check_disjoint()?;
            Some(s.plan(units.len(), shapes.len(), recipe.frames, recipe.seed)?)
        }
        None => None,
    };
    let mut params = DriveParams::default();
    params.cloth.keep_sides = recipe.keep_contact_sides;
    let mut recipe_json = serde_json::json!({
            "command": recipe.command, "garments": recipe.garments, "frames": recipe.frames, "shapes": recipe.shapes,
            "seed": recipe.seed, "motions": recipe.motions.iter().map(MotionSource::name).collect::<Vec<_>>(),
            "simulator": {"substeps": params.cloth.substeps, "iterations": params.cloth.iterations, "thickness_m": params.cloth.thickness, "friction": params.cloth.friction, "density": params.density, "stretch_compliance": params.stretch_compliance, "bend_stiffness": params.bend_stiffness, "output_fps": params.output_fps, "max_step_s": params.max_step_s},
    });
    // Only when on, so that the manifests of recipes made before it stay as they were.
    if recipe.keep_contact_sides {
        recipe_json["simulator"]["keep_contact_sides"] = serde_json::json!(true);
    }
    if recipe.lead_in_frames > 0 {
        recipe_json["simulator"]["lead_in_frames"] = serde_json::json!(recipe.lead_in_frames);
    }
    if let Some(s) = &recipe.sampling {
        recipe_json["sampling"] = serde_json::json!({
            "samples": s.samples, "test_samples": s.test_samples, "random_share": s.random_share,
            "train_clips": s.train_clips, "test_clips": s.test_clips,
        });
        // Only when used, so that the manifests of recipes made before it stay as they were.
        if s.mirror_share > 0.0 {
            recipe_json["sampling"]["mirror_share"] = serde_json::json!(s.mirror_share);
        }
        if s.tempo != (1.0, 1.0) {
            recipe_json["sampling"]["tempo"] = serde_json::json!([s.tempo.0, s.tempo.1]);
        }
    }
    let mut manifest = DatasetManifest {
        format_version: FORMAT_VERSION,
        recipe: recipe_json,
        garments: Vec::new(),
        sequences: Vec::new(),
    };
    let mut stats = GenerateStats::default();
    let mut total = 0;
    let mut done = 0;
    let mut reused_before = 0;
    for (si, shape) in shapes.iter().enumerate() {
        let body = model.shape(shape)?;
        let surface = BodySurface::new(model, &body);
        // What this shape simulates: (garment, motion, split) triples over its garments and
        // motions; every pair in the grid recipe, the shape's draws in the sampled one.
        let (garments, motions, wanted) = match &plan {
            None => {
                let garments = prepare(&recipe.garments, model, &body, &surface)?;
                let n = garments.len();
                let evaluation: Vec<bool> = recipe
                    .motions
                    .iter()
                    .map(MotionSource::is_evaluation_clip)
                    .collect();
                let evaluation = &evaluation;
                let wanted = (0..n)
                    .flat_map(|gi| {
                        (0..recipe.motions.len()).map(move |mi| {
                            // CMU 01_03 is for evaluation only; one garment style in ten is
                            // held out (the last one of a spec with fewer than ten, so that
                            // val is never empty).
                            let split = if evaluation[mi] {
                                Split::Test
                            } else if gi % 10 == 9 || (n > 1 && n < 10 && gi == n - 1) {
                                Split::Val
                            } else {
                                Split::Train
                            };
                            (gi, mi, split)
                        })
                    })
                    .collect::<Vec<_>>();
                if total == 0 {
                    total = wanted.len() * shapes.len();
                }
                (garments, recipe.motions.clone(), wanted)
            }
            Some(plan) => {
                let mine: Vec<&PlannedSequence> = plan.iter().filter(|p| p.shape == si).collect();
                let mut used: Vec<usize> = mine.iter().map(|p| p.unit).collect();
                used.sort_unstable();
                used.dedup();
                let mut garments = Vec::new();
                let mut range_of = std::collections::HashMap::new();
                for &u in &used {
                    let first = garments.len();
                    garments.extend(prepare(&units[u], model, &body, &surface)?);
                    range_of.insert(u, first..garments.len());
                }
                let wanted: Vec<(usize, usize, Split)> = mine
                    .iter()
                    .enumerate()
                    .flat_map(|(mi, p)| range_of[&p.unit].clone().map(move |gi| (gi, mi, p.split)))
                    .collect();
                let later = plan.iter().filter(|p| p.shape > si).count();
                total = done + wanted.len() + later;
                (
                    garments,
                    mine.iter().map(|p| p.motion.clone()).collect(),
                    wanted,
                )
            }
        };
        // Motions on this body.
        let mut clips = Vec::new();
        let mut retargeted: std::collections::HashMap<&std::path::Path, RetargetedClip> =
            Default::default();
        for m in &motions {
            let clip = match m {
                MotionSource::Clip {
                    path,
                    start,
                    mirrored,
                    tempo,
                    ..
                } => {
                    if !retargeted.contains_key(path.as_path()) {
                        let bvh = Bvh::read(path)?;
                        let rt = Retargeter::for_clip(&bvh, &body.skeleton)?;
                        retargeted.insert(path, rt.clip(&bvh)?);
                    }
                    let c = with_lead_in(
                        &retargeted[path.as_path()],
                        *start,
                        *tempo,
                        recipe.lead_in_frames,
                        &params,
                    );
                    if *mirrored {
                        c.mirrored(&body.skeleton)?
                    } else {
                        c
                    }
                }
                MotionSource::Random(k) => held_lead_in(
                    random_pose_clip(&body.skeleton, recipe.seed, *k, recipe.frames),
                    recipe.lead_in_frames,
                    &params,
                ),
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
        let first_garment = manifest.garments.len();
        // A garment prepared today unlike the one an earlier run stored (the code changed in
        // between) makes that run's sequences of it stale: they are simulated again.
        // Their records go before the new garment is written, so that a run stopped in between
        // cannot take them for finished.
        let base = manifest.sequences.len();
        let encoded: Vec<Vec<u8>> = garments
            .iter()
            .map(|prep| {
                let corrs =
                    (prep.mapping == GarmentMapping::Body).then_some(&prep.correspondences[..]);
                encode_garment(&prep.rest, &prep.garment.triangles, corrs)
            })
            .collect();
        let changed: Vec<bool> = encoded
            .iter()
            .enumerate()
            .map(|(gi, bytes)| {
                let file = out.join(format!("garments/{:04}.dcgar", first_garment + gi));
                std::fs::read(file).is_ok_and(|old| &old != bytes)
            })
            .collect();
        stats.stale += forget_stale_sequences(out, base, &wanted, &changed, &groups, &group_of)?;
        for (prep, bytes) in garments.iter().zip(encoded) {
            let g_index = manifest.garments.len();
            let file = format!("garments/{g_index:04}.dcgar");
            write_atomic(&out.join(&file), &bytes)?;
            manifest.garments.push(GarmentRecord {
                name: format!("{}@shape{si}", prep.garment.name),
                kind: prep.garment.kind,
                file,
                parameters: prep
                    .spec
                    .map(|s| serde_json::to_value(s).expect("plain struct"))
                    .unwrap_or(serde_json::Value::Null),
                sha256: sha256_hex(&bytes),
            });
        }
        // One slot a wanted (garment, motion); finished ones from an earlier run are kept, the
        // others become jobs: a garment alone, or a real outfit's garments together.
        let mut slots: Vec<Option<SequenceRecord>> = vec![None; wanted.len()];
        let mut pending: Vec<Vec<SequenceSlot>> = Vec::new();
        let mut job_of: std::collections::HashMap<(usize, usize), usize> = Default::default();
        {
            for (slot, &(gi, mi, split)) in wanted.iter().enumerate() {
                let motion = motions[mi].name();
                let g_index = first_garment + gi;
                let index = base + slot;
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
                    slots[slot] = Some(rec);
                    continue;
                }
                let unit = group_of[gi].map_or(usize::MAX - gi, |(g, _)| g);
                let job = *job_of.entry((unit, mi)).or_insert_with(|| {
                    pending.push(Vec::new());
                    pending.len() - 1
                });
                pending[job].push(SequenceSlot {
                    slot,
                    gi,
                    mi,
                    record: SequenceRecord {
                        index,
                        garment: g_index,
                        motion,
                        shape: *shape,
                        split,
                        file: None,
                        sha256: None,
                        penetration: None,
                        stretch: None,
                        stretch_per_edge: None,
                        layer_penetration: None,
                        skinned_error: None,
                        skinned_stretch: None,
                        skipped: None,
                    },
                });
            }
        }
        // The jobs run in parallel on rayon's pool (each simulation serial inside, the default);
        // progress is reported from this thread as they finish. They are handed out one at a
        // time as threads come free, longest first: a shape's batch then does not end on one
        // core with an outfit simulation (8,000 vertices and more) still running.
        let shared = ShapeJobs {
            model,
            body: &body,
            garments: &garments,
            groups: &groups,
            group_of: &group_of,
            clips: &clips,
            frames: recipe.frames,
            lead_in: recipe.lead_in_frames,
            params,
            out,
        };
        pending.sort_by_key(|job| std::cmp::Reverse(shared.cost(job)));
        done += stats.reused - reused_before;
        reused_before = stats.reused;
        progress(done, total, "resumed");
        let (tx, rx) = std::sync::mpsc::channel::<Result<Vec<(usize, SequenceRecord, Outcome)>>>();
        let results = std::thread::scope(|scope| -> Result<()> {
            let worker = scope.spawn(|| {
                use rayon::prelude::*;
                pending
                    .into_iter()
                    .par_bridge()
                    .for_each_with(tx, |tx, job| {
                        // Past the deadline or outside the splits asked for, a job is left for a
                        // later run: no file, no record.
                        if limits.leaves(job.iter().map(|s| s.record.split)) {
                            let _ = tx.send(Ok(job
                                .into_iter()
                                .map(|s| {
                                    let mut rec = s.record;
                                    rec.skipped = Some(PENDING.into());
                                    (s.slot, rec, Outcome::Pending)
                                })
                                .collect()));
                            return;
                        }
                        let _ = tx.send(shared.run(job).map(|v| {
                            v.into_iter()
                                .map(|(slot, rec, simulated)| {
                                    let o = if simulated {
                                        Outcome::Simulated
                                    } else {
                                        Outcome::Skipped
                                    };
                                    (slot, rec, o)
                                })
                                .collect()
                        }));
                    });
            });
            for finished in rx {
                for (slot, rec, outcome) in finished? {
                    match outcome {
                        Outcome::Simulated => stats.simulated += 1,
                        Outcome::Skipped => stats.skipped += 1,
                        Outcome::Pending => stats.pending += 1,
                    }
                    done += 1;
                    progress(done, total, &rec.motion);
                    slots[slot] = Some(rec);
                }
            }
            worker.join().expect("the dataset workers do not panic");
            Ok(())
        });
        results?;
        manifest
            .sequences
            .extend(slots.into_iter().map(|s| s.expect("every slot is filled")));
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Pose;

    /// A 120 fps clip whose frame `f` has its root at `f` mm: each pose says where it came from.
    fn numbered_clip(frames: usize) -> RetargetedClip {
        RetargetedClip {
            poses: (0..frames)
                .map(|f| {
                    let mut p = Pose::rest(2);
                    p.root_translation.x = f as f32 * 1e-3;
                    p
                })
                .collect(),
            frame_time: 1.0 / 120.0,
        }
    }

    fn roots(c: &RetargetedClip) -> Vec<f32> {
        c.poses
            .iter()
            .map(|p| (p.root_translation.x * 1e3).round())
            .collect()
    }

    #[test]
    fn a_lead_in_plays_the_motion_before_the_window_and_keeps_the_window() {
        let at30 = DriveParams::default();
        let clip = numbered_clip(400);
        let plain = with_lead_in(&clip, 100, 1.0, 0, &at30);
        assert_eq!(roots(&plain)[..3], [100.0, 101.0, 102.0]);
        // 5 output frames at 30 fps are 20 source frames at 120 fps, from frame 80.
        let led = with_lead_in(&clip, 100, 1.0, 5, &at30);
        assert_eq!(roots(&led)[..2], [80.0, 81.0]);
        assert_eq!(roots(&led)[20..], roots(&plain)[..]);
        // At twice the tempo the same 5 output frames span 40 source frames.
        let fast = with_lead_in(&clip, 100, 2.0, 5, &at30);
        assert_eq!(roots(&fast)[..2], [60.0, 62.0]);
        assert_eq!(
            roots(&fast)[20..],
            roots(&with_lead_in(&clip, 100, 2.0, 0, &at30))[..]
        );
    }

    #[test]
    fn a_window_without_enough_motion_before_it_holds_its_first_pose() {
        let at30 = DriveParams::default();
        let clip = numbered_clip(400);
        // Frame 0 (a cgspeed T-pose) is never played: a window at frame 10 has 9 frames before it.
        let held = with_lead_in(&clip, 10, 1.0, 5, &at30);
        assert_eq!(roots(&held)[..21], [10.0; 21]);
        assert_eq!(
            roots(&held)[20..],
            roots(&with_lead_in(&clip, 10, 1.0, 0, &at30))[..]
        );
        // A tempo whose lead-in is not a whole number of source frames holds too.
        let odd = with_lead_in(&clip, 100, 1.3, 1, &at30);
        assert_eq!(roots(&odd)[..5], [100.0; 5]);
        // A random-pose clip (one more source frame a 30 fps frame at 30 fps).
        let mut thirty = numbered_clip(5);
        thirty.frame_time = 1.0 / 30.0;
        assert_eq!(
            roots(&held_lead_in(thirty, 2, &at30)),
            [0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]
        );
    }

    #[test]
    fn windows_spread_over_the_clip_and_name_their_start() {
        // 2,752 frames at 120 fps, windows of 30 output frames (121 source frames).
        let w = clip_windows(2752, 1.0 / 120.0, 30, 4);
        assert_eq!(w, vec![1, 877, 1754, 2631]);
        assert!(w.iter().all(|&s| s + 121 <= 2752));
        assert_eq!(clip_windows(2752, 1.0 / 120.0, 30, 1), vec![1]);
        // A clip shorter than a window gives one window, from frame 1.
        assert_eq!(clip_windows(50, 1.0 / 120.0, 30, 3), vec![1]);
        let clip = |name: &str, start| MotionSource::Clip {
            name: name.into(),
            path: "x.bvh".into(),
            start,
            mirrored: false,
            tempo: 1.0,
        };
        assert_eq!(clip("01_01", 1).name(), "01_01");
        assert_eq!(clip("01_01", 877).name(), "01_01@877");
        let mirrored = |start| MotionSource::Clip {
            name: "01_01".into(),
            path: "x.bvh".into(),
            start,
            mirrored: true,
            tempo: 1.0,
        };
        assert_eq!(mirrored(1).name(), "01_01~mirror");
        assert_eq!(mirrored(877).name(), "01_01~mirror@877");
        let faster = MotionSource::Clip {
            name: "01_01".into(),
            path: "x.bvh".into(),
            start: 877,
            mirrored: true,
            tempo: 1.25,
        };
        assert_eq!(faster.name(), "01_01~mirror~x1.25@877");
        // A mirrored window of the test clip is still the test clip.
        assert!(
            MotionSource::Clip {
                name: "01_03".into(),
                path: "x.bvh".into(),
                start: 5,
                mirrored: true,
                tempo: 0.8,
            }
            .is_evaluation_clip()
        );
        assert_eq!(MotionSource::Random(3).name(), "random:3");
        assert!(clip("01_03", 877).is_evaluation_clip());
        assert!(!clip("01_01", 1).is_evaluation_clip());
        assert!(!MotionSource::Random(3).is_evaluation_clip());
    }

    #[test]
    fn a_renamed_copy_of_the_test_clip_is_still_the_test_clip() {
        let dir = std::env::temp_dir().join(format!("dc-renamed-clip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let copy = dir.join("walk_renamed.bvh");
        std::fs::copy(crate::assets::pose_clip_path("01_03"), &copy).unwrap();
        let other = dir.join("other.bvh");
        std::fs::copy(crate::assets::pose_clip_path("01_01"), &other).unwrap();
        let clip = |name: &str, path: &std::path::Path| MotionSource::Clip {
            name: name.into(),
            path: path.into(),
            start: 1,
            mirrored: false,
            tempo: 1.0,
        };
        assert!(clip("walk_renamed", &copy).is_evaluation_clip());
        assert!(!clip("other", &other).is_evaluation_clip());
        std::fs::remove_dir_all(dir).ok();
    }
}
