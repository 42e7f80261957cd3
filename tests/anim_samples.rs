//! The sampled dataset recipe end to end on a tiny draw (a style garment, a real outfit, a
//! CC_Base clip, CMU 01_03 for test), and AnimNet's samples rendered from its frames: the
//! target and skinned shift maps read back at the vertices' UVs give the stored and skinned
//! garments.

use deepcloth::body::{BodyModel, MeshId};
use deepcloth::dataset::AnimDataset;
use deepcloth::dataset::{ClipSource, Sampling};
use deepcloth::dataset::{DatasetRecipe, generate};
use deepcloth::uv::{
    BodyHistory, BodyUvRaster, MOTION_CHANNELS, MOTION_LAGS_S, MapResolution, MaskEncoding,
    VELOCITY_SCALE_MPS,
};
use glam::{Quat, Vec3};
use std::path::Path;

#[test]
fn a_sampled_dataset_gives_animnet_samples_that_read_back_to_its_frames() {
    let model = BodyModel::load_default().unwrap();
    let out = std::env::temp_dir().join(format!("dc-anim-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/cc_base_002_01_first16.bvh");
    let recipe = DatasetRecipe {
        garments: "style/upper_train_0003,style/lower_train_0001,female_casualsuit02".into(),
        motions: Vec::new(),
        frames: 3,
        shapes: 2,
        seed: 5,
        command: "test".into(),
        sampling: Some(Sampling {
            samples: 3,
            test_samples: 1,
            train_clips: vec![ClipSource::read(&fixture).unwrap()],
            test_clips: vec![
                ClipSource::read(&deepcloth::assets::pose_clip_path("01_03")).unwrap(),
            ],
            random_share: 0.34,
            mirror_share: 0.0,
            tempo: (1.0, 1.0),
        }),
        keep_contact_sides: false,
        lead_in_frames: 0,
    };
    let (manifest, stats) = generate(&recipe, &model, &out, &mut |_, _, _| {}).unwrap();
    let skipped: Vec<_> = manifest
        .sequences
        .iter()
        .filter_map(|s| s.skipped.clone())
        .collect();
    assert_eq!(stats.skipped, 0, "{skipped:?}");
    let tests: Vec<_> = manifest
        .sequences
        .iter()
        .filter(|s| s.split == deepcloth::dataset::Split::Test)
        .collect();
    assert!(!tests.is_empty() && tests.iter().all(|s| s.motion.starts_with("01_03@")));
    assert!(
        manifest.recipe["sampling"]["train_clips"][0]["sha256"]
            .as_str()
            .is_some_and(|s| s.len() == 64)
    );

    let res = MapResolution::from_texels(64).unwrap();
    let mut data = AnimDataset::open(&out, &model, res, MaskEncoding::BiDistance).unwrap();
    let all = data.sequences(None, None);
    assert!(!all.is_empty());
    let r = 64;
    for &i in &all {
        let seq = data.read(i).unwrap();
        data.garment(seq.garment, &seq.shape).unwrap();
        let frame = data.render_frame(&seq, 2).unwrap();
        let sample = frame.sample.clone();
        assert_eq!(sample.body.len(), 3 * r * r);
        assert_eq!(sample.target.len(), 3 * r * r);
        assert_eq!(sample.rest.len(), 2 * r * r);
        let garment = data.garment(seq.garment, &seq.shape).unwrap().clone();
        let body = &data.bodies[garment.body].1;
        let prep = &garment.prep;
        // Normals are unit length under the garment (its dilation ring may reach past the
        // body's own).
        for t in 0..r * r {
            assert_eq!(
                sample.region[t] > 0.0,
                garment.maps.layout().coverage()[t] > 0
            );
            if garment.maps.layout().coverage()[t] == 1 {
                let n = glam::Vec3::new(
                    sample.body[t],
                    sample.body[r * r + t],
                    sample.body[2 * r * r + t],
                );
                assert!((n.length() - 1.0).abs() < 1e-3, "texel {t}: normal {n}");
            }
        }
        // The maps read back at the vertices' UVs: the stored offsets and the skinned ones,
        // to what a 64² map (a texel is about 23 mm) holds of them.
        let mean_gap = |a: &[glam::Vec3], b: &[glam::Vec3]| {
            a.iter().zip(b).map(|(x, y)| x.distance(*y)).sum::<f32>() / a.len() as f32
        };
        let layout = garment.maps.layout();
        let target = layout.read(prep, &sample.target);
        let stored = mean_gap(&target, &seq.offsets[2]);
        let skinned = frame.skinned.clone();
        let read_skinned = mean_gap(&layout.read(prep, &sample.skinned), &skinned);
        let name = &data.manifest.garments[seq.garment].name;
        // Every garment's bulk reads back within millimetres. Mean figures hold for the
        // one-piece style garments only: a real outfit's separate pieces (the shorts' belt)
        // share texels with the piece under them, and the map follows the outer one.
        let mut per_vertex: Vec<f32> = target
            .iter()
            .zip(&seq.offsets[2])
            .map(|(a, b)| a.distance(*b))
            .collect();
        per_vertex.sort_by(f32::total_cmp);
        let median = per_vertex[per_vertex.len() / 2];
        assert!(median < 0.003, "{name}: median read-back {median} m");
        if name.starts_with("style/") {
            assert!(
                stored < 0.005,
                "{name}: target map reads {stored} m off the frame"
            );
            assert!(
                read_skinned < 0.004,
                "{name}: skinned map reads {read_skinned} m off"
            );
        }
        // Skinned offsets rebuilt in the world are the garment skinned through its binding.
        let posed = &frame.posed;
        let rf = posed.root;
        let pb = posed.mesh_positions(&model, MeshId::Body);
        let tris = &model.mesh(MeshId::Body).triangles;
        let world: Vec<glam::Vec3> = prep
            .correspondences
            .iter()
            .zip(&skinned)
            .map(|(c, o)| {
                let [a, b, d] = tris[c.triangle as usize].map(|i| pb[i as usize]);
                a * c.bary.x + b * c.bary.y + d * c.bary.z + rf.heading * *o
            })
            .collect();
        let direct = prep.skinned(body, &posed.skeleton);
        assert!(mean_gap(&world, &direct) < 1e-5, "{name}");
    }

    // A garment made afresh for another wearer: on its own wearer it is the stored one; on a
    // heavier body it is another (not refused: the stored garment is of its own wearer).
    let seq = data.read(all[0]).unwrap();
    let worn = data.garment(seq.garment, &seq.shape).unwrap().clone();
    let again = data.garment_on(seq.garment, &seq.shape).unwrap();
    assert_eq!(again.prep.rest, worn.prep.rest);
    assert_eq!(again.rest.data, worn.rest.data);
    let heavier = deepcloth::body::MacroParams {
        weight: (seq.shape.weight + 0.4).min(1.0),
        ..seq.shape
    };
    let made = data.garment_on(seq.garment, &heavier).unwrap();
    assert_eq!(data.bodies[made.body].0, heavier);
    assert_ne!(made.rest.data, worn.rest.data);

    // With motion, the body input carries the motion maps after the same normals: zero at
    // the first frame (nothing before it), what the poses before give later.
    let seq = data.read(all[0]).unwrap();
    let plain = data.sample(&seq, 2).unwrap();
    let data = data.with_motion(true);
    let first = data.sample(&seq, 0).unwrap();
    assert_eq!(first.body.len(), (3 + MOTION_CHANNELS) * r * r);
    assert!(first.body[3 * r * r..].iter().all(|v| *v == 0.0));
    let moving = data.sample(&seq, 2).unwrap();
    assert_eq!(moving.body[..3 * r * r], plain.body[..]);
    assert!(moving.body[3 * r * r..].iter().any(|v| v.abs() > 1e-3));

    // The loss weighs texels by the region unless asked to weigh vertices: then each texel
    // by the bilinear weights with which the garment's vertices read it, in the region only,
    // summing to the vertex count, and nothing else in the sample changes.
    assert_eq!(plain.loss_weights, plain.region);
    let data = data.with_vertex_weights(true);
    let weighted = data.sample(&seq, 2).unwrap();
    assert_eq!(weighted.body, moving.body);
    assert_eq!(
        (&weighted.target, &weighted.region),
        (&plain.target, &plain.region)
    );
    let vertices = data.prepared(seq.garment).unwrap().prep.rest.len();
    let total: f32 = weighted.loss_weights.iter().sum();
    assert!(
        (total - vertices as f32).abs() < 1e-2 * vertices as f32,
        "{total} for {vertices}"
    );
    assert!(
        (0..r * r).all(|t| weighted.loss_weights[t] == 0.0 || weighted.region[t] > 0.0),
        "a vertex reads a texel outside the region"
    );
    assert_ne!(weighted.loss_weights, weighted.region);

    // A stored garment that today's code prepares differently (here another garment's file
    // put in its place) sets its sequences aside, and the rest of the dataset stays usable.
    let garments = &manifest.garments;
    let used = manifest.sequences[all[0]].garment;
    let other = (0..garments.len())
        .find(|&g| garments[g].kind != garments[used].kind)
        .unwrap();
    std::fs::copy(
        out.join(&garments[other].file),
        out.join(&garments[used].file),
    )
    .unwrap();
    let mut data = AnimDataset::open(&out, &model, res, MaskEncoding::BiDistance).unwrap();
    let aside = data.set_aside_changed(None).unwrap();
    assert_eq!(aside.len(), 1, "{aside:?}");
    assert_eq!(aside[0].garment, garments[used].name);
    assert!(
        aside[0].reason.contains("regenerate"),
        "{}",
        aside[0].reason
    );
    let left = data.sequences(None, None);
    let of_used = all
        .iter()
        .filter(|&&i| manifest.sequences[i].garment == used)
        .count();
    assert_eq!(left.len() + of_used, all.len());
    assert_eq!(aside[0].sequences, of_used);
    assert!(left.iter().all(|&i| manifest.sequences[i].garment != used));
    std::fs::remove_dir_all(out).ok();
}

#[test]
fn motion_maps_are_the_root_frame_velocity_of_the_body_surface() {
    let model = BodyModel::load_default().unwrap();
    let res = MapResolution::from_texels(64).unwrap();
    let raster = BodyUvRaster::new(&model, res);
    let rest = model.shape(&Default::default()).unwrap();
    let now: Vec<Vec3> = rest.mesh_rest(MeshId::Body).to_vec();
    // The body moved 0.1 m along +X over the last lag and 0.2 m over the second; the root
    // frame faces along world +X (a quarter turn about +Y takes +Z to +X), so in it the body
    // moves forward, along +Z.
    let before: Vec<Vec3> = now.iter().map(|p| *p - Vec3::X * 0.1).collect();
    let older: Vec<Vec3> = now.iter().map(|p| *p - Vec3::X * 0.2).collect();
    let heading = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let maps = raster.render_motion(&now, &[&before, &older], &MOTION_LAGS_S, heading);
    let n = 64 * 64;
    assert_eq!(maps.len(), MOTION_CHANNELS * n);
    let expect = [0.1 / MOTION_LAGS_S[0], 0.2 / MOTION_LAGS_S[1]].map(|v| v / VELOCITY_SCALE_MPS);
    for t in 0..n {
        if raster.plan.coverage[t] == 0 {
            assert!((0..MOTION_CHANNELS).all(|c| maps[c * n + t] == 0.0));
            continue;
        }
        for (lag, e) in expect.iter().enumerate() {
            let v = Vec3::new(
                maps[(3 * lag) * n + t],
                maps[(3 * lag + 1) * n + t],
                maps[(3 * lag + 2) * n + t],
            );
            assert!(
                (v - Vec3::new(0.0, 0.0, *e)).length() < 1e-3 * e,
                "texel {t} lag {lag}: {v}"
            );
        }
    }
    // The runtime's history gives the same maps from frames pushed at 30 fps.
    let mut history = BodyHistory::default();
    for k in 0..=4 {
        let d = 0.2 - 0.05 * k as f32; // 0.2 m behind four frames ago, where it is now
        let p: Vec<Vec3> = now.iter().map(|p| *p - Vec3::X * d).collect();
        history.push(k as f64 / 30.0, &p);
    }
    let from_history = history.motion(&raster, heading, &MOTION_LAGS_S);
    let linear = [0.05 / MOTION_LAGS_S[0], 0.2 / MOTION_LAGS_S[1]].map(|v| v / VELOCITY_SCALE_MPS);
    for t in (0..n).filter(|&t| raster.plan.coverage[t] == 1) {
        for (lag, e) in linear.iter().enumerate() {
            let z = from_history[(3 * lag + 2) * n + t];
            assert!(
                (z - e).abs() < 1e-3 * e.max(1.0),
                "texel {t} lag {lag}: {z} against {e}"
            );
        }
    }
}
