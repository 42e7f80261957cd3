//! A crowd of clothed characters for the headless job, the bench and the examples: a seeded
//! plan (grid placement, body shapes, outfits, clips with time offsets and mirroring), the
//! assets it needs (shaped bodies, prepared garments, retargeted clips, shared between
//! characters that use the same ones), spawning into an `App`, and the checksum of its output.

use crate::deform::{ActiveDeformer, SimulatedDeformer, SkinnedDeformer};
use crate::plugin::headless_app;
use crate::resources::RuntimeConfig;
use crate::{BodyShape, Placement, PoseSource};
use crate::{GarmentFault, GarmentLayer, GarmentMesh, GarmentModel, GarmentOf, GarmentStyle};
use bevy_app::App;
use bevy_ecs::prelude::*;
use deepcloth::body::{BodyModel, MacroParams, ShapedBody};
use deepcloth::garment::BodySurface;
use deepcloth::garment::{PreparedGarment, layer_ranks, prepare};
use deepcloth::motion::{Bvh, RetargetedClip, Retargeter, SourceKind};
use deepcloth::uv::MapResolution;
use deepcloth::{Error, Result};
use deepcloth_nets::residual_smoothing::ResidualSmoothing;
use glam::Vec3;
use rand::{Rng, SeedableRng};
use rayon::prelude::*;
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::sync::Arc;

/// How the garments are deformed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DeformKind {
    /// Linear blend skinning through the binding.
    Skin,
    /// The XPBD simulator.
    Sim,
    /// AnimNet (its model folder given apart).
    Neural,
}

/// The body map resolution of a run: `asked`, or 128; with the neural deformer the model's own
/// (another is refused: the network reads maps of its training resolution only).
pub fn map_resolution(
    deform: DeformKind,
    asked: Option<usize>,
    anim_models: &[std::path::PathBuf],
) -> Result<usize> {
    if deform != DeformKind::Neural {
        return Ok(asked.unwrap_or(128));
    }
    let anim_model = anim_models.first().ok_or_else(|| {
        Error::InvalidArgument("--deform neural needs an --anim-model folder".into())
    })?;
    let run_path = anim_model.join("run.json");
    let bytes = std::fs::read(&run_path).map_err(|e| Error::io(&run_path, e))?;
    let run = deepcloth_nets::animnet_model::read_run(&bytes)
        .map_err(|e| Error::parse(&run_path, deepcloth::error::Place::Whole, e))?;
    match asked {
        Some(r) if r != run.net.res => Err(Error::InvalidArgument(format!(
            "--res {r}: {} reads {}² maps only",
            anim_model.display(),
            run.net.res
        ))),
        _ => Ok(run.net.res),
    }
}

/// Where `--deform neural` finds AnimNet by default: the body-UV model, then the skirt model
/// (comma-separated, as `--anim-model` takes them).
pub const DEFAULT_ANIM_MODEL: &str = "assets/models/animnet,assets/models/animnet_skirt";

/// [`DEFAULT_ANIM_MODEL`]'s folders.
pub fn default_anim_models() -> Vec<std::path::PathBuf> {
    DEFAULT_ANIM_MODEL.split(',').map(Into::into).collect()
}

/// The share of a garment's last AnimNet residual the runtime keeps each frame by default, a
/// garment kind each (`--anim-smooth`): it brings AnimNet's temporal noise down at little or no
/// cost in its error (BENCHMARKS.md, "Residual smoothing" and "Residual smoothing by kind").
pub const DEFAULT_ANIM_SMOOTH: ResidualSmoothing = ResidualSmoothing::DEFAULT;

/// How the neural deformer runs its models.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NeuralOptions {
    /// Parts of a batch burn's forward runs at once on the CPU, one a thread (0: one a thread
    /// of the pool), with `burn_forward`; the CPU kernels split a batch over rayon's threads.
    pub shards: usize,
    /// The share of a garment's last residual kept each frame, by garment kind (0: none).
    pub smooth: ResidualSmoothing,
    /// Run burn's forward pass instead of the CPU kernels (`deepcloth_nets::animnet_cpu`),
    /// which compute the same maps about twice as fast: for comparisons.
    pub burn_forward: bool,
}

impl Default for NeuralOptions {
    fn default() -> Self {
        NeuralOptions {
            shards: 0,
            smooth: DEFAULT_ANIM_SMOOTH,
            burn_forward: false,
        }
    }
}

