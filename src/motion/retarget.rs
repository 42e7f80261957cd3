//! Retargeting a BVH clip onto the cmu_mb rig of a shaped hm08 body.
//!
//! 1. A global alignment `R0` maps the source's rest frame (up: hips to neck, left: right to
//!    left hip) onto the target's, and a scale `s` is the ratio of leg lengths.
//! 2. Per limb bone (upper arm, forearm, thigh, shin), a correction `C` is the shortest arc
//!    from the target's rest bone direction to the source's (this absorbs the source T-pose
//!    against hm08's A-pose); bones below a limb take the limb's, all others none.
//! 3. Per frame, with `Q` the source joint's world rotation from its rest (the joint map's
//!    rest frame, or all channels zero),
//!    the target bone's world rotation is `R0 Q R0^-1 C`, so each limb points where its source
//!    limb points and every other bone turns as its source does from its own rest direction.
//!    Unmapped bones follow their parent.
//! 4. Root motion is the source root scaled by `s`, the ratio of rest leg lengths, with heights
//!    measured from the lowest the feet get in the clip.

use crate::motion::StreamState;
use crate::motion::{Bvh, JointMap, SourceRest};
use crate::rig::Pose;
use crate::rig::Skeleton;
use crate::{Error, Result};
use glam::{Mat3, Quat, Vec3};

/// A retargeting set up for one source skeleton and one target skeleton.
#[derive(Debug, Clone)]
pub struct Retargeter {
    /// Source joint driving each target bone.
    pub source_joint: Vec<Option<usize>>,
    /// Global alignment of the source frame onto the target's.
    pub align: Quat,
    /// Metres of target per source unit.
    pub scale: f32,
    corrections: Vec<Quat>,
    /// Each source joint's world rotation in the source's rest pose.
    source_rest: Vec<Quat>,
    /// The frame taken as the source's rest (`None`: every channel zero).
    pub rest_frame: Option<usize>,
    source_ground: f32,
    /// Height the source floor maps to (the target rest toe height, corrected so that the
    /// target's own toes reach it).
    target_ground: f32,
    target: Skeleton,
    /// The joint map used.
    pub map: JointMap,
}

/// A clip retargeted onto the rig.
#[derive(Debug, Clone)]
pub struct RetargetedClip {
    /// One pose a frame.
    pub poses: Vec<Pose>,
    /// Seconds per frame.
    pub frame_time: f32,
}

/// Retargeting quality over a clip.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RetargetCheck {
    /// Frames measured.
    pub frames: usize,
    /// Mean distance between source (aligned, scaled) and target joints, mm.
    pub mean_joint_error_mm: f32,
    /// Largest such distance, mm.
    pub max_joint_error_mm: f32,
    /// Mean angle between each limb bone (upper arm, forearm, thigh, shin) and its source bone
    /// (direction from the joint to the next mapped joint), degrees: the limbs point where the
    /// source's point, free of proportions.
    pub mean_bone_direction_error_deg: f32,
    /// Largest such angle, degrees.
    pub max_bone_direction_error_deg: f32,
    /// Mean angle, degrees, between the rotation every other mapped bone has turned by from
    /// its rest and its source joint's (those keep their own rest directions and take the
    /// source's motion).
    pub mean_motion_angle_error_deg: f32,
    /// Largest such difference, degrees.
    pub max_motion_angle_error_deg: f32,
    /// Mean horizontal slide of a foot in ground contact, mm per frame, on the target.
    pub foot_sliding_mm_per_frame: f32,
    /// The same on the (scaled) source, for comparison.
    pub source_foot_sliding_mm_per_frame: f32,
    /// Metres per source unit.
    pub scale_m_per_unit: f32,
}

/// Target bones whose rest direction is matched to the source's: the limbs, where the two
/// rest poses differ by a pose (the source's T-pose against hm08's A-pose). Every other bone
/// (pelvis, hip joints, spine, neck, clavicles, hands, feet) differs by anatomy, not pose, and
/// takes the source's rotation from its rest only: turning a hip-joint bone 52° to point where
/// the source's does would rotate the skin it carries and strain the body 12 % in every frame.
/// Bones below a limb keep their rest angle to it.
const POSED_LIMBS: [&str; 8] = [
    "LeftArm",
    "RightArm",
    "LeftForeArm",
    "RightForeArm",
    "LeftUpLeg",
    "RightUpLeg",
    "LeftLeg",
    "RightLeg",
];

