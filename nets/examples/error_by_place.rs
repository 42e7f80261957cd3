//! Where on the body AnimNet's error against the simulation lies: by body part a garment vertex is bound to and by its distance from the body chart's border (a UV seam), beside skinning's error at the same vertices.
//!
//! `cargo run --release -p deepcloth-nets --example error_by_place -- MODEL DATA[,DATA…] [test|val|train|all] [SMOOTH_UPPER]`
//! prints, a kind a block, for each body part and each band of border distance (texels at
//! the model's resolution): the share of the kind's vertex-frames, the network's and
//! skinning's mean error (mm), their ratio, and the share of the network's total error. A part
//! that holds far more of the error than of the vertices, or a ratio far above the kind's, is
//! where the network fails.

use burn::prelude::*;
use deepcloth::body::{BodyModel, MeshId};
use deepcloth::dataset::{AnimDataset, Split};
use deepcloth::garment::GarmentKind;
use deepcloth::uv::{
    BodyUvRaster, MapResolution, MaskEncoding, distance_transform, sample_bilinear,
};
use deepcloth_nets::animnet_eval::evaluate_sequence;
use deepcloth_nets::animnet_model::AnimModel;
use std::collections::BTreeMap;

/// A coarse body part from a bone's name (the hm08 rig's: `LeftUpLeg`, `RightForeArm`…).
fn part(bone: &str) -> &'static str {
    let left = bone.starts_with("Left");
    let limb = |l: &'static str, r: &'static str| if left { l } else { r };
    if bone.contains("ForeArm") || bone.contains("Hand") {
        limb("forearm L", "forearm R")
    } else if bone.contains("Arm") || bone.contains("Shoulder") {
        limb("upper arm L", "upper arm R")
    } else if bone.contains("UpLeg") {
        limb("thigh L", "thigh R")
    } else if bone.contains("Leg") || bone.contains("Foot") || bone.contains("Toe") {
        limb("shin L", "shin R")
    } else if bone.contains("Hips") {
        "hips"
    } else if bone.contains("Neck") || bone.contains("Head") {
        "neck"
    } else {
        "spine"
    }
}

/// Border-distance band of a vertex, texels.
fn band(d: f32) -> &'static str {
    match d {
        d if d < 1.0 => "border <1",
        d if d < 2.0 => "border 1-2",
        d if d < 4.0 => "border 2-4",
        _ => "border 4+",
    }
}

/// (vertex-frames, Σ network error, Σ skinned error), metres.
type Tally = (usize, f64, f64);

fn main() -> deepcloth::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(model_dir), Some(data)) = (args.first(), args.get(1)) else {
        eprintln!("usage: error_by_place MODEL DATA[,DATA…] [test|val|train|all] [SMOOTH_UPPER]");
        std::process::exit(2);
    };
    let split = Split::parse_or_all(args.get(2).map(String::as_str).unwrap_or("test"))?;
    let smooth_upper: f32 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.7);
    let device = Device::flex();
    let model = AnimModel::load(model_dir.as_ref(), &device)
        .map_err(|e| deepcloth::Error::InvalidArgument(e.to_string()))?
        .with_shards(rayon::current_num_threads());
    let res = MapResolution::from_texels(model.run.net.res)?;
    let encoding = MaskEncoding::parse(&model.run.data.encoding, model.run.data.tau)?;
    let body_model = BodyModel::load_default()?;
    // Which texels lie on the chart is the raster plan's, whatever the pose: one border map.
    let on_body: Vec<bool> = BodyUvRaster::new(&body_model, res)
        .plan
        .coverage
        .iter()
        .map(|&c| c == 1)
        .collect();
    let border = distance_transform(&on_body, res.texels(), res.texels());
    let bones = body_model.triangle_bones(MeshId::Body);
    let mut tallies: BTreeMap<(String, &'static str), Tally> = BTreeMap::new();
    for dir in data.split(',') {
        let mut set = model.run.net.body_inputs_of(AnimDataset::open(
            dir.as_ref(),
            &body_model,
            res,
            encoding,
        )?);
        set.set_aside_changed(None)?;
        for i in set.sequences(split, None) {
            let seq = set.read(i)?;
            let kind = set.kind(seq.garment).expect("a listed garment");
            if kind == GarmentKind::Skirt {
                continue;
            }
            let keep = if kind == GarmentKind::Upper {
                smooth_upper
            } else {
                0.0
            };
            let fig = evaluate_sequence(&model, None, &mut set, &seq, keep)
                .map_err(|e| deepcloth::Error::InvalidArgument(e.to_string()))?;
            let garment = set.garment(seq.garment, &seq.shape)?.clone();
            let names = set.bodies[garment.body].1.skeleton.names.clone();
            let places: Vec<(&'static str, &'static str)> = garment
                .prep
                .correspondences
                .iter()
                .map(|c| {
                    let bone = &names[bones[c.triangle as usize] as usize];
                    (
                        part(bone),
                        band(sample_bilinear(&border, res.texels(), c.uv)),
                    )
                })
                .collect();
            let n = places.len();
            for f in 0..seq.poses.len() {
                let skinned = set.render_frame(&seq, f)?.skinned;
                for v in 0..n {
                    let net = fig.errors[f * n + v] as f64;
                    let skin = skinned[v].distance(seq.offsets[f][v]) as f64;
                    for key in [places[v].0, places[v].1, "all"] {
                        let t = tallies.entry((kind.name().to_string(), key)).or_default();
                        t.0 += 1;
                        t.1 += net;
                        t.2 += skin;
                    }
                }
            }
        }
    }
    println!("kind place vertex_share net_mm skinned_mm ratio error_share");
    for ((kind, place), (count, net, skin)) in &tallies {
        let all = tallies[&(kind.clone(), "all")];
        println!(
            "{kind} {place:>12} {:5.1} % {:6.2} {:6.2} {:.3} {:5.1} %",
            100.0 * *count as f64 / all.0 as f64,
            net / *count as f64 * 1e3,
            skin / *count as f64 * 1e3,
            net / skin,
            100.0 * net / all.1,
        );
    }
    Ok(())
}