impl NeuralOptions {
    /// The shards a batch runs in.
    pub fn shards(&self) -> usize {
        match self.shards {
            0 => rayon::current_num_threads(),
            s => s,
        }
    }
}

impl DeformKind {
    /// The deformer of this kind; the neural one loads its models from `anim_models` (flex)
    /// and runs them as `neural` says.
    pub fn deformer(
        self,
        anim_models: &[std::path::PathBuf],
        neural: NeuralOptions,
    ) -> Result<ActiveDeformer> {
        Ok(match self {
            DeformKind::Skin => ActiveDeformer(Box::new(SkinnedDeformer)),
            DeformKind::Sim => ActiveDeformer(Box::new(SimulatedDeformer::new())),
            DeformKind::Neural => {
                let flex = burn::tensor::Device::flex();
                let shards = neural.shards();
                let models = anim_models
                    .iter()
                    .map(|p| {
                        deepcloth_nets::animnet_model::AnimModel::load(p, &flex).map(|m| {
                            let m = m.with_shards(shards);
                            if neural.burn_forward {
                                m.with_burn_cpu()
                            } else {
                                m
                            }
                        })
                    })
                    .collect::<std::result::Result<Vec<_>, _>>()?;
                ActiveDeformer(Box::new(
                    crate::neural_deform::NeuralDeformer::with_models(models)?
                        .with_smoothing(neural.smooth)?,
                ))
            }
        })
    }

    /// The name `--deform` takes.
    pub fn name(self) -> &'static str {
        match self {
            DeformKind::Skin => "skin",
            DeformKind::Sim => "sim",
            DeformKind::Neural => "neural",
        }
    }
}

impl std::str::FromStr for DeformKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "skin" => Ok(DeformKind::Skin),
            "sim" => Ok(DeformKind::Sim),
            "neural" => Ok(DeformKind::Neural),
            _ => Err(Error::InvalidArgument(format!(
                "--deform {s}: use skin, sim or neural"
            ))),
        }
    }
}

/// The clips a crowd draws from (in `assets/poses`).
pub const CROWD_CLIPS: [&str; 3] = ["01_01", "01_03", "Boxing_Toes"];
/// Distinct body shapes at most (characters share them, and their prepared garments).
pub const MAX_SHAPES: usize = 6;
/// Grid spacing across and in depth, metres.
pub const GRID_SPACING: (f32, f32) = (1.6, 1.6);

/// One character of the plan.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrowdCharacter {
    /// Index in the crowd.
    pub index: usize,
    /// Index into [`CrowdPlan::shapes`].
    pub shape: usize,
    /// Outfit name (`assets/garments`).
    pub outfit: String,
    /// Clip: a name in `assets/poses` or a BVH file's path.
    pub clip: String,
    /// Whether the clip is mirrored left to right.
    pub mirrored: bool,
    /// Time offset into the clip, seconds.
    pub offset_s: f64,
    /// Where the character stands.
    pub placement: [f32; 3],
    /// Garments given by their styles, worn instead of the outfit (empty: the outfit).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub styles: Vec<CrowdStyle>,
}

/// A garment of the plan given by its style: the kind and its ParamNet PCA parameters, in
/// sigmas (decoded by the runtime's [`crate::decode_styles`] when spawned).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrowdStyle {
    /// Which style space.
    pub kind: deepcloth::garment::GarmentKind,
    /// Its parameters.
    pub params: Vec<f32>,
}

/// The outfit name of a character dressed in styles.
pub const STYLED_OUTFIT: &str = "styles";

/// A seeded crowd.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CrowdPlan {
    /// Body shapes (half leaning female, half male).
    pub shapes: Vec<MacroParams>,
    /// Characters.
    pub characters: Vec<CrowdCharacter>,
    /// The seed.
    pub seed: u64,
}

/// What a crowd's characters are drawn from, where not the committed assets.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CrowdPools {
    /// Outfit names, or paths of outfits' `.mhclo`/`.obj` files, drawn for every shape alike
    /// (empty: the committed outfits, chosen by each shape's gender).
    pub outfits: Vec<String>,
    /// Clip names in `assets/poses` or BVH files' paths (empty: [`CROWD_CLIPS`]).
    pub clips: Vec<String>,
}

