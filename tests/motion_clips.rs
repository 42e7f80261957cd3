//! Retargeting the committed clips onto hm08, and streaming one.

use deepcloth::body::{BodyModel, MacroParams};
use deepcloth::motion::{Bvh, JointMap, Retargeter, SourceKind};
use deepcloth::motion::{Pacing, StreamState, pose_channel, spawn_clip_producer};
use std::sync::Arc;

fn skeleton() -> deepcloth::rig::Skeleton {
    BodyModel::load_default()
        .unwrap()
        .shape(&MacroParams::default())
        .unwrap()
        .skeleton
}

#[test]
fn every_committed_clip_retargets_with_limbs_pointing_where_the_source_points() {
    let s = skeleton();
    for (name, kind, frames) in [
        ("01_01", SourceKind::Cmu, 2752),
        ("01_03", SourceKind::Cmu, 4511),
        ("Boxing_Toes", SourceKind::BoxingToes, 3070),
    ] {
        let bvh = Bvh::read(&deepcloth::assets::pose_clip_path(name)).unwrap();
        assert_eq!(bvh.frames(), frames, "{name}");
        let map = JointMap::detect(&bvh);
        assert_eq!(map.kind, kind, "{name}");
        let rt = Retargeter::new(&bvh, map, &s).unwrap();
        let c = rt.check(&bvh, (0..bvh.frames()).step_by(5)).unwrap();
        assert!(c.max_bone_direction_error_deg < 0.5, "{name}: {c:?}");
        assert!(c.max_motion_angle_error_deg < 0.5, "{name}: {c:?}");
        // Retargeting must not add much foot sliding to what the source already has.
        assert!(
            c.foot_sliding_mm_per_frame < c.source_foot_sliding_mm_per_frame * 1.5 + 1.0,
            "{name}: {c:?}"
        );
        let clip = rt.clip(&bvh).unwrap();
        assert_eq!(clip.poses.len(), frames);
    }
}

#[test]
fn a_cc_base_clip_retargets_from_its_most_upright_frame() {
    // CC_Base's zero pose is each bone's own frame (legs point along +Y of their parents),
    // not a stance: rotations must be measured from a frame of the clip.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/cc_base_002_01_first16.bvh");
    let bvh = Bvh::read(&path).unwrap();
    assert_eq!(bvh.frames(), 16);
    let map = JointMap::detect(&bvh);
    assert_eq!(map.kind, SourceKind::CcBase);
    let s = skeleton();
    let rt = Retargeter::new(&bvh, map, &s).unwrap();
    let rest = rt
        .rest_frame
        .expect("a CC_Base clip rests on one of its frames");
    assert!(rest < 16);
    let c = rt.check(&bvh, 0..bvh.frames()).unwrap();
    assert!(c.mean_bone_direction_error_deg < 1.0, "{c:?}");
    assert!(c.max_motion_angle_error_deg < 0.5, "{c:?}");
    // Centimetres onto a 1.7 m body: the source is taller than hm08, so a bit under 0.01.
    assert!((0.007..0.01).contains(&c.scale_m_per_unit), "{c:?}");
    // Upright and walking: the head stays above the hips by most of a torso in every frame,
    // which a zero-pose rest (bones stacked sideways) would not give.
    let (hips, head) = (s.bone("Hips").unwrap(), s.bone("Head").unwrap());
    for f in 0..bvh.frames() {
        let posed = s.forward(&rt.pose(&bvh, f).unwrap());
        let rise = posed.heads[head].y - posed.heads[hips].y;
        assert!(rise > 0.45, "frame {f}: head {rise} m above the hips");
    }
}

/// `01_01` with its joints renamed by `rename`, parsed as a file of its own.
fn renamed_01_01(rename: impl Fn(&str) -> String) -> Bvh {
    let text = std::fs::read_to_string(deepcloth::assets::pose_clip_path("01_01")).unwrap();
    let (hierarchy, motion) = text.split_at(text.find("MOTION").unwrap());
    let mut out = String::new();
    for line in hierarchy.lines() {
        let t = line.trim_start();
        match t.split_once(' ') {
            Some((kw @ ("ROOT" | "JOINT"), name)) => {
                out += &format!(
                    "{}{kw} {}\n",
                    &line[..line.len() - t.len()],
                    rename(name.trim())
                )
            }
            _ => out += &format!("{line}\n"),
        }
    }
    out += motion;
    Bvh::parse(&out, std::path::Path::new("01_01_renamed.bvh")).unwrap()
}