const FEET: [&str; 4] = ["LeftToeBase", "RightToeBase", "LeftFoot", "RightFoot"];

impl Retargeter {
    /// Sets up retargeting of `bvh` onto `target` with the joint map its joints' names call for
    /// ([`JointMap::detect`]).
    pub fn for_clip(bvh: &Bvh, target: &Skeleton) -> Result<Self> {
        Retargeter::new(bvh, JointMap::detect(bvh), target)
    }

    /// Sets up retargeting of `bvh` (joint map `map`) onto `target`.
    pub fn new(bvh: &Bvh, map: JointMap, target: &Skeleton) -> Result<Self> {
        let n = target.len();
        let mut source_joint = vec![None; n];
        for (t, s) in &map.pairs {
            if let (Some(b), Some(j)) = (target.bone(t), bvh.joint(s)) {
                source_joint[b] = Some(j);
            }
        }
        let need = |name: &str| -> Result<(usize, usize)> {
            let b = target.bone(name).ok_or_else(|| {
                Error::InvalidArgument(format!("target rig has no bone `{name}`"))
            })?;
            let j = source_joint[b].ok_or_else(|| {
                Error::parse(
                    &bvh.path,
                    crate::error::Place::Whole,
                    format!(
                        "no source joint drives `{name}`; the joint map does not fit this file"
                    ),
                )
            })?;
            Ok((b, j))
        };
        let rest_frame = match map.rest {
            SourceRest::ZeroChannels => None,
            SourceRest::Frame(f) if f < bvh.frames() => Some(f),
            SourceRest::Frame(f) => {
                return Err(Error::parse(
                    &bvh.path,
                    crate::error::Place::Whole,
                    format!(
                        "the rest frame {f} is past the clip's {} frames",
                        bvh.frames()
                    ),
                ));
            }
            SourceRest::MostNeutralFrame => Some(most_neutral_frame(bvh, &map)?),
        };
        let (source_rest, src_rest) = bvh.world_transforms(rest_frame);
        let (hb, hj) = need("Hips")?;
        let (lb, lj) = need("LeftUpLeg")?;
        let (rb, rj) = need("RightUpLeg")?;
        let (nb, nj) = need("Neck").or_else(|_| need("Spine1"))?;
        let frame = |hips: Vec3, neck: Vec3, l: Vec3, r: Vec3| {
            let up = (neck - hips).normalize();
            let left = (l - r).reject_from_normalized(up).normalize();
            Mat3::from_cols(left, up, left.cross(up))
        };
        let fs = frame(src_rest[hj], src_rest[nj], src_rest[lj], src_rest[rj]);
        let ft = frame(
            target.heads[hb],
            target.heads[nb],
            target.heads[lb],
            target.heads[rb],
        );
        let align = Quat::from_mat3(&(ft * fs.transpose())).normalize();

        let feet_src: Vec<usize> = FEET
            .iter()
            .filter_map(|f| target.bone(f).and_then(|b| source_joint[b]))
            .collect();
        let target_ground = FEET
            .iter()
            .filter_map(|f| target.bone(f))
            .map(|b| target.heads[b].y)
            .fold(f32::INFINITY, f32::min);
        // Scale: leg length (hip, knee, ankle) in both rest poses; robust to legs that are
        // splayed in one rest pose and not in the other.
        let leg = |a: Vec3, b: Vec3, c: Vec3| a.distance(b) + b.distance(c);
        let (_, llj) = need("LeftLeg")?;
        let (_, lfj) = need("LeftFoot")?;
        let src_leg = leg(src_rest[lj], src_rest[llj], src_rest[lfj]);
        let tl = |name: &str| target.heads[target.bone(name).unwrap_or(0)];
        let tgt_leg = leg(tl("LeftUpLeg"), tl("LeftLeg"), tl("LeftFoot"));
        if src_leg <= 1e-6 {
            return Err(Error::parse(
                &bvh.path,
                crate::error::Place::Whole,
                "the source's left leg has zero length",
            ));
        }
        let scale = tgt_leg / src_leg;
        // Heights are re-based on the lowest the feet get in the clip (the floor), which in
        // mocap is not where the constructed rest pose puts them.
        let mut source_ground = f32::INFINITY;
        for f in 0..bvh.frames() {
            let (_, pos) = bvh.world_transforms(Some(f));
            for &j in &feet_src {
                source_ground = source_ground.min((align * pos[j]).y);
            }
        }
        if !source_ground.is_finite() {
            return Err(Error::parse(
                &bvh.path,
                crate::error::Place::Whole,
                "no foot joint to find the floor with",
            ));
        }

        // Per-bone rest directions, measured between matching joints of both skeletons.
        let mut corrections = vec![Quat::IDENTITY; n];
        for b in 0..n {
            let Some(sj) = source_joint[b] else { continue };
            if !POSED_LIMBS.contains(&target.names[b].as_str()) {
                // Below a limb (hands, fingers, feet), the limb's correction: the bone keeps
                // its rest angle to the limb. Elsewhere none (parents come first).
                corrections[b] = target.parents[b]
                    .map(|p| corrections[p])
                    .unwrap_or(Quat::IDENTITY);
                continue;
            }
            let (dt, ds) = match nearest_mapped_descendant(target, &source_joint, b) {
                Some(d) => (
                    target.heads[d] - target.heads[b],
                    src_rest[source_joint[d].unwrap()] - src_rest[sj],
                ),
                None => {
                    let ds = bvh.joints[sj].end_site.or_else(|| {
                        bvh.joints
                            .iter()
                            .find(|j| j.parent == Some(sj))
                            .map(|j| j.offset)
                    });
                    let ds = source_rest[sj] * ds.unwrap_or(Vec3::ZERO);
                    (target.tails[b] - target.heads[b], ds)
                }
            };
            let ds = align * ds;
            if ds.length() > 1e-6 && dt.length() > 1e-6 {
                corrections[b] = Quat::from_rotation_arc(ds.normalize(), dt.normalize()).inverse();
            }
        }

        let mut rt = Retargeter {
            source_joint,
            align,
            scale,
            corrections,
            source_rest,
            rest_frame,
            source_ground,
            target_ground,
            target: target.clone(),
            map,
        };
        // The target's own legs and feet differ from the scaled source's: shift the root so
        // that the target's toes, not the source's, reach the floor at their lowest.
        let toes: Vec<usize> = FEET[..2].iter().filter_map(|f| target.bone(f)).collect();
        let mut lowest = f32::INFINITY;
        for f in 0..bvh.frames() {
            let posed = target.forward(&rt.pose(bvh, f)?);
            for &b in &toes {
                lowest = lowest.min(posed.heads[b].y);
            }
        }
        if lowest.is_finite() {
            rt.target_ground += target_ground - lowest;
        }
        Ok(rt)
    }

