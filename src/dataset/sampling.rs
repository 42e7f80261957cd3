//! The sampled recipe: instead of every garment on every motion and shape, each sequence is
//! one seeded draw of (garment unit, body shape, motion window). This is how AnimNet's data
//! gets many garments, shapes and motions at a bounded cost.

use crate::body::MacroParams;
use crate::dataset::Split;
use crate::dataset::generate::{MotionSource, sha256_hex};
use crate::motion::Bvh;
use crate::{Error, Result};
use rand::{Rng, SeedableRng};
use std::path::PathBuf;

/// A clip the sampler may draw windows from.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ClipSource {
    /// Name in the manifest (the file stem).
    pub name: String,
    /// Its file. The manifest names a committed clip by its place in the repository
    /// (`assets/poses/01_03.bvh`), so that the same recipe writes the same manifest wherever
    /// the checkout lives; other paths are written as given.
    #[serde(serialize_with = "serialize_clip_path")]
    pub path: PathBuf,
    /// Source frames.
    pub frames: usize,
    /// Seconds per source frame.
    pub frame_time: f32,
    /// sha256 of the file: the manifest keeps it, so that a model's data is known by content.
    pub sha256: String,
}

/// A committed clip's path relative to the repository, any other path as it is.
fn repository_relative(path: &std::path::Path) -> PathBuf {
    match path.strip_prefix(crate::assets::assets_dir()) {
        Ok(rest) => std::path::Path::new("assets").join(rest),
        Err(_) => path.to_path_buf(),
    }
}

fn serialize_clip_path<S: serde::Serializer>(
    path: &std::path::Path,
    serializer: S,
) -> std::result::Result<S::Ok, S::Error> {
    serde::Serialize::serialize(&repository_relative(path), serializer)
}

impl ClipSource {
    /// Reads a clip's length and checksum.
    pub fn read(path: &std::path::Path) -> Result<ClipSource> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        let bvh = Bvh::read(path)?;
        Ok(ClipSource {
            name: path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
            path: path.to_path_buf(),
            frames: bvh.frames(),
            frame_time: bvh.frame_time,
            sha256: sha256_hex(&bytes),
        })
    }
}

/// What the sampled recipe draws from.
#[derive(Debug, Clone)]
pub struct Sampling {
    /// Sequences for training and validation (every tenth is validation).
    pub samples: usize,
    /// Sequences for the test split, from `test_clips` only.
    pub test_samples: usize,
    /// Clips training and validation windows come from.
    pub train_clips: Vec<ClipSource>,
    /// Whole clips kept for the test split.
    pub test_clips: Vec<ClipSource>,
    /// Share of training sequences on random poses instead of a clip.
    pub random_share: f32,
    /// Share of training clip windows played mirrored left to right. Drawn from a stream of
    /// its own, so that a recipe with mirroring holds the same garments, shapes and windows
    /// (and the same test split) as the one without: the two differ in the mirroring alone.
    pub mirror_share: f32,
    /// Range `(slowest, fastest)` of the tempo training clip windows are played at, drawn
    /// log-uniformly (rounded to 0.01) from a stream of its own; `(1, 1)` plays them as
    /// recorded. Test windows are always played as recorded.
    pub tempo: (f32, f32),
}

/// One sequence of the sampled recipe.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedSequence {
    /// Index into the garment units ([`expand_spec`](crate::garment::expand_spec)).
    pub unit: usize,
    /// Index into the shapes.
    pub shape: usize,
    /// The motion window.
    pub motion: MotionSource,
    /// `train`, `val` or `test`.
    pub split: Split,
}

impl Sampling {
    /// Refuses a test clip that is also a training clip, by content (sha256).
    pub fn check_disjoint(&self) -> Result<()> {
        for t in &self.test_clips {
            if let Some(c) = self.train_clips.iter().find(|c| c.sha256 == t.sha256) {
                return Err(Error::InvalidArgument(format!(
                    "test clip {} has the same content as training clip {}",
                    t.path.display(),
                    c.path.display()
                )));
            }
        }
        Ok(())
    }