#[test]
fn a_clip_renamed_as_other_rigs_name_their_joints_retargets_to_the_same_poses() {
    let s = skeleton();
    let bvh = Bvh::read(&deepcloth::assets::pose_clip_path("01_01")).unwrap();
    let cmu = Retargeter::for_clip(&bvh, &s).unwrap();
    // Daz-style (`lShldr`) and engine-style (`UpperArm_L`) names for cmu's joints.
    let daz = |n: &str| -> String {
        let side = |n: &str| n.replace("Left", "l").replace("Right", "r");
        match n {
            "Hips" => "hip".into(),
            "LowerBack" => "abdomenLower".into(),
            "Spine" => "abdomenUpper".into(),
            "Spine1" => "chest".into(),
            "Neck" => "neckLower".into(),
            "Neck1" => "neckUpper".into(),
            "Head" => "head".into(),
            "LFingers" => "lHandFinger".into(),
            "RFingers" => "rHandFinger".into(),
            n => side(
                &n.replace("UpLeg", "Thigh")
                    .replace("ForeArm", "ForeArmBend")
                    .replace("Leg", "Shin")
                    .replace("ToeBase", "Toe")
                    .replace("Shoulder", "Collar")
                    .replace("Arm", "Shldr")
                    .replace("ForeShldrBend", "ForearmBend"),
            ),
        }
    };
    let engine = |n: &str| -> String {
        let (side, rest) = if let Some(r) = n.strip_prefix("Left") {
            ("_L", r)
        } else if let Some(r) = n.strip_prefix("Right") {
            ("_R", r)
        } else if let Some(r) = n
            .strip_prefix('L')
            .filter(|r| r.starts_with(char::is_uppercase))
        {
            ("_L", r)
        } else if let Some(r) = n
            .strip_prefix('R')
            .filter(|r| r.starts_with(char::is_uppercase))
        {
            ("_R", r)
        } else {
            ("", n)
        };
        let rest = match rest {
            "UpLeg" => "UpperLeg",
            "Leg" => "LowerLeg",
            "Arm" => "UpperArm",
            "ForeArm" => "LowerArm",
            "ToeBase" => "Toes",
            r => r,
        };
        format!("{rest}{side}")
    };
    type Rename = Box<dyn Fn(&str) -> String>;
    let rigs: [(&str, Rename); 3] = [
        ("mixamo", Box::new(|n: &str| format!("mixamorig:{n}"))),
        ("daz", Box::new(daz)),
        ("engine", Box::new(engine)),
    ];
    for (rig, rename) in rigs {
        let other = renamed_01_01(rename);
        let map = JointMap::detect(&other);
        assert_eq!(map.kind, SourceKind::ByName, "{rig}");
        let rt = Retargeter::new(&other, map, &s).unwrap();
        for f in (0..bvh.frames()).step_by(97) {
            let (a, b) = (cmu.pose(&bvh, f).unwrap(), rt.pose(&other, f).unwrap());
            assert!(
                a.root_translation.distance(b.root_translation) < 1e-5,
                "{rig}, frame {f}"
            );
            // The body's bones all take the same rotations; the hands' fingers, which CMU's
            // map names by hand, may not.
            for (bone, (qa, qb)) in a.rotations.iter().zip(&b.rotations).enumerate() {
                let name = &s.names[bone];
                if name.contains("Finger") || name.contains("Thumb") {
                    continue;
                }
                assert!(qa.dot(*qb).abs() > 1.0 - 1e-6, "{rig}, frame {f}, {name}");
            }
        }
    }
}