    /// A source point (file units, world) in the target's world.
    pub fn source_point(&self, p: Vec3) -> Vec3 {
        let q = self.align * p;
        Vec3::new(
            q.x * self.scale,
            (q.y - self.source_ground) * self.scale + self.target_ground,
            q.z * self.scale,
        )
    }

    /// The target pose at `frame`.
    pub fn pose(&self, bvh: &Bvh, frame: usize) -> Result<Pose> {
        if frame >= bvh.frames() {
            return Err(Error::InvalidArgument(format!(
                "frame {frame} is past the clip's {} frames",
                bvh.frames()
            )));
        }
        let (rot, pos) = bvh.world_transforms(Some(frame));
        let t = &self.target;
        let n = t.len();
        let mut pose = self.rotations_from(&rot);
        let root = t.root();
        if let Some(j) = self.source_joint[root] {
            pose.root_translation = self.source_point(pos[j]) - t.heads[root];
        }
        pose.validate(n).map_err(|e| match e {
            Error::InvalidPose { message, .. } => Error::InvalidPose {
                frame: Some(frame),
                message,
            },
            other => other,
        })?;
        Ok(pose)
    }

    /// The target's bone rotations (root at rest) for source joints' world rotations `rot`.
    fn rotations_from(&self, rot: &[Quat]) -> Pose {
        let t = &self.target;
        let n = t.len();
        let mut world = vec![Quat::IDENTITY; n];
        let mut pose = Pose::rest(n);
        let inv_align = self.align.inverse();
        for b in 0..n {
            let parent = t.parents[b].map(|p| world[p]).unwrap_or(Quat::IDENTITY);
            world[b] = match self.source_joint[b] {
                Some(j) => {
                    (self.align * self.turned(rot, j) * inv_align * self.corrections[b]).normalize()
                }
                None => parent,
            };
            pose.rotations[b] = (parent.inverse() * world[b]).normalize();
        }
        pose
    }

