//! A BVH reader for any BVH: hierarchy, channels in any order and rotation order, offsets,
//! frame time. A declared frame count that differs from the rows present is accepted with a
//! warning (the rows win); a malformed row names its line and frame.
//!
//! Position channels mean one of two things in the wild: a displacement from the joint's
//! OFFSET (CMU's and CC_Base's roots) or the whole local translation (exporters that key
//! translation on every joint, whose values repeat the OFFSET). Read the second way as the
//! first, every bone of such a file would be twice its length, so each joint below the root is
//! decided from its own data ([`position_channels_replace_offset`]); the root's are always a
//! displacement.

use crate::error::Place;
use crate::{Error, Result};
use glam::{Quat, Vec3};
use std::path::{Path, PathBuf};

/// One channel of a joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// Translation along X.
    Xposition,
    /// Translation along Y.
    Yposition,
    /// Translation along Z.
    Zposition,
    /// Rotation about X, degrees.
    Xrotation,
    /// Rotation about Y, degrees.
    Yrotation,
    /// Rotation about Z, degrees.
    Zrotation,
}

impl Channel {
    /// The axis (0, 1, 2) of a position channel; `None` for a rotation.
    pub fn axis(self) -> Option<usize> {
        match self {
            Channel::Xposition => Some(0),
            Channel::Yposition => Some(1),
            Channel::Zposition => Some(2),
            _ => None,
        }
    }

    /// The rotation a rotation channel's value (degrees) makes; the identity for a position.
    pub fn rotation(self, degrees: f32) -> Quat {
        match self {
            Channel::Xrotation => Quat::from_rotation_x(degrees.to_radians()),
            Channel::Yrotation => Quat::from_rotation_y(degrees.to_radians()),
            Channel::Zrotation => Quat::from_rotation_z(degrees.to_radians()),
            _ => Quat::IDENTITY,
        }
    }
}

/// Whether a joint's position channels, whose mean over the clip is `mean`, hold its whole
/// local translation rather than a displacement from `offset` (both on the channels' axes
/// only): they do when they lie nearer the OFFSET than zero (a displacement averages near
/// zero), that is, when their mean's projection on the OFFSET is over half its length. A zero
/// OFFSET reads either way alike.
pub fn position_channels_replace_offset(offset: Vec3, mean: Vec3) -> bool {
    offset.length() > 0.0 && mean.distance(offset) < mean.length()
}

/// Sets [`BvhJoint::positions_replace_offset`] on each joint below the root whose position
/// channels repeat its OFFSET, from the clip's `values` (`frames x channel_count`); returns
/// their names, quoted.
fn mark_position_channels_replacing_offsets(
    joints: &mut [BvhJoint],
    values: &[f32],
    channel_count: usize,
) -> Vec<String> {
    let frames = values.len() / channel_count.max(1);
    let mut replaced = Vec::new();
    // The root stays a displacement: files differ there (CC_Base's 001_08 wanders over half
    // its OFFSET's length along it), and a constant shift of the whole clip is harmless.
    for joint in joints.iter_mut().filter(|j| j.parent.is_some()) {
        let axes: Vec<(usize, usize)> = joint
            .channels
            .iter()
            .enumerate()
            .filter_map(|(k, c)| c.axis().map(|a| (joint.first_channel + k, a)))
            .collect();
        if axes.is_empty() {
            continue;
        }
        let mut mean = Vec3::ZERO;
        for f in 0..frames {
            for &(column, axis) in &axes {
                mean[axis] += values[f * channel_count + column] / frames as f32;
            }
        }
        let on_axes = |v: Vec3| {
            let mut m = Vec3::ZERO;
            axes.iter().for_each(|&(_, a)| m[a] = v[a]);
            m
        };
        if position_channels_replace_offset(on_axes(joint.offset), on_axes(mean)) {
            joint.positions_replace_offset = true;
            replaced.push(format!("`{}`", joint.name));
        }
    }
    replaced
}