/// 01_01 with translation keyed on every joint below the root, as exporters that key every
/// joint write it: `CHANNELS 6` with the OFFSET repeated in every frame.
fn keyed_01_01() -> Bvh {
    let text = std::fs::read_to_string(deepcloth::assets::pose_clip_path("01_01")).unwrap();
    let (hierarchy, motion) = text.split_at(text.find("MOTION").unwrap());
    let (mut out, mut offset, mut in_end) = (String::new(), String::new(), false);
    // Each joint's channel count in the file, and the offset keyed before its rotations.
    let mut joints: Vec<(usize, Option<String>)> = Vec::new();
    for line in hierarchy.lines() {
        let t = line.trim();
        let indent = &line[..line.len() - line.trim_start().len()];
        if t.starts_with("End Site") {
            in_end = true;
        } else if t == "}" {
            in_end = false;
        } else if let Some(o) = t.strip_prefix("OFFSET").filter(|_| !in_end) {
            offset = o.trim().to_string();
        } else if let Some(c) = t.strip_prefix("CHANNELS") {
            let words: Vec<&str> = c.split_whitespace().collect();
            let n: usize = words[0].parse().unwrap();
            if !c.contains("position") {
                joints.push((n, Some(offset.clone())));
                out += &format!(
                    "{indent}CHANNELS {} Xposition Yposition Zposition {}\n",
                    n + 3,
                    words[1..].join(" ")
                );
                continue;
            }
            joints.push((n, None));
        }
        out += &format!("{line}\n");
    }
    let mut lines = motion.lines();
    for header in lines.by_ref().take(3) {
        out += &format!("{header}\n");
    }
    for row in lines.filter(|l| !l.trim().is_empty()) {
        let values: Vec<&str> = row.split_whitespace().collect();
        let mut k = 0;
        let mut keyed = Vec::new();
        for (n, offset) in &joints {
            keyed.extend(offset.as_deref());
            keyed.extend(&values[k..k + n]);
            k += n;
        }
        out += &keyed.join(" ");
        out += "\n";
    }
    Bvh::parse(&out, std::path::Path::new("01_01_keyed.bvh")).unwrap()
}

#[test]
fn a_clip_keying_every_joints_translation_retargets_to_the_same_poses() {
    // Read as a displacement added to the OFFSET, every bone of such a file is twice its length
    // in the source's own joint positions (what `retarget-check` measures against). The poses
    // take only the source's rotations, and the target's toes set the floor, so they did not
    // change; both are checked.
    let s = skeleton();
    let plain = Bvh::read(&deepcloth::assets::pose_clip_path("01_01")).unwrap();
    let keyed = keyed_01_01();
    assert_eq!(
        keyed.channel_count,
        plain.channel_count + 3 * 30,
        "30 joints keyed"
    );
    // A joint at its parent (a zero OFFSET) reads the same either way and stays unmarked.
    for j in &keyed.joints[1..] {
        assert_eq!(
            j.positions_replace_offset,
            j.offset != glam::Vec3::ZERO,
            "{}",
            j.name
        );
    }
    assert_eq!(keyed.warnings.len(), 1, "{:?}", keyed.warnings);
    let (a, b) = (
        Retargeter::for_clip(&plain, &s).unwrap(),
        Retargeter::for_clip(&keyed, &s).unwrap(),
    );
    for f in (0..plain.frames()).step_by(131) {
        let (_, wa) = plain.world_transforms(Some(f));
        let (_, wb) = keyed.world_transforms(Some(f));
        let gap = wa
            .iter()
            .zip(&wb)
            .map(|(p, q)| p.distance(*q))
            .fold(0.0, f32::max);
        assert!(
            gap < 1e-3,
            "frame {f}: the source's joints {gap} units apart"
        );
        let (pa, pb) = (a.pose(&plain, f).unwrap(), b.pose(&keyed, f).unwrap());
        assert!(
            pa.root_translation.distance(pb.root_translation) < 1e-5,
            "frame {f}: {} against {}",
            pa.root_translation,
            pb.root_translation
        );
        for (qa, qb) in pa.rotations.iter().zip(&pb.rotations) {
            assert!(qa.dot(*qb).abs() > 1.0 - 1e-6, "frame {f}");
        }
    }
}

#[test]
fn boxing_toes_matched_by_name_retargets_as_well_as_by_its_own_map() {
    let s = skeleton();
    let bvh = Bvh::read(&deepcloth::assets::pose_clip_path("Boxing_Toes")).unwrap();
    let rt = Retargeter::new(&bvh, JointMap::by_name(&bvh), &s).unwrap();
    let c = rt.check(&bvh, (0..bvh.frames()).step_by(5)).unwrap();
    assert!(c.max_bone_direction_error_deg < 0.5, "{c:?}");
    assert!(c.max_motion_angle_error_deg < 0.5, "{c:?}");
    // The same joints as its own map, but the spine: two joints spread over the rig's three.
    let own = JointMap::detect(&bvh);
    for (bone, joint) in own.pairs.iter().filter(|(b, _)| b != "Spine") {
        assert_eq!(rt.map.source_of(bone), Some(joint.as_str()), "{bone}");
    }
}