    /// Source joint `j`'s world rotation from its rest, for world rotations `rot`.
    fn turned(&self, rot: &[Quat], j: usize) -> Quat {
        rot[j] * self.source_rest[j].inverse()
    }

    /// Every frame of the clip.
    pub fn clip(&self, bvh: &Bvh) -> Result<RetargetedClip> {
        let poses = (0..bvh.frames())
            .map(|f| self.pose(bvh, f))
            .collect::<Result<Vec<_>>>()?;
        Ok(RetargetedClip {
            poses,
            frame_time: bvh.frame_time,
        })
    }

    /// Joint errors and foot sliding over frames `frames` of the clip.
    pub fn check(&self, bvh: &Bvh, frames: impl Iterator<Item = usize>) -> Result<RetargetCheck> {
        let t = &self.target;
        let feet: Vec<usize> = FEET[..2].iter().filter_map(|f| t.bone(f)).collect();
        let (mut sum, mut count, mut max) = (0f64, 0usize, 0f32);
        let (mut tgt_feet, mut src_feet) = (Vec::new(), Vec::new());
        let pairs: Vec<(usize, usize)> = (0..t.len())
            .filter(|&b| self.source_joint[b].is_some())
            .filter_map(|b| nearest_mapped_descendant(t, &self.source_joint, b).map(|d| (b, d)))
            .collect();
        let is_limb = |b: usize| POSED_LIMBS.contains(&t.names[b].as_str());
        // The target when the source stands in its rest pose: its own rest, with the limbs
        // (and what hangs below them) turned onto the source's.
        let at_rest = t.forward(&self.rotations_from(&self.source_rest));
        let (mut ang_sum, mut ang_n, mut ang_max) = (0f64, 0usize, 0f32);
        let (mut mot_sum, mut mot_n, mut mot_max) = (0f64, 0usize, 0f32);
        let inv_align = self.align.inverse();
        let mut used = 0;
        for f in frames {
            let pose = self.pose(bvh, f)?;
            let posed = t.forward(&pose);
            let (rot, pos) = bvh.world_transforms(Some(f));
            for b in 0..t.len() {
                if let Some(j) = self.source_joint[b] {
                    let e = posed.heads[b].distance(self.source_point(pos[j]));
                    sum += e as f64;
                    count += 1;
                    max = max.max(e);
                }
            }
            for &(b, d) in &pairs {
                let dt = posed.heads[d] - posed.heads[b];
                let ds = self.source_point(pos[self.source_joint[d].unwrap()])
                    - self.source_point(pos[self.source_joint[b].unwrap()]);
                if is_limb(b) {
                    if dt.length() > 1e-6 && ds.length() > 1e-6 {
                        let a = dt.angle_between(ds).to_degrees();
                        ang_sum += a as f64;
                        ang_n += 1;
                        ang_max = ang_max.max(a);
                    }
                } else {
                    let turned = posed.rotations[b] * at_rest.rotations[b].inverse();
                    let source =
                        self.align * self.turned(&rot, self.source_joint[b].unwrap()) * inv_align;
                    let a = turned.angle_between(source).to_degrees();
                    mot_sum += a as f64;
                    mot_n += 1;
                    mot_max = mot_max.max(a);
                }
            }
            tgt_feet.push(feet.iter().map(|&b| posed.heads[b]).collect::<Vec<_>>());
            src_feet.push(
                feet.iter()
                    .filter_map(|&b| self.source_joint[b])
                    .map(|j| self.source_point(pos[j]))
                    .collect::<Vec<_>>(),
            );
            used += 1;
        }
        let (slide, slide_n) = foot_sliding(&tgt_feet);
        let (src_slide, src_n) = foot_sliding(&src_feet);
        let mm = |s: f64, n: usize| {
            if n == 0 {
                0.0
            } else {
                (s / n as f64 * 1000.0) as f32
            }
        };
        Ok(RetargetCheck {
            frames: used,
            mean_joint_error_mm: mm(sum, count),
            max_joint_error_mm: max * 1000.0,
            mean_bone_direction_error_deg: if ang_n == 0 {
                0.0
            } else {
                (ang_sum / ang_n as f64) as f32
            },
            max_bone_direction_error_deg: ang_max,
            mean_motion_angle_error_deg: if mot_n == 0 {
                0.0
            } else {
                (mot_sum / mot_n as f64) as f32
            },
            max_motion_angle_error_deg: mot_max,
            foot_sliding_mm_per_frame: mm(slide, slide_n),
            source_foot_sliding_mm_per_frame: mm(src_slide, src_n),
            scale_m_per_unit: self.scale,
        })
    }
}