    /// The seeded plan: `samples` training/validation draws, then `test_samples` test draws.
    /// Windows are `frames` output frames (30 fps) starting anywhere in their clip (from
    /// frame 1: cgspeed's frame 0 is a T-pose).
    pub fn plan(
        &self,
        units: usize,
        shapes: usize,
        frames: usize,
        seed: u64,
    ) -> Result<Vec<PlannedSequence>> {
        if units == 0 || shapes == 0 {
            return Err(Error::InvalidArgument(
                "the sampled recipe needs at least one garment and one shape".into(),
            ));
        }
        if self.samples > 0 && self.train_clips.is_empty() && self.random_share <= 0.0 {
            return Err(Error::InvalidArgument(
                "no training motion: give clips or a share of random poses".into(),
            ));
        }
        if self.test_samples > 0 && self.test_clips.is_empty() {
            return Err(Error::InvalidArgument(
                "test samples asked for, but no test clip given".into(),
            ));
        }
        if !(0.0..=1.0).contains(&self.mirror_share) {
            return Err(Error::InvalidArgument(format!(
                "the mirror share is {}, not in 0..1",
                self.mirror_share
            )));
        }
        let (slowest, fastest) = self.tempo;
        if !(slowest > 0.0 && slowest <= fastest && fastest <= 4.0) {
            return Err(Error::InvalidArgument(format!(
                "the tempo range is {slowest}..{fastest}, not within 0..4 from slowest to fastest"
            )));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5A3D_1E5B);
        let mut mirror_rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x3D1B_0A77);
        let mut tempo_rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x7E3F_0C21);
        // A window played faster spans more of its clip.
        let window = |rng: &mut rand_chacha::ChaCha8Rng, c: &ClipSource, tempo: f32| {
            let need =
                ((frames as f32 / 30.0) * tempo / c.frame_time.max(1e-6)).ceil() as usize + 1;
            let last = c.frames.saturating_sub(need).max(1);
            MotionSource::Clip {
                name: c.name.clone(),
                path: c.path.clone(),
                start: rng.random_range(1..=last),
                mirrored: false,
                tempo,
            }
        };
        let mut plan = Vec::with_capacity(self.samples + self.test_samples);
        for k in 0..self.samples {
            let unit = rng.random_range(0..units);
            let shape = rng.random_range(0..shapes);
            let motion = if self.train_clips.is_empty() || rng.random::<f32>() < self.random_share {
                MotionSource::Random(k)
            } else {
                let c = &self.train_clips[rng.random_range(0..self.train_clips.len())];
                let tempo = if slowest == fastest {
                    slowest
                } else {
                    let u: f32 = tempo_rng.random();
                    (slowest * (fastest / slowest).powf(u) * 100.0).round() / 100.0
                };
                let mut w = window(&mut rng, c, tempo);
                if let MotionSource::Clip { mirrored, .. } = &mut w {
                    *mirrored = mirror_rng.random::<f32>() < self.mirror_share;
                }
                w
            };
            let split = if k % 10 == 9 {
                Split::Val
            } else {
                Split::Train
            };
            plan.push(PlannedSequence {
                unit,
                shape,
                motion,
                split,
            });
        }
        for _ in 0..self.test_samples {
            let unit = rng.random_range(0..units);
            let shape = rng.random_range(0..shapes);
            let c = &self.test_clips[rng.random_range(0..self.test_clips.len())];
            plan.push(PlannedSequence {
                unit,
                shape,
                motion: window(&mut rng, c, 1.0),
                split: Split::Test,
            });
        }
        Ok(plan)
    }
}