/// A joint of the hierarchy.
#[derive(Debug, Clone, PartialEq)]
pub struct BvhJoint {
    /// Name.
    pub name: String,
    /// Parent joint.
    pub parent: Option<usize>,
    /// Offset from the parent, file units.
    pub offset: Vec3,
    /// Channels in file order.
    pub channels: Vec<Channel>,
    /// Index of the first channel in a frame row.
    pub first_channel: usize,
    /// Offset of the End Site, if the joint has one.
    pub end_site: Option<Vec3>,
    /// Its position channels hold the whole local translation (they replace the OFFSET's
    /// components on their axes) rather than a displacement added to it.
    pub positions_replace_offset: bool,
}

/// A parsed BVH clip.
#[derive(Debug, Clone, PartialEq)]
pub struct Bvh {
    /// The file it came from.
    pub path: PathBuf,
    /// Joints, parents first.
    pub joints: Vec<BvhJoint>,
    /// Seconds per frame.
    pub frame_time: f32,
    /// Channel values, `frames x channels`.
    pub values: Vec<f32>,
    /// Channels per frame.
    pub channel_count: usize,
    /// Non-fatal findings (a frame count that differs from the rows present).
    pub warnings: Vec<String>,
}

struct Tokens<'a> {
    lines: Vec<(usize, Vec<&'a str>)>,
    line: usize,
    word: usize,
}

impl<'a> Tokens<'a> {
    fn next(&mut self) -> Option<(usize, &'a str)> {
        while self.line < self.lines.len() {
            let (no, words) = &self.lines[self.line];
            if self.word < words.len() {
                self.word += 1;
                return Some((*no, words[self.word - 1]));
            }
            self.line += 1;
            self.word = 0;
        }
        None
    }
    fn current_line(&self) -> usize {
        self.lines
            .get(self.line)
            .map(|l| l.0)
            .unwrap_or_else(|| self.lines.last().map(|l| l.0).unwrap_or(0))
    }
}