/// Summed horizontal slide (m) of feet in ground contact between consecutive frames, and the
/// number of such steps. A foot is in contact within 3 cm of the lowest height that foot reaches.
fn foot_sliding(frames: &[Vec<Vec3>]) -> (f64, usize) {
    const CONTACT_M: f32 = 0.03;
    let feet = frames.first().map(Vec::len).unwrap_or(0);
    let (mut sum, mut n) = (0f64, 0usize);
    for k in 0..feet {
        let ground = frames.iter().map(|f| f[k].y).fold(f32::INFINITY, f32::min);
        for w in frames.windows(2) {
            let (a, b) = (w[0][k], w[1][k]);
            if a.y < ground + CONTACT_M && b.y < ground + CONTACT_M {
                sum += Vec3::new(b.x - a.x, 0.0, b.z - a.z).length() as f64;
                n += 1;
            }
        }
    }
    (sum, n)
}

/// The frame of `bvh` nearest an upright stance: the sum, in degrees, of the bends at the
/// spine (hips, chest, neck, head), elbows and knees, and of each upper arm's angle from
/// hanging down, is smallest.
fn most_neutral_frame(bvh: &Bvh, map: &JointMap) -> Result<usize> {
    let joint = |bone: &str| map.source_of(bone).and_then(|s| bvh.joint(s));
    let chain = |names: &[&str]| names.iter().map(|n| joint(n)).collect::<Option<Vec<_>>>();
    let chains: Vec<Vec<usize>> = [
        &["Hips", "Spine1", "Neck", "Head"][..],
        &["LeftArm", "LeftForeArm", "LeftHand"],
        &["RightArm", "RightForeArm", "RightHand"],
        &["LeftUpLeg", "LeftLeg", "LeftFoot"],
        &["RightUpLeg", "RightLeg", "RightFoot"],
    ]
    .iter()
    .filter_map(|c| chain(c))
    .collect();
    let arms: Vec<[usize; 2]> = [["LeftArm", "LeftForeArm"], ["RightArm", "RightForeArm"]]
        .iter()
        .filter_map(|[a, b]| Some([joint(a)?, joint(b)?]))
        .collect();
    let (hips, neck) = match (joint("Hips"), joint("Neck").or_else(|| joint("Spine1"))) {
        (Some(h), Some(n)) => (h, n),
        _ => {
            return Err(Error::parse(
                &bvh.path,
                crate::error::Place::Whole,
                "no hips or neck joint to find an upright frame with",
            ));
        }
    };
    let angle = |a: Vec3, b: Vec3| {
        if a.length() < 1e-9 || b.length() < 1e-9 {
            0.0
        } else {
            a.angle_between(b).to_degrees()
        }
    };
    let mut best = (f32::INFINITY, 0);
    for f in 0..bvh.frames() {
        let (_, p) = bvh.world_transforms(Some(f));
        let down = p[hips] - p[neck];
        let mut score = 0.0;
        for c in &chains {
            for w in c.windows(3) {
                score += angle(p[w[1]] - p[w[0]], p[w[2]] - p[w[1]]);
            }
        }
        for [a, b] in &arms {
            score += angle(p[*b] - p[*a], down);
        }
        if score < best.0 {
            best = (score, f);
        }
    }
    Ok(best.1)
}

/// The closest descendant of `b` that has a source joint, searching through unmapped bones,
/// preferring the one that lies along the bone (its head nearest the bone's tail).
fn nearest_mapped_descendant(t: &Skeleton, source: &[Option<usize>], b: usize) -> Option<usize> {
    let mut frontier: Vec<usize> = t.children(b).collect();
    while !frontier.is_empty() {
        let mapped: Vec<usize> = frontier
            .iter()
            .copied()
            .filter(|&c| source[c].is_some() && source[c] != source[b])
            .collect();
        if let Some(best) = mapped.into_iter().min_by(|&x, &y| {
            t.heads[x]
                .distance(t.tails[b])
                .total_cmp(&t.heads[y].distance(t.tails[b]))
        }) {
            return Some(best);
        }
        frontier = frontier.iter().flat_map(|&c| t.children(c)).collect();
    }
    None
}