/// `count` body shapes spread over gender, weight and height: the default body first, then
/// alternately male and female, with weight and height from a seeded Latin hypercube (each
/// tenth of the range `0.1..0.9` used once per ten shapes).
pub fn spread_shapes(count: usize, seed: u64) -> Vec<MacroParams> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_5A9E);
    let n = count.saturating_sub(1);
    let strata = |rng: &mut rand_chacha::ChaCha8Rng| {
        let mut v: Vec<usize> = (0..n).collect();
        for i in (1..v.len()).rev() {
            v.swap(i, rng.random_range(0..=i));
        }
        v
    };
    let (w, h) = (strata(&mut rng), strata(&mut rng));
    let mut out = vec![MacroParams::default()];
    for i in 0..n {
        let at = |s: usize, rng: &mut rand_chacha::ChaCha8Rng| {
            0.1 + 0.8 * (s as f32 + rng.random_range(0.0..1.0)) / n as f32
        };
        out.push(MacroParams {
            gender: if i % 2 == 0 {
                rng.random_range(0.85..1.0)
            } else {
                rng.random_range(0.0..0.15)
            },
            age: rng.random_range(0.4..0.7),
            muscle: rng.random_range(0.3..0.7),
            weight: at(w[i], &mut rng),
            height: at(h[i], &mut rng),
            proportions: 0.5,
            ..Default::default()
        });
    }
    out.truncate(count);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_committed_clip_is_named_by_its_place_in_the_repository() {
        let committed = crate::assets::pose_clip_path("01_03");
        assert_eq!(
            repository_relative(&committed),
            std::path::Path::new("assets/poses/01_03.bvh")
        );
        let json = serde_json::to_value(ClipSource::read(&committed).unwrap()).unwrap();
        assert_eq!(json["path"], "assets/poses/01_03.bvh");
        let shared = std::path::Path::new("../shared/data/motions/cmu-cc/002_03.bvh");
        assert_eq!(repository_relative(shared), shared);
    }

    fn clip(name: &str, frames: usize, sha: &str) -> ClipSource {
        ClipSource {
            name: name.into(),
            path: format!("{name}.bvh").into(),
            frames,
            frame_time: 1.0 / 60.0,
            sha256: sha.into(),
        }
    }

    /// A recipe with test clip `t` and no mirroring.
    fn sampling(
        samples: usize,
        test_samples: usize,
        train: Vec<ClipSource>,
        random: f32,
    ) -> Sampling {
        Sampling {
            samples,
            test_samples,
            train_clips: train,
            test_clips: vec![clip("t", 300, "3")],
            random_share: random,
            mirror_share: 0.0,
            tempo: (1.0, 1.0),
        }
    }

    #[test]
    fn the_plan_is_seeded_keeps_windows_inside_clips_and_tests_on_test_clips_only() {
        let s = sampling(200, 20, vec![clip("a", 500, "1"), clip("b", 70, "2")], 0.2);
        let plan = s.plan(7, 8, 30, 1).unwrap();
        assert_eq!(plan, s.plan(7, 8, 30, 1).unwrap());
        assert_ne!(plan, s.plan(7, 8, 30, 2).unwrap());
        assert_eq!(plan.len(), 220);
        let mut randoms = 0;
        for (k, p) in plan.iter().enumerate() {
            assert!(p.unit < 7 && p.shape < 8);
            match &p.motion {
                MotionSource::Clip { name, start, .. } => {
                    let frames = [("a", 500), ("b", 70), ("t", 300)]
                        .iter()
                        .find(|(n, _)| n == name)
                        .unwrap()
                        .1;
                    // 30 output frames at 30 fps are 61 source frames at 60 fps.
                    assert!(
                        *start >= 1 && (*start + 61 <= frames || *start == 1),
                        "{p:?}"
                    );
                    assert_eq!(name == "t", k >= 200, "{p:?}");
                }
                MotionSource::Random(_) => randoms += 1,
            }
            let want = if k >= 200 {
                Split::Test
            } else if k % 10 == 9 {
                Split::Val
            } else {
                Split::Train
            };
            assert_eq!(p.split, want);
        }
        assert!(
            (20..60).contains(&randoms),
            "{randoms} random sequences of 200"
        );
    }

    #[test]
    fn a_test_clip_with_a_training_clips_content_is_refused() {
        let mut s = sampling(1, 1, vec![clip("a", 500, "same")], 0.0);
        s.test_clips = vec![clip("t", 300, "same")];
        assert!(s.check_disjoint().is_err());
    }

    #[test]
    fn mirroring_changes_nothing_but_the_mirror_flag_of_training_windows() {
        let mut s = sampling(
            300,
            30,
            vec![clip("a", 500, "1"), clip("b", 900, "2")],
            0.15,
        );
        let plain = s.plan(5, 4, 30, 7).unwrap();
        s.mirror_share = 0.5;
        let mirrored = s.plan(5, 4, 30, 7).unwrap();
        let unflag = |p: &PlannedSequence| {
            let mut p = p.clone();
            if let MotionSource::Clip { mirrored, .. } = &mut p.motion {
                *mirrored = false;
            }
            p
        };
        let flagged =
            |p: &PlannedSequence| matches!(p.motion, MotionSource::Clip { mirrored: true, .. });
        assert_eq!(plain, mirrored.iter().map(unflag).collect::<Vec<_>>());
        assert!(plain.iter().all(|p| !flagged(p)));
        assert!(
            mirrored[300..].iter().all(|p| !flagged(p)),
            "test windows stay as they are"
        );
        let clips = plain[..300]
            .iter()
            .filter(|p| matches!(p.motion, MotionSource::Clip { .. }))
            .count();
        let n = mirrored.iter().filter(|p| flagged(p)).count();
        assert!(
            (clips * 4 / 10..clips * 6 / 10).contains(&n),
            "{n} of {clips} clip windows mirrored"
        );
        s.mirror_share = 1.5;
        assert!(s.plan(5, 4, 30, 7).is_err());
    }

    #[test]
    fn a_tempo_range_plays_training_windows_faster_or_slower_and_keeps_them_in_their_clip() {
        let mut s = sampling(
            300,
            30,
            vec![clip("a", 400, "1"), clip("b", 900, "2")],
            0.15,
        );
        let plain = s.plan(5, 4, 30, 7).unwrap();
        s.tempo = (0.7, 1.6);
        let faster = s.plan(5, 4, 30, 7).unwrap();
        let tempo = |p: &PlannedSequence| match p.motion {
            MotionSource::Clip { tempo, .. } => Some(tempo),
            MotionSource::Random(_) => None,
        };
        let mut tempos = Vec::new();
        for (a, b) in plain.iter().zip(&faster) {
            // Garments, shapes, splits and which sequences are random stay as they were.
            assert_eq!((a.unit, a.shape, a.split), (b.unit, b.shape, b.split));
            assert_eq!(tempo(a).is_some(), tempo(b).is_some());
            assert!(tempo(a).is_none_or(|t| t == 1.0));
            if let MotionSource::Clip {
                name, start, tempo, ..
            } = &b.motion
            {
                let frames = if name == "a" { 400 } else { 900 };
                let span = (60.0 * tempo).ceil() as usize + 1;
                assert!(*start >= 1 && start + span <= frames, "{b:?}");
                assert_eq!((*tempo * 100.0).round() / 100.0, *tempo);
                if b.split == Split::Test {
                    assert_eq!(*tempo, 1.0, "test windows are played as recorded");
                } else {
                    tempos.push(*tempo);
                }
            }
        }
        assert!(tempos.iter().all(|t| (0.7..=1.6).contains(t)));
        let below = tempos.iter().filter(|&&t| t < 1.0).count();
        // log-uniform: ln(1/0.7) / ln(1.6/0.7) = 43 % below 1.
        assert!(
            (tempos.len() * 3 / 10..tempos.len() * 6 / 10).contains(&below),
            "{below} of {} slower",
            tempos.len()
        );
        s.tempo = (1.2, 1.0);
        assert!(s.plan(5, 4, 30, 7).is_err());
        s.tempo = (0.0, 1.0);
        assert!(s.plan(5, 4, 30, 7).is_err());
    }

    #[test]
    fn spread_shapes_cover_both_genders_and_the_weight_and_height_range() {
        let s = spread_shapes(9, 3);
        assert_eq!(s.len(), 9);
        assert_eq!(s[0], MacroParams::default());
        let rest = &s[1..];
        assert_eq!(rest.iter().filter(|p| p.gender > 0.5).count(), 4);
        for f in [|p: &MacroParams| p.weight, |p: &MacroParams| p.height] {
            let mut v: Vec<f32> = rest.iter().map(f).collect();
            v.sort_by(f32::total_cmp);
            // One shape in each eighth of 0.1..0.9.
            for (i, x) in v.iter().enumerate() {
                assert!((0.1 + 0.1 * i as f32..0.1 + 0.1 * (i + 1) as f32).contains(x));
            }
        }
    }
}