impl Bvh {
    /// Reads a BVH file.
    pub fn read(path: &Path) -> Result<Bvh> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses BVH text; `path` names the source in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Bvh> {
        let err = |line: usize, m: String| Error::parse(path, Place::Line(line), m);
        let all: Vec<(usize, &str)> = text.lines().enumerate().map(|(i, l)| (i + 1, l)).collect();
        let motion_at = all
            .iter()
            .position(|(_, l)| l.trim() == "MOTION")
            .ok_or_else(|| Error::parse(path, Place::Whole, "no MOTION section"))?;
        let mut tok = Tokens {
            lines: all[..motion_at]
                .iter()
                .map(|(n, l)| (*n, l.split_whitespace().collect()))
                .collect(),
            line: 0,
            word: 0,
        };
        match tok.next() {
            Some((_, "HIERARCHY")) => {}
            other => {
                return Err(err(
                    other.map(|o| o.0).unwrap_or(1),
                    "expected HIERARCHY".into(),
                ));
            }
        }
        let mut joints: Vec<BvhJoint> = Vec::new();
        let mut stack: Vec<Option<usize>> = Vec::new(); // None for an End Site block
        let mut channel_count = 0usize;
        let mut expect_open = false;
        while let Some((no, t)) = tok.next() {
            match t {
                "ROOT" | "JOINT" => {
                    let (_, name) = tok
                        .next()
                        .ok_or_else(|| err(no, format!("{t} without a name")))?;
                    if t == "ROOT" && !joints.is_empty() && stack.is_empty() {
                        return Err(err(no, "a second ROOT is not supported".into()));
                    }
                    let parent = stack.iter().rev().find_map(|s| *s);
                    if t == "JOINT" && parent.is_none() {
                        return Err(err(no, format!("JOINT {name} outside any ROOT")));
                    }
                    joints.push(BvhJoint {
                        name: name.to_string(),
                        parent,
                        offset: Vec3::ZERO,
                        channels: vec![],
                        first_channel: channel_count,
                        end_site: None,
                        positions_replace_offset: false,
                    });
                    stack.push(Some(joints.len() - 1));
                    expect_open = true;
                }
                "End" => {
                    match tok.next() {
                        Some((_, "Site")) => {}
                        _ => return Err(err(no, "expected `End Site`".into())),
                    }
                    if stack.last().copied().flatten().is_none() {
                        return Err(err(no, "End Site outside a joint".into()));
                    }
                    stack.push(None);
                    expect_open = true;
                }
                "{" => {
                    if !expect_open {
                        return Err(err(no, "unexpected `{`".into()));
                    }
                    expect_open = false;
                }
                "}" => {
                    if stack.pop().is_none() {
                        return Err(err(no, "unbalanced `}`".into()));
                    }
                }
                "OFFSET" => {
                    let mut v = [0f32; 3];
                    for c in &mut v {
                        let (n2, s) = tok
                            .next()
                            .ok_or_else(|| err(no, "OFFSET needs 3 numbers".into()))?;
                        *c = s
                            .parse()
                            .ok()
                            .filter(|x: &f32| x.is_finite())
                            .ok_or_else(|| err(n2, format!("bad OFFSET value `{s}`")))?;
                    }
                    match stack.last() {
                        Some(Some(j)) => joints[*j].offset = Vec3::from_array(v),
                        Some(None) => {
                            let j = stack
                                .iter()
                                .rev()
                                .find_map(|s| *s)
                                .expect("End Site has a joint");
                            joints[j].end_site = Some(Vec3::from_array(v));
                        }
                        None => return Err(err(no, "OFFSET outside a joint".into())),
                    }
                }
                "CHANNELS" => {
                    let Some(Some(j)) = stack.last().copied() else {
                        return Err(err(no, "CHANNELS outside a joint".into()));
                    };
                    let (_, n) = tok
                        .next()
                        .ok_or_else(|| err(no, "CHANNELS without a count".into()))?;
                    let n: usize = n
                        .parse()
                        .map_err(|_| err(no, format!("bad channel count `{n}`")))?;
                    if n > 6 {
                        return Err(err(no, format!("{n} channels; at most 6 are supported")));
                    }
                    let mut chans = Vec::new();
                    for _ in 0..n {
                        let (n2, c) = tok
                            .next()
                            .ok_or_else(|| err(no, "missing channel name".into()))?;
                        // Some exporters write `XPOSITION` or `xRotation`.
                        chans.push(match c.to_ascii_lowercase().as_str() {
                            "xposition" => Channel::Xposition,
                            "yposition" => Channel::Yposition,
                            "zposition" => Channel::Zposition,
                            "xrotation" => Channel::Xrotation,
                            "yrotation" => Channel::Yrotation,
                            "zrotation" => Channel::Zrotation,
                            _ => return Err(err(n2, format!("unknown channel `{c}`"))),
                        });
                    }
                    joints[j].first_channel = channel_count;
                    channel_count += n;
                    joints[j].channels = chans;
                }
                other => return Err(err(no, format!("unexpected `{other}` in HIERARCHY"))),
            }
        }
        if !stack.is_empty() {
            return Err(err(
                tok.current_line(),
                "HIERARCHY ends inside a joint (missing `}`)".into(),
            ));
        }
        if joints.is_empty() {
            return Err(Error::parse(path, Place::Whole, "no joints"));
        }
        // MOTION
        let mut rest = all[motion_at + 1..]
            .iter()
            .filter(|(_, l)| !l.trim().is_empty());
        let (fl, frames_line) = rest
            .next()
            .ok_or_else(|| err(all[motion_at].0, "MOTION without `Frames:`".into()))?;
        let declared: usize = frames_line
            .trim()
            .strip_prefix("Frames:")
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(|| {
                err(
                    *fl,
                    format!("expected `Frames: N`, got `{}`", frames_line.trim()),
                )
            })?;
        let (tl, time_line) = rest
            .next()
            .ok_or_else(|| err(*fl, "missing `Frame Time:`".into()))?;
        let frame_time: f32 = time_line
            .trim()
            .strip_prefix("Frame Time:")
            .and_then(|s| s.trim().parse().ok())
            .filter(|t: &f32| t.is_finite() && *t > 0.0)
            .ok_or_else(|| {
                err(
                    *tl,
                    format!(
                        "expected a positive `Frame Time:`, got `{}`",
                        time_line.trim()
                    ),
                )
            })?;
        let mut values = Vec::with_capacity(declared * channel_count);
        let mut frames = 0usize;
        for (no, line) in rest {
            let before = values.len();
            for s in line.split_whitespace() {
                let v: f32 = s.parse().map_err(|_| {
                    Error::parse(
                        path,
                        Place::Line(*no),
                        format!("frame {frames}: `{s}` is not a number"),
                    )
                })?;
                if !v.is_finite() {
                    return Err(Error::parse(
                        path,
                        Place::Frame(frames),
                        format!("line {no}: value `{s}` is not finite"),
                    ));
                }
                values.push(v);
            }
            let got = values.len() - before;
            if got != channel_count {
                return Err(Error::parse(
                    path,
                    Place::Line(*no),
                    format!(
                        "frame {frames} has {got} values, the hierarchy declares {channel_count} channels"
                    ),
                ));
            }
            frames += 1;
        }
        let mut warnings = Vec::new();
        if frames != declared {
            warnings.push(format!(
                "{}: declares {declared} frames but has {frames} rows; using {frames}",
                path.display()
            ));
        }
        if frames == 0 {
            return Err(Error::parse(path, Place::Whole, "no frames"));
        }
        let replaced =
            mark_position_channels_replacing_offsets(&mut joints, &values, channel_count);
        if !replaced.is_empty() {
            warnings.push(format!(
                "{}: the position channels of {} joint(s) ({}) repeat their OFFSET; read as whole local translations",
                path.display(),
                replaced.len(),
                match replaced.len() {
                    0..=4 => replaced.join(", "),
                    n => format!("{}, and {} more", replaced[..3].join(", "), n - 3),
                }
            ));
        }
        Ok(Bvh {
            path: path.to_path_buf(),
            joints,
            frame_time,
            values,
            channel_count,
            warnings,
        })
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.values.len() / self.channel_count.max(1)
    }