#[test]
fn a_cc_base_clip_matched_by_name_finds_its_own_map_and_an_upright_rest() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/cc_base_002_01_first16.bvh");
    let bvh = Bvh::read(&path).unwrap();
    let by_name = JointMap::by_name(&bvh);
    let own = JointMap::detect(&bvh);
    assert_eq!(by_name.rest, own.rest, "its zero pose is no stance");
    for (bone, joint) in &own.pairs {
        assert_eq!(by_name.source_of(bone), Some(joint.as_str()), "{bone}");
    }
}

#[test]
fn boxing_declares_one_frame_less_than_it_has() {
    let bvh = Bvh::read(&deepcloth::assets::pose_clip_path("Boxing_Toes")).unwrap();
    assert_eq!(bvh.warnings.len(), 1, "{:?}", bvh.warnings);
    assert!(bvh.warnings[0].contains("3069") && bvh.warnings[0].contains("3070"));
}

#[test]
fn a_cmu_clip_streams_through_a_producer_thread_and_resamples_to_30_fps() {
    let s = skeleton();
    let bvh = Bvh::read(&deepcloth::assets::pose_clip_path("01_01")).unwrap();
    let rt = Retargeter::for_clip(&bvh, &s).unwrap();
    let mut clip = rt.clip(&bvh).unwrap();
    clip.poses.truncate(240); // two seconds at 120 fps
    let clip = Arc::new(clip);
    let (tx, mut rx) = pose_channel(s.len(), 512);
    spawn_clip_producer(clip.clone(), tx, Pacing::Unpaced, 1)
        .join()
        .unwrap()
        .unwrap();
    for k in 0..60 {
        let t = k as f64 / 30.0;
        let (p, state) = rx.sample(t);
        assert_eq!(state, StreamState::Live, "frame {k}");
        // 30 fps lands on every fourth 120 fps frame exactly.
        let want = &clip.poses[k * 4];
        for (a, b) in p.rotations.iter().zip(&want.rotations) {
            assert!(a.dot(*b).abs() > 0.99999, "frame {k}");
        }
    }
    assert_eq!(rx.sample(10.0).1, StreamState::Closed);
}

#[test]
fn retargeted_feet_stand_on_the_floor() {
    let body = BodyModel::load_default()
        .unwrap()
        .shape(&MacroParams::default())
        .unwrap();
    let s = &body.skeleton;
    let toes = [
        s.bone("LeftToeBase").unwrap(),
        s.bone("RightToeBase").unwrap(),
    ];
    let rest_toe = toes.iter().map(|&b| s.heads[b].y).fold(f32::MAX, f32::min);
    for name in ["01_01", "01_03", "Boxing_Toes"] {
        let bvh = Bvh::read(&deepcloth::assets::pose_clip_path(name)).unwrap();
        let rt = Retargeter::for_clip(&bvh, s).unwrap();
        let mut lows: Vec<f32> = (0..bvh.frames())
            .step_by(10)
            .map(|f| {
                let posed = s.forward(&rt.pose(&bvh, f).unwrap());
                toes.iter()
                    .map(|&b| posed.heads[b].y)
                    .fold(f32::MAX, f32::min)
            })
            .collect();
        lows.sort_by(f32::total_cmp);
        let (lowest, median) = (lows[0], lows[lows.len() / 2]);
        eprintln!(
            "{name}: lowest toe {:.1} mm, median {:.1} mm above the rest toe height",
            (lowest - rest_toe) * 1e3,
            (median - rest_toe) * 1e3
        );
        // The floor is where the toes get lowest in the clip, so some frame touches it.
        assert!(
            (lowest - rest_toe).abs() < 0.02,
            "{name}: lowest toe {lowest}, rest {rest_toe}"
        );
        // 01_01 jumps and 01_03 climbs a playground frame; the boxer stays on the floor.
        if name == "Boxing_Toes" {
            assert!(
                (median - rest_toe).abs() < 0.05,
                "{name}: median toe {median}, rest {rest_toe}"
            );
        }
    }
}