/// Draws a crowd of `n` characters: shapes, outfits that suit each shape's gender, clips with
/// random time offsets and mirroring, placed on a centred grid.
pub fn plan_crowd(n: usize, seed: u64) -> Result<CrowdPlan> {
    plan_crowd_from(n, seed, &CrowdPools::default())
}

/// [`plan_crowd`] drawing outfits and clips from `pools`. A pool given leaves every other draw
/// as it was: the same seed gives the same shapes, placements, offsets and mirroring.
pub fn plan_crowd_from(n: usize, seed: u64, pools: &CrowdPools) -> Result<CrowdPlan> {
    if n == 0 {
        return Err(Error::InvalidArgument("a crowd needs a character".into()));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let shapes: Vec<MacroParams> = (0..n.min(MAX_SHAPES))
        .map(|k| MacroParams {
            gender: if k % 2 == 0 {
                rng.random_range(0.0..0.3)
            } else {
                rng.random_range(0.7..1.0)
            },
            age: rng.random_range(0.4..0.7),
            muscle: rng.random_range(0.3..0.7),
            weight: rng.random_range(0.3..0.7),
            height: rng.random_range(0.3..0.8),
            ..MacroParams::default()
        })
        .collect();
    let committed = deepcloth::assets::outfit_names();
    let (female, male): (Vec<&String>, Vec<&String>) =
        committed.iter().partition(|o| o.starts_with("female"));
    let given: Vec<&String> = pools.outfits.iter().collect();
    let clips: Vec<String> = if pools.clips.is_empty() {
        CROWD_CLIPS.iter().map(|c| c.to_string()).collect()
    } else {
        pools.clips.clone()
    };
    if given.is_empty() && (female.is_empty() || male.is_empty()) {
        return Err(Error::MissingAsset {
            path: deepcloth::assets::garments_dir(),
            hint: "the crowd needs female and male outfits in assets/garments".into(),
        });
    }
    let cols = (n as f32).sqrt().ceil() as usize;
    let rows = n.div_ceil(cols);
    let characters = (0..n)
        .map(|i| {
            let shape = i % shapes.len();
            let pool = if !given.is_empty() {
                &given
            } else if shapes[shape].gender < 0.5 {
                &female
            } else {
                &male
            };
            let outfit = pool[(i / 2 + rng.random_range(0..pool.len())) % pool.len()].clone();
            let clip = clips[rng.random_range(0..clips.len())].clone();
            let (c, r) = (i % cols, i / cols);
            CrowdCharacter {
                index: i,
                shape,
                outfit,
                clip,
                mirrored: rng.random_bool(0.5),
                offset_s: rng.random_range(0.0..1.0),
                placement: [
                    (c as f32 - (cols - 1) as f32 * 0.5) * GRID_SPACING.0,
                    0.0,
                    (r as f32 - (rows - 1) as f32 * 0.5) * GRID_SPACING.1,
                ],
                styles: Vec::new(),
            }
        })
        .collect();
    Ok(CrowdPlan {
        shapes,
        characters,
        seed,
    })
}

/// One prepared garment with its layer plan.
#[derive(Debug, Clone)]
pub struct CrowdGarment {
    /// The garment on its shape.
    pub prepared: Arc<PreparedGarment>,
    /// Its layer (none for cylindrical garments).
    pub layer: Option<GarmentLayer>,
}

/// What a plan needs, each thing built once and shared.
#[derive(Debug, Clone)]
pub struct CrowdAssets {
    /// Shaped bodies, one a shape.
    pub bodies: Vec<Arc<ShapedBody>>,
    /// Garments by (shape, outfit).
    pub garments: BTreeMap<(usize, String), Vec<CrowdGarment>>,
    /// In-place clips by (shape, clip, mirrored); the offset fraction scales their duration.
    pub clips: BTreeMap<(usize, String, bool), Arc<RetargetedClip>>,
    /// The map resolution the garments' layer plans are made at: the runtime's must be it.
    pub res: MapResolution,
}

impl CrowdAssets {
    /// Shapes the bodies, prepares each (shape, outfit) and retargets each (shape, clip) the
    /// plan uses, in parallel (this runs before the app, not inside a system).
    pub fn load(model: &BodyModel, plan: &CrowdPlan, res: MapResolution) -> Result<Self> {
        let bodies: Vec<Arc<ShapedBody>> = plan
            .shapes
            .par_iter()
            .map(|p| model.shape(p).map(Arc::new))
            .collect::<Result<_>>()?;
        let surfaces: Vec<BodySurface> = bodies
            .par_iter()
            .map(|b| BodySurface::new(model, b))
            .collect();
        let mut outfit_keys: Vec<(usize, String)> = plan
            .characters
            .iter()
            .filter(|c| c.styles.is_empty())
            .map(|c| (c.shape, c.outfit.clone()))
            .collect();
        outfit_keys.sort();
        outfit_keys.dedup();
        let garments = outfit_keys
            .into_par_iter()
            .map(|(s, o)| {
                let prepared = prepare(&o, model, &bodies[s], &surfaces[s])?;
                let ranks = layer_ranks(&prepared.iter().collect::<Vec<_>>());
                let gs = prepared
                    .into_iter()
                    .zip(ranks)
                    .map(|(p, rank)| {
                        let layer = GarmentLayer::of(&p, rank, &surfaces[s], res);
                        CrowdGarment {
                            prepared: Arc::new(p),
                            layer,
                        }
                    })
                    .collect();
                Ok(((s, o), gs))
            })
            .collect::<Result<BTreeMap<_, _>>>()?;
        let mut clip_names: Vec<&str> = plan.characters.iter().map(|c| c.clip.as_str()).collect();
        clip_names.sort();
        clip_names.dedup();
        let bvhs: BTreeMap<&str, Bvh> = clip_names
            .iter()
            .map(|&c| {
                let path = deepcloth::assets::clip_path(c);
                if !path.exists() {
                    return Err(Error::MissingAsset {
                        path,
                        hint: "a crowd's clip is a name in assets/poses or a BVH file".into(),
                    });
                }
                Ok((c, Bvh::read(&path)?))
            })
            .collect::<Result<_>>()?;
        let mut clip_keys: Vec<(usize, String, bool)> = plan
            .characters
            .iter()
            .map(|c| (c.shape, c.clip.clone(), c.mirrored))
            .collect();
        clip_keys.sort();
        clip_keys.dedup();
        let clips = clip_keys
            .into_par_iter()
            .map(|(s, c, m)| {
                let clip = in_place_clip(&bvhs[c.as_str()], &bodies[s].skeleton, m)?;
                Ok(((s, c, m), Arc::new(clip)))
            })
            .collect::<Result<BTreeMap<_, _>>>()?;
        Ok(CrowdAssets {
            bodies,
            garments,
            clips,
            res,
        })
    }
}

/// Clip `bvh` retargeted onto `skeleton`, in place, mirrored if asked: how every character
/// plays a clip.
pub fn in_place_clip(
    bvh: &Bvh,
    skeleton: &deepcloth::rig::Skeleton,
    mirrored: bool,
) -> Result<RetargetedClip> {
    let rt = Retargeter::for_clip(bvh, skeleton)?;
    let mut clip = rt.clip(bvh)?;
    // Frame 0 of the cgspeed CMU files is a T-pose reference, not motion.
    if clip.poses.len() > 2 && rt.map.kind == SourceKind::Cmu {
        clip.poses.remove(0);
    }
    let clip = clip.in_place();
    if mirrored {
        clip.mirrored(skeleton)
    } else {
        Ok(clip)
    }
}

/// The entities of a spawned crowd, in plan order.
#[derive(Debug, Clone, Default)]
pub struct CrowdEntities {
    /// (body, its garments inner to outer as spawned) a character.
    pub characters: Vec<(Entity, Vec<Entity>)>,
}

/// Spawns every character of `plan` (body, pose source, placement, garments) into `world`: an
/// outfit's prepared garments, or styled garments ([`GarmentStyle`]) that the runtime decodes
/// on the first frame. Refused when the world's [`RuntimeConfig`] renders maps at another resolution than the
/// assets' layer plans were made at (their maps would never line up).
pub fn spawn_crowd(
    world: &mut World,
    plan: &CrowdPlan,
    assets: &CrowdAssets,
) -> Result<CrowdEntities> {
    if let Some(config) = world.get_resource::<RuntimeConfig>()
        && config.map_resolution != assets.res
    {
        return Err(Error::InvalidArgument(format!(
            "the crowd's garments are planned at {}² but the runtime renders {}² maps: load the assets at the runtime's map_resolution",
            assets.res.texels(),
            config.map_resolution.texels()
        )));
    }
    let mut out = CrowdEntities::default();
    for c in &plan.characters {
        let clip = assets.clips[&(c.shape, c.clip.clone(), c.mirrored)].clone();
        let offset = c.offset_s * clip.duration();
        let body = world
            .spawn((
                BodyShape(assets.bodies[c.shape].clone()),
                PoseSource::Clip {
                    clip,
                    offset,
                    looping: true,
                },
                Placement(Vec3::from_array(c.placement)),
            ))
            .id();
        let garments = if c.styles.is_empty() {
            assets.garments[&(c.shape, c.outfit.clone())]
                .iter()
                .map(|g| {
                    let mut e = world.spawn((GarmentOf(body), GarmentModel(g.prepared.clone())));
                    if let Some(layer) = &g.layer {
                        e.insert(layer.clone());
                    }
                    e.id()
                })
                .collect()
        } else {
            c.styles
                .iter()
                .map(|s| {
                    let style = GarmentStyle {
                        kind: s.kind,
                        params: s.params.clone(),
                    };
                    world.spawn((GarmentOf(body), style)).id()
                })
                .collect()
        };
        out.characters.push((body, garments));
    }
    Ok(out)
}

/// An app with the plugin (two compute threads, as on a 2-core machine) and the deformer.
pub fn crowd_app(model: &BodyModel, config: RuntimeConfig, deformer: ActiveDeformer) -> App {
    let mut app = headless_app(model, config);
    app.insert_resource(deformer);
    app
}

/// Quantization of the output checksum: 0.1 mm.
pub const CHECKSUM_QUANTUM_M: f32 = 1e-4;

/// Hashes the final vertex buffers of every garment of the crowd (positions quantized to
/// [`CHECKSUM_QUANTUM_M`]), in plan order, into `hasher`; one call a frame.
pub fn hash_frame(world: &World, crowd: &CrowdEntities, hasher: &mut Sha256) {
    for (_, garments) in &crowd.characters {
        for &g in garments {
            let Some(mesh) = world.get::<GarmentMesh>(g) else {
                continue;
            };
            hasher.update((mesh.positions.len() as u64).to_le_bytes());
            for p in &mesh.positions {
                for x in p.to_array() {
                    hasher.update(((x / CHECKSUM_QUANTUM_M).round() as i32).to_le_bytes());
                }
            }
        }
    }
}

/// The first 16 hex digits of a checksum.
pub fn checksum_hex(hasher: Sha256) -> String {
    hasher.finalize()[..8]
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The garments every character of a spawned crowd wears, in spawn order (what its exports
/// draw); styled garments once they are decoded. A garment with no model (a style that failed
/// to decode) is refused, naming the character and why.
pub fn crowd_dressing(
    world: &World,
    crowd: &CrowdEntities,
) -> Result<Vec<Vec<Arc<PreparedGarment>>>> {
    crowd
        .characters
        .iter()
        .enumerate()
        .map(|(ci, (_, garments))| {
            garments
                .iter()
                .map(|&g| match world.get::<GarmentModel>(g) {
                    Some(m) => Ok(m.0.clone()),
                    None => {
                        let why = world
                            .get::<GarmentFault>(g)
                            .and_then(|f| f.0.as_ref())
                            .map_or("not decoded yet".to_string(), |f| f.to_string());
                        Err(Error::InvalidArgument(format!(
                            "character {ci}: a styled garment has no mesh: {why}"
                        )))
                    }
                })
                .collect()
        })
        .collect()
}

/// Dresses every character of `plan` in garments drawn from style spaces, `(kind, number of
/// style parameters)` each: a jumpsuit, or a top and a bottom (trousers or a skirt, whichever
/// spaces are given), every parameter uniform within ±1 sigma. The draw has its own seeded
/// stream, so the rest of the plan is that of the same seed.
pub fn dress_in_random_styles(
    plan: &mut CrowdPlan,
    spaces: &[(deepcloth::garment::GarmentKind, usize)],
) -> Result<()> {
    use deepcloth::garment::GarmentKind;
    let of = |kinds: &[GarmentKind]| -> Vec<(GarmentKind, usize)> {
        spaces
            .iter()
            .copied()
            .filter(|(k, _)| kinds.contains(k))
            .collect()
    };
    let tops = of(&[GarmentKind::Upper]);
    let bottoms = of(&[GarmentKind::Lower, GarmentKind::Skirt]);
    let suits = of(&[GarmentKind::Jumpsuit]);
    if (tops.is_empty() || bottoms.is_empty()) && suits.is_empty() {
        return Err(Error::InvalidArgument(
            "random styles need a top's and a bottom's style space, or a jumpsuit's".into(),
        ));
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(plan.seed ^ 0x5354_594C_4553);
    for c in &mut plan.characters {
        let suit =
            !suits.is_empty() && (tops.is_empty() || bottoms.is_empty() || rng.random_bool(0.25));
        let picks = if suit {
            vec![suits[0]]
        } else {
            vec![tops[0], bottoms[rng.random_range(0..bottoms.len())]]
        };
        c.styles = picks
            .into_iter()
            .map(|(kind, n)| CrowdStyle {
                kind,
                params: (0..n).map(|_| rng.random_range(-1.0..=1.0)).collect(),
            })
            .collect();
        c.outfit = STYLED_OUTFIT.into();
    }
    Ok(())
}

/// Garments of a character, by entity, for reports.
pub fn garment_names(world: &World, garments: &[Entity]) -> Vec<String> {
    garments
        .iter()
        .filter_map(|&g| world.get::<GarmentModel>(g))
        .map(|m| m.0.garment.name.clone())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crowd_drawn_from_given_outfits_and_clips_uses_only_those_and_the_rest_is_unchanged() {
        let outfits = vec!["male_worksuit01".to_string(), "a/b.mhclo".to_string()];
        let clips = vec!["01_03".to_string(), "c/d.bvh".to_string()];
        let pools = CrowdPools {
            outfits: outfits.clone(),
            clips: clips.clone(),
        };
        let plan = plan_crowd_from(9, 3, &pools).unwrap();
        for (pool, of) in [(&outfits, 0), (&clips, 1)] {
            let pick = |c: &CrowdCharacter| {
                if of == 0 {
                    c.outfit.clone()
                } else {
                    c.clip.clone()
                }
            };
            assert!(plan.characters.iter().all(|c| pool.contains(&pick(c))));
            assert!(
                pool.iter()
                    .all(|o| plan.characters.iter().any(|c| &pick(c) == o))
            );
        }
        // Everything else is the plan of the same seed.
        let default = plan_crowd(9, 3).unwrap();
        assert_eq!(
            default,
            plan_crowd_from(9, 3, &CrowdPools::default()).unwrap()
        );
        assert!(
            default
                .characters
                .iter()
                .all(|c| CROWD_CLIPS.contains(&c.clip.as_str()))
        );
        for (a, b) in plan.characters.iter().zip(&default.characters) {
            assert_eq!(
                (a.shape, a.placement, a.mirrored, a.offset_s),
                (b.shape, b.placement, b.mirrored, b.offset_s)
            );
        }
    }

    #[test]
    fn random_styles_dress_everyone_within_one_sigma_and_leave_the_rest_of_the_plan() {
        use deepcloth::garment::GarmentKind::{Jumpsuit, Lower, Skirt, Upper};
        let plain = plan_crowd(12, 5).unwrap();
        let mut styled = plain.clone();
        dress_in_random_styles(&mut styled, &[(Upper, 5), (Lower, 4), (Skirt, 3)]).unwrap();
        let mut bottoms = std::collections::BTreeSet::new();
        for (a, b) in styled.characters.iter().zip(&plain.characters) {
            assert_eq!(
                (a.shape, &a.clip, a.placement),
                (b.shape, &b.clip, b.placement)
            );
            assert_eq!(a.outfit, STYLED_OUTFIT);
            assert_eq!(a.styles.len(), 2);
            assert_eq!(a.styles[0].kind, Upper);
            assert_eq!(a.styles[0].params.len(), 5);
            bottoms.insert(a.styles[1].kind.name());
            assert!(
                a.styles
                    .iter()
                    .flat_map(|s| &s.params)
                    .all(|x| x.abs() <= 1.0)
            );
        }
        assert_eq!(bottoms.len(), 2, "trousers and skirts are both drawn");
        // A jumpsuit's space alone dresses everyone in one; a top alone cannot.
        dress_in_random_styles(&mut styled, &[(Jumpsuit, 3)]).unwrap();
        assert!(styled.characters.iter().all(|c| c.styles.len() == 1));
        assert!(dress_in_random_styles(&mut styled, &[(Upper, 5)]).is_err());
    }
}
