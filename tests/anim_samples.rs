//! The sampled dataset recipe end to end on a tiny draw (a style garment, a real outfit, a
//! CC_Base clip, CMU 01_03 for test), and AnimNet's samples rendered from its frames: the
//! target and skinned shift maps read back at the vertices' UVs give the stored and skinned
//! garments.

use deepcloth::body::{BodyModel, MeshId, SkinningMethod};
use deepcloth::dataset::anim_samples::{AnimDataset, read_shifts, skinned_shifts};
use deepcloth::dataset::sampling::{ClipSource, Sampling};
use deepcloth::dataset::{DatasetRecipe, generate};
use deepcloth::uv::{MapResolution, MaskEncoding};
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
        }),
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
        .filter(|s| s.split == "test")
        .collect();
    assert!(!tests.is_empty() && tests.iter().all(|s| s.motion.starts_with("01_03@")));
    assert!(
        manifest.recipe["sampling"]["train_clips"][0]["sha256"]
            .as_str()
            .is_some_and(|s| s.len() == 64)
    );

    let res = MapResolution::from_texels(64).unwrap();
    let mut data = AnimDataset::open(&out, &model, res, MaskEncoding::BiDistance).unwrap();
    let all = data.sequences("all", None);
    assert!(!all.is_empty());
    let r = 64;
    for &i in &all {
        let seq = data.read(i).unwrap();
        data.garment(seq.garment, &seq.shape).unwrap();
        let sample = data.sample(&seq, 2).unwrap();
        assert_eq!(sample.body.len(), 3 * r * r);
        assert_eq!(sample.target.len(), 3 * r * r);
        assert_eq!(sample.rest.len(), 2 * r * r);
        let garment = data.garment(seq.garment, &seq.shape).unwrap().clone();
        let body = &data.bodies[garment.body].1;
        let prep = &garment.prep;
        // Normals are unit length under the garment (its dilation ring may reach past the
        // body's own).
        for t in 0..r * r {
            assert_eq!(sample.region[t] > 0.0, garment.plan.plan.coverage[t] > 0);
            if garment.plan.plan.coverage[t] == 1 {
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
        let target = read_shifts(prep, &sample.target, r);
        let stored = mean_gap(&target, &seq.offsets[2]);
        let skinned = skinned_shifts(&model, body, prep, &seq.poses[2]).unwrap();
        let read_skinned = mean_gap(&read_shifts(prep, &sample.skinned, r), &skinned);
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
        let posed = body.pose(&seq.poses[2], SkinningMethod::Linear).unwrap();
        let rf = posed.root.unwrap();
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
        let direct = prep.skinned(body, posed.skeleton.as_ref().unwrap());
        assert!(mean_gap(&world, &direct) < 1e-5, "{name}");
    }
    std::fs::remove_dir_all(out).ok();
}
