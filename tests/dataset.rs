//! The dataset generator end to end on a tiny recipe: files, reader, checksums, splits, resume.

use deepcloth::body::{BodyModel, MacroParams, MeshId, SkinningMethod};
use deepcloth::dataset::{
    DatasetRecipe, MotionSource, Split, generate, read_garment, read_sequence,
};
use deepcloth::garment::BodySurface;
use deepcloth::garment::GarmentKind;
use deepcloth::garment::prepare;

#[test]
fn a_tiny_dataset_writes_reads_back_and_resumes() {
    let model = BodyModel::load_default().unwrap();
    let out = std::env::temp_dir().join(format!("dc-dataset-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let recipe = DatasetRecipe {
        garments: "procedural/pants_000,procedural/skirt_001".into(),
        motions: vec![
            MotionSource::Clip {
                name: "01_03".into(),
                path: deepcloth::assets::pose_clip_path("01_03"),
                start: 900,
                mirrored: false,
                tempo: 1.0,
            },
            MotionSource::Random(0),
        ],
        frames: 3,
        shapes: 1,
        seed: 4,
        command: "test".into(),
        sampling: None,
        keep_contact_sides: false,
        lead_in_frames: 0,
    };
    let (manifest, stats) = generate(&recipe, &model, &out, &mut |_, _, _| {}).unwrap();
    assert_eq!(
        (
            manifest.garments.len(),
            manifest.sequences.len(),
            stats.simulated
        ),
        (2, 4, 4)
    );
    use sha2::Digest;
    let body = model.shape(&MacroParams::default()).unwrap();
    let surface = BodySurface::new(&model, &body);
    for s in &manifest.sequences {
        // 01_03 (here its window from frame 900) is test only; of two garments, the last is
        // held out for validation.
        let expected = match (s.motion.as_str(), s.garment) {
            ("01_03@900", _) => Split::Test,
            (_, 1) => Split::Val,
            _ => Split::Train,
        };
        assert_eq!(s.split, expected, "{} on {}", s.garment, s.motion);
        assert_eq!(
            s.layer_penetration, None,
            "procedural garments are simulated alone"
        );
        let file = out.join(s.file.as_ref().unwrap());
        let bytes = std::fs::read(&file).unwrap();
        let sha: String = sha2::Sha256::digest(&bytes)
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
        assert_eq!(Some(sha), s.sha256);
        let seq = read_sequence(&file).unwrap();
        assert_eq!(seq.poses.len(), 3);
        assert_eq!(seq.garment, s.garment);
        let g = &manifest.garments[s.garment];
        let stored = read_garment(&out.join(&g.file)).unwrap();
        let (rest, tris, corrs) = (&stored.rest, &stored.triangles, &stored.body_points);
        assert_eq!(seq.offsets[0].len(), rest.len());
        assert_eq!(corrs.is_none(), g.kind == GarmentKind::Skirt);
        // Rebuild the garment from the stored pose and offsets: it must sit on the body.
        let bt = &model.mesh(MeshId::Body).triangles;
        let rebuild = |f: usize| {
            let posed = body.pose(&seq.poses[f], SkinningMethod::Linear).unwrap();
            let rf = posed.root;
            let pb = posed.mesh_positions(&model, MeshId::Body).to_vec();
            let garment: Vec<glam::Vec3> = match &corrs {
                Some(c) => c
                    .iter()
                    .zip(&seq.offsets[f])
                    .map(|((t, w), o)| {
                        let [a, b, d] = bt[*t as usize].map(|i| pb[i as usize]);
                        a * w.x + b * w.y + d * w.z + rf.heading * *o
                    })
                    .collect(),
                None => seq.offsets[f]
                    .iter()
                    .map(|o| rf.point_to_world(*o))
                    .collect(),
            };
            (garment, pb)
        };
        // The recorded baseline is what the stored frames give against the garment skinned
        // through its binding (to the f16 offsets' precision).
        let name = g.name.split('@').next().unwrap(); // `@shapeK`: shape 0 here
        let prep = &prepare(name, &model, &body, &surface).unwrap()[0];
        let skinned_error = (0..3)
            .map(|f| {
                let skinned = prep.skinned(&body, &body.skeleton.forward(&seq.poses[f]));
                let (garment, _) = rebuild(f);
                skinned
                    .iter()
                    .zip(&garment)
                    .map(|(a, b)| a.distance(*b))
                    .sum::<f32>()
                    / garment.len() as f32
            })
            .sum::<f32>()
            / 3.0;
        let recorded = s.skinned_error.unwrap();
        assert!(
            (recorded - skinned_error).abs() < 1e-3 && recorded > 0.0,
            "{}: recorded skinned error {recorded} m, from the files {skinned_error} m",
            g.name
        );
        assert!(s.skinned_stretch.is_some_and(|x| x > 0.0 && x < 0.5));
        let (garment, pb) = rebuild(2);
        let collider = deepcloth::sim::MeshCollider::new(&pb, bt);
        let far = garment
            .iter()
            .map(|p| collider.signed_distance(*p).0.abs())
            .fold(0.0f32, f32::max);
        // Flared skirts stand off the legs; pants hug them.
        let limit = if g.kind == GarmentKind::Skirt {
            0.5
        } else {
            0.1
        };
        assert!(
            far < limit,
            "{}: a rebuilt vertex is {far} m from the body",
            g.name
        );
        // Edges keep their rest lengths within the stretch the record states, give or take.
        let e = tris[0];
        let (l0, l1) = (
            rest[e[0] as usize].distance(rest[e[1] as usize]),
            garment[e[0] as usize].distance(garment[e[1] as usize]),
        );
        assert!((l1 / l0 - 1.0).abs() < 0.5, "edge {l0} -> {l1}");
    }
    // Run again: everything is reused. Corrupt one sequence: only it is simulated again.
    let (_, again) = generate(&recipe, &model, &out, &mut |_, _, _| {}).unwrap();
    assert_eq!((again.simulated, again.reused), (0, 4));
    let victim = out.join(manifest.sequences[1].file.as_ref().unwrap());
    let mut bytes = std::fs::read(&victim).unwrap();
    bytes[40] ^= 0xff;
    std::fs::write(&victim, &bytes).unwrap();
    let (_, third) = generate(&recipe, &model, &out, &mut |_, _, _| {}).unwrap();
    assert_eq!((third.simulated, third.reused), (1, 3));
    // A garment stored unlike the one prepared today (as after a change to the code that
    // prepares it): its sequences are made again, the same bytes as a fresh run's.
    let sequences_of_0: Vec<_> = manifest
        .sequences
        .iter()
        .filter(|s| s.garment == 0)
        .map(|s| {
            let f = out.join(s.file.as_ref().unwrap());
            (f.clone(), std::fs::read(f).unwrap())
        })
        .collect();
    let garment_file = out.join(&manifest.garments[0].file);
    let today = std::fs::read(&garment_file).unwrap();
    let mut older = today.clone();
    *older.last_mut().unwrap() ^= 0x01;
    std::fs::write(&garment_file, &older).unwrap();
    let (_, fourth) = generate(&recipe, &model, &out, &mut |_, _, _| {}).unwrap();
    assert_eq!(
        (fourth.simulated, fourth.stale, fourth.reused),
        (2, 2, 2),
        "garment 0's two sequences made again, garment 1's kept"
    );
    assert_eq!(std::fs::read(&garment_file).unwrap(), today);
    for (f, bytes) in &sequences_of_0 {
        assert_eq!(
            &std::fs::read(f).unwrap(),
            bytes,
            "{} as before",
            f.display()
        );
    }
    std::fs::remove_dir_all(out).ok();
}

#[test]
fn a_run_past_its_deadline_leaves_pending_sequences_that_the_next_run_makes() {
    use deepcloth::dataset::{GenerateLimits, PENDING, generate_within};
    let model = BodyModel::load_default().unwrap();
    let out = std::env::temp_dir().join(format!("dc-dataset-deadline-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let recipe = DatasetRecipe {
        garments: "procedural/pants_000".into(),
        motions: vec![MotionSource::Random(0), MotionSource::Random(1)],
        frames: 2,
        shapes: 1,
        seed: 4,
        command: "test".into(),
        sampling: None,
        keep_contact_sides: false,
        lead_in_frames: 0,
    };
    // A deadline already past: nothing is simulated, and the manifest says so.
    let past = GenerateLimits {
        deadline: Some(std::time::Instant::now()),
        splits: None,
    };
    let (manifest, stats) =
        generate_within(&recipe, &model, &out, &mut |_, _, _| {}, &past).unwrap();
    assert_eq!((stats.simulated, stats.pending), (0, 2));
    assert!(
        manifest
            .sequences
            .iter()
            .all(|s| s.file.is_none() && s.skipped.as_deref() == Some(PENDING))
    );
    let (_, again) = generate(&recipe, &model, &out, &mut |_, _, _| {}).unwrap();
    assert_eq!((again.simulated, again.reused, again.pending), (2, 0, 0));
    std::fs::remove_dir_all(out).ok();
}

#[test]
fn a_run_of_one_split_leaves_the_others_pending_and_the_next_run_makes_them_alike() {
    use deepcloth::dataset::{GenerateLimits, PENDING, generate_within};
    let model = BodyModel::load_default().unwrap();
    let out = std::env::temp_dir().join(format!("dc-dataset-splits-{}", std::process::id()));
    let whole = std::env::temp_dir().join(format!("dc-dataset-whole-{}", std::process::id()));
    for d in [&out, &whole] {
        let _ = std::fs::remove_dir_all(d);
    }
    // Of two garments the last is held out for validation: one train, one val sequence.
    let recipe = DatasetRecipe {
        garments: "procedural/pants_000,procedural/skirt_001".into(),
        motions: vec![MotionSource::Random(0)],
        frames: 2,
        shapes: 1,
        seed: 4,
        command: "test".into(),
        sampling: None,
        keep_contact_sides: false,
        lead_in_frames: 0,
    };
    let val_only = GenerateLimits {
        deadline: None,
        splits: Some(vec![Split::Val]),
    };
    let (manifest, stats) =
        generate_within(&recipe, &model, &out, &mut |_, _, _| {}, &val_only).unwrap();
    assert_eq!((stats.simulated, stats.pending), (1, 1));
    for s in &manifest.sequences {
        match s.split {
            Split::Val => assert!(s.file.is_some(), "the val sequence is made"),
            _ => assert_eq!(
                (s.file.as_ref(), s.skipped.as_deref()),
                (None, Some(PENDING)),
                "the train sequence waits"
            ),
        }
    }
    // The rest, then the same recipe in one run: the same files, byte for byte.
    let (resumed, again) = generate(&recipe, &model, &out, &mut |_, _, _| {}).unwrap();
    assert_eq!((again.simulated, again.reused, again.pending), (1, 1, 0));
    let (one_run, _) = generate(&recipe, &model, &whole, &mut |_, _, _| {}).unwrap();
    let hashes = |m: &deepcloth::dataset::DatasetManifest| {
        m.sequences
            .iter()
            .map(|s| s.sha256.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(hashes(&resumed), hashes(&one_run));
    for d in [out, whole] {
        std::fs::remove_dir_all(d).ok();
    }
}

/// One pants sequence of `frames` frames on `motion`, with the contact and lead-in given: its
/// manifest and stored sequence (the folder is removed).
fn one_pants_sequence(
    tag: &str,
    motion: MotionSource,
    frames: usize,
    keep_contact_sides: bool,
    lead_in_frames: usize,
) -> (
    deepcloth::dataset::DatasetManifest,
    deepcloth::dataset::Sequence,
) {
    let model = BodyModel::load_default().unwrap();
    let out = std::env::temp_dir().join(format!("dc-dataset-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let recipe = DatasetRecipe {
        garments: "procedural/pants_000".into(),
        motions: vec![motion],
        frames,
        shapes: 1,
        seed: 4,
        command: "test".into(),
        sampling: None,
        keep_contact_sides,
        lead_in_frames,
    };
    let (manifest, stats) = generate(&recipe, &model, &out, &mut |_, _, _| {}).unwrap();
    assert_eq!(stats.simulated, 1);
    let file = manifest.sequences[0].file.clone().unwrap();
    let seq = deepcloth::dataset::read_sequence(&out.join(file)).unwrap();
    std::fs::remove_dir_all(out).ok();
    (manifest, seq)
}

#[test]
fn a_recipe_with_the_side_keeping_contact_simulates_and_records_it_only_when_on() {
    let run = |sides: bool| {
        one_pants_sequence(
            &format!("sides-{sides}"),
            MotionSource::Random(0),
            3,
            sides,
            0,
        )
        .0
    };
    let (plain, sides) = (run(false), run(true));
    assert!(
        plain.recipe["simulator"]
            .get("keep_contact_sides")
            .is_none()
    );
    assert_eq!(sides.recipe["simulator"]["keep_contact_sides"], true);
    assert!(plain.sequences[0].sha256.is_some() && sides.sequences[0].sha256.is_some());
}

#[test]
fn a_lead_in_keeps_the_windows_poses_changes_the_cloth_and_is_recorded() {
    let run = |lead_in: usize| {
        let window = MotionSource::Clip {
            name: "01_01".into(),
            path: deepcloth::assets::pose_clip_path("01_01"),
            start: 200,
            mirrored: false,
            tempo: 1.0,
        };
        one_pants_sequence(&format!("lead-in-{lead_in}"), window, 2, false, lead_in)
    };
    let ((plain_manifest, plain), (led_manifest, led)) = (run(0), run(3));
    assert!(
        plain_manifest.recipe["simulator"]
            .get("lead_in_frames")
            .is_none()
    );
    assert_eq!(led_manifest.recipe["simulator"]["lead_in_frames"], 3);
    assert_eq!(led.poses.len(), 2);
    assert_eq!(led.poses, plain.poses, "the stored window is the same");
    let moved = led.offsets[0]
        .iter()
        .zip(&plain.offsets[0])
        .map(|(a, b)| a.distance(*b))
        .fold(0.0f32, f32::max);
    assert!(
        moved > 1e-4,
        "the motion before the window moves the cloth: {moved} m"
    );
}