    /// Index of the joint named `name`.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Local rotation and translation of every joint at `frame` (rest: all channels zero).
    /// Rotation channels compose in file order (`Zrotation Xrotation Yrotation` is Rz Rx Ry).
    pub fn local_transforms(&self, frame: Option<usize>) -> Vec<(Quat, Vec3)> {
        let row = frame.map(|f| &self.values[f * self.channel_count..(f + 1) * self.channel_count]);
        self.joints
            .iter()
            .map(|j| {
                let mut q = Quat::IDENTITY;
                let mut t = j.offset;
                if let Some(row) = row {
                    for (k, c) in j.channels.iter().enumerate() {
                        let v = row[j.first_channel + k];
                        match c.axis() {
                            Some(a) if j.positions_replace_offset => t[a] = v,
                            Some(a) => t[a] = j.offset[a] + v,
                            None => q *= c.rotation(v),
                        }
                    }
                }
                (q.normalize(), t)
            })
            .collect()
    }

    /// World rotations and positions of every joint at `frame` (`None`: the rest pose).
    pub fn world_transforms(&self, frame: Option<usize>) -> (Vec<Quat>, Vec<Vec3>) {
        let local = self.local_transforms(frame);
        let mut rot = vec![Quat::IDENTITY; self.joints.len()];
        let mut pos = vec![Vec3::ZERO; self.joints.len()];
        for (j, joint) in self.joints.iter().enumerate() {
            let (q, t) = local[j];
            match joint.parent {
                Some(p) => {
                    pos[j] = pos[p] + rot[p] * t;
                    rot[j] = (rot[p] * q).normalize();
                }
                None => {
                    pos[j] = t;
                    rot[j] = q;
                }
            }
        }
        (rot, pos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\
        JOINT Leg\n {\n  OFFSET 0 -1 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\n\
        MOTION\nFrames: 2\nFrame Time: 0.5\n0 1 0 0 0 0 0 0 0\n1 1 0 0 0 0 90 0 0\n";

    #[test]
    fn parses_hierarchy_and_motion() {
        let b = Bvh::parse(SMALL, Path::new("s.bvh")).unwrap();
        assert_eq!(b.joints.len(), 2);
        assert_eq!(b.frames(), 2);
        assert_eq!(b.frame_time, 0.5);
        assert_eq!(b.joints[1].end_site, Some(Vec3::new(0.0, -1.0, 0.0)));
        assert!(b.warnings.is_empty());
        let (rot, pos) = b.world_transforms(Some(1));
        assert!(pos[0].distance(Vec3::new(1.0, 1.0, 0.0)) < 1e-6);
        // Leg rotated 90 degrees about X: its end site (0,-1,0) goes to (0,0,-1).
        let end = pos[1] + rot[1] * b.joints[1].end_site.unwrap();
        assert!(end.distance(Vec3::new(1.0, 0.0, -1.0)) < 1e-5);
    }

    #[test]
    fn rotation_order_follows_the_file() {
        let zx = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 2 Zrotation Xrotation\n}\nMOTION\nFrames: 1\nFrame Time: 1\n90 90\n";
        let xz = zx.replace("Zrotation Xrotation", "Xrotation Zrotation");
        let a = Bvh::parse(zx, Path::new("a"))
            .unwrap()
            .local_transforms(Some(0))[0]
            .0;
        let b = Bvh::parse(&xz, Path::new("b"))
            .unwrap()
            .local_transforms(Some(0))[0]
            .0;
        let rz = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        let rx = Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
        let v = Vec3::new(0.3, -0.5, 0.8);
        assert!((a * v).distance(rz * rx * v) < 1e-5);
        assert!((b * v).distance(rx * rz * v) < 1e-5);
        assert!((a * v).distance(b * v) > 0.1, "the two orders must differ");
        let shouted = Bvh::parse(
            &zx.replace("Zrotation Xrotation", "ZROTATION xRotation"),
            Path::new("c"),
        )
        .unwrap()
        .local_transforms(Some(0))[0]
            .0;
        assert!(
            (shouted * v).distance(a * v) < 1e-6,
            "channel names are case-blind"
        );
    }

    #[test]
    fn position_channels_that_repeat_the_offset_replace_it() {
        // SMALL with the leg's translation keyed on every frame, as exporters that key every
        // joint write it: its values are the OFFSET, and the bone must keep its length.
        let keyed = SMALL
            .replace(
                "CHANNELS 3 Xrotation Yrotation Zrotation",
                "CHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation",
            )
            .replace("0 1 0 0 0 0 0 0 0\n", "0 1 0 0 0 0 0 -1 0 0 0 0\n")
            .replace("1 1 0 0 0 0 90 0 0\n", "1 1 0 0 0 0 0 -1 0 90 0 0\n");
        let plain = Bvh::parse(SMALL, Path::new("s.bvh")).unwrap();
        let b = Bvh::parse(&keyed, Path::new("k.bvh")).unwrap();
        assert!(b.joints[1].positions_replace_offset);
        assert!(
            !b.joints[0].positions_replace_offset,
            "the root's are a displacement"
        );
        assert_eq!(b.warnings.len(), 1, "{:?}", b.warnings);
        assert!(b.warnings[0].contains("`Leg`"), "{}", b.warnings[0]);
        for f in [None, Some(0), Some(1)] {
            let (_, p) = plain.world_transforms(f);
            let (_, q) = b.world_transforms(f);
            assert!(
                p.iter().zip(&q).all(|(a, b)| a.distance(*b) < 1e-6),
                "{f:?}"
            );
        }
        // A displacement (values near zero) is still added to the OFFSET.
        let nudged = keyed
            .replace("0 -1 0 90 0 0\n", "0.1 0 0 90 0 0\n")
            .replace("0 -1 0 0 0 0\n", "0 0.1 0 0 0 0\n");
        let d = Bvh::parse(&nudged, Path::new("d.bvh")).unwrap();
        assert!(!d.joints[1].positions_replace_offset);
        assert!(
            d.local_transforms(Some(0))[1]
                .1
                .distance(Vec3::new(0.0, -0.9, 0.0))
                < 1e-6
        );
    }

    #[test]
    fn a_joints_channels_replace_its_offset_when_nearer_it_than_zero() {
        let off = Vec3::new(0.0, -40.0, 3.0);
        // A displacement of a few units about the OFFSET.
        assert!(!position_channels_replace_offset(
            off,
            Vec3::new(0.1, 7.2, 0.2)
        ));
        // The OFFSET again, give or take.
        assert!(position_channels_replace_offset(
            off,
            Vec3::new(0.5, -38.0, 2.0)
        ));
        // Far off it sideways but over half of it along it.
        assert!(position_channels_replace_offset(
            off,
            Vec3::new(60.0, -25.0, 0.0)
        ));
        assert!(!position_channels_replace_offset(
            Vec3::ZERO,
            Vec3::new(1.0, 2.0, 3.0)
        ));
    }

    #[test]
    fn frame_count_mismatch_warns() {
        let t = SMALL.replace("Frames: 2", "Frames: 3");
        let b = Bvh::parse(&t, Path::new("s.bvh")).unwrap();
        assert_eq!(b.frames(), 2);
        assert_eq!(b.warnings.len(), 1);
    }

    #[test]
    fn malformed_input_names_the_place() {
        let cases: Vec<(String, Place)> = vec![
            (
                SMALL.replace("0 1 0 0 0 0 0 0 0\n", "0 1 0 0 0 0 0 0\n"),
                Place::Line(19),
            ),
            (
                SMALL.replace("1 1 0 0 0 0 90 0 0", "1 1 0 0 x 0 90 0 0"),
                Place::Line(20),
            ),
            (
                SMALL.replace("1 1 0 0 0 0 90 0 0", "1 1 0 0 nan 0 90 0 0"),
                Place::Frame(1),
            ),
            (
                SMALL.replace("OFFSET 0 -1 0\n  CHANNELS", "OFFSET 0 q 0\n  CHANNELS"),
                Place::Line(8),
            ),
            (
                SMALL.replace(
                    "Zrotation Xrotation Yrotation",
                    "Zrotation Wrotation Yrotation",
                ),
                Place::Line(5),
            ),
            (
                SMALL.replace("Frame Time: 0.5", "Frame Time: -1"),
                Place::Line(18),
            ),
            (SMALL.replace("  }\n }\n}\n", "  }\n }\n"), Place::Line(14)),
            (SMALL.replace("MOTION", "MOTON"), Place::Whole),
        ];
        for (text, place) in cases {
            match Bvh::parse(&text, Path::new("bad.bvh")) {
                Err(Error::Parse { place: p, path, .. }) => {
                    assert_eq!(p, place, "{text}");
                    assert_eq!(path, Path::new("bad.bvh"));
                }
                other => panic!("expected a parse error, got {other:?} for\n{text}"),
            }
        }
    }

    #[test]
    fn truncated_file_is_an_error_not_a_panic() {
        for cut in [5, 40, 120, 200, SMALL.len() - 3] {
            let _ = Bvh::parse(&SMALL[..cut], Path::new("cut.bvh"));
        }
    }
}