impl RetargetedClip {
    /// Duration in seconds.
    pub fn duration(&self) -> f64 {
        self.poses.len().saturating_sub(1) as f64 * self.frame_time as f64
    }

    /// The pose at time `t` (seconds), slerped between frames and clamped to the clip.
    pub fn sample(&self, t: f64) -> Pose {
        let x = (t / self.frame_time as f64).clamp(0.0, self.poses.len().saturating_sub(1) as f64);
        let i = x.floor() as usize;
        let j = (i + 1).min(self.poses.len() - 1);
        self.poses[i].interpolate(&self.poses[j], (x - i as f64) as f32)
    }

    /// The clip played `tempo` times as fast (0.5: half speed), resampled at its own frame
    /// time, so that a simulation steps it at the rate it steps the clip (a scaled frame time
    /// would not divide the output frames evenly). Its poses are the clip's slerped at
    /// `k * tempo` frames; it ends at the clip's last frame or before.
    pub fn at_tempo(self, tempo: f32) -> RetargetedClip {
        if tempo == 1.0 || self.poses.len() < 2 {
            return self;
        }
        let tempo = tempo.max(1e-3) as f64;
        let count = ((self.poses.len() - 1) as f64 / tempo).floor() as usize + 1;
        let ft = self.frame_time as f64;
        RetargetedClip {
            poses: (0..count)
                .map(|k| self.sample(k as f64 * tempo * ft))
                .collect(),
            frame_time: self.frame_time,
        }
    }

    /// Plays the clip at time `t` (seconds from its start): looping, it starts over at its end;
    /// not looping, it holds its last pose and reports itself closed past its end.
    pub fn play(&self, t: f64, looping: bool) -> (Pose, StreamState) {
        let d = self.duration().max(1e-9);
        let t = if looping { t.rem_euclid(d) } else { t };
        let state = if !looping && t > d {
            StreamState::Closed
        } else {
            StreamState::Live
        };
        (self.sample(t), state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_clip_loops_or_holds_its_last_pose_and_closes() {
        let poses = (0..3)
            .map(|k| Pose {
                root_translation: Vec3::X * k as f32,
                ..Pose::rest(1)
            })
            .collect();
        let clip = RetargetedClip {
            poses,
            frame_time: 0.5,
        };
        let x = |(p, s): (Pose, StreamState)| (p.root_translation.x, s);
        assert_eq!(x(clip.play(0.5, false)), (1.0, StreamState::Live));
        assert_eq!(x(clip.play(1.25, true)), (0.5, StreamState::Live));
        assert_eq!(x(clip.play(1.25, false)), (2.0, StreamState::Closed));
    }

    #[test]
    fn a_clip_at_another_tempo_keeps_its_frame_time_and_samples_the_motion_faster() {
        let clip = RetargetedClip {
            poses: (0..7)
                .map(|k| Pose {
                    root_translation: Vec3::X * k as f32,
                    ..Pose::rest(1)
                })
                .collect(),
            frame_time: 0.1,
        };
        let xs = |c: &RetargetedClip| {
            c.poses
                .iter()
                .map(|p| p.root_translation.x)
                .collect::<Vec<_>>()
        };
        let fast = clip.clone().at_tempo(2.0);
        assert_eq!(fast.frame_time, 0.1);
        assert_eq!(xs(&fast), vec![0.0, 2.0, 4.0, 6.0]);
        let slow = clip.clone().at_tempo(0.5);
        assert_eq!(xs(&slow).len(), 13);
        assert!((slow.poses[3].root_translation.x - 1.5).abs() < 1e-6);
        assert_eq!(xs(&clip.clone().at_tempo(1.0)), xs(&clip));
        // 1.5 times as fast: five frames cover the clip's six intervals.
        assert_eq!(
            xs(&clip.clone().at_tempo(1.5)),
            vec![0.0, 1.5, 3.0, 4.5, 6.0]
        );
    }
}
