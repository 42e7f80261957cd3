//! What a connected piece of an outfit covers on the rest body: its arms, how it goes round the
//! legs (one loop round each, or one round both), how high it reaches. An outfit is split by
//! these, not by a height, so a long top stays whole however far below the waist it hangs and a
//! skirt is told from trousers by its shape alone (real skirts bind to `helper-tights` too).

use glam::Vec3;

/// Heights and widths of a shaped body in its rest pose that the classification reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyLandmarks {
    /// Midway between the lower back and spine joints, metres.
    pub waist_y: f32,
    /// The Spine1 joint: a piece reaching above it covers the chest.
    pub chest_y: f32,
    /// The lowest point of the body's midline above the knees: where the legs part.
    pub crotch_y: f32,
    /// The left knee joint.
    pub knee_y: f32,
    /// The shoulder joints' distance from the midline: sleeves lie further out.
    pub shoulder_x: f32,
}

/// The rig's waist: midway between the lower back and spine joints' heights (what the
/// procedural garments are cut at and what the outfit split reads as the waist).
pub(crate) fn waist_height(lower_back_y: f32, spine_y: f32) -> f32 {
    0.5 * (lower_back_y + spine_y)
}

impl BodyLandmarks {
    /// Reads the landmarks from a skeleton's joint heads (`y_of` gives a named joint's height,
    /// `shoulder_x` the arm joint's distance from the midline) and the body's skin vertices.
    pub fn new(
        y_of: impl Fn(&str) -> Option<f32>,
        shoulder_x: Option<f32>,
        skin: &[Vec3],
    ) -> BodyLandmarks {
        let waist_y = match (y_of("LowerBack"), y_of("Spine")) {
            (Some(a), Some(b)) => waist_height(a, b),
            _ => 0.0,
        };
        let chest_y = y_of("Spine1").unwrap_or(waist_y + 0.15);
        let knee_y = y_of("LeftLeg").unwrap_or(waist_y - 0.5);
        // The skin is symmetric with vertices on the midline; the lowest of them between the
        // knees and the waist is the crotch.
        let crotch_y = skin
            .iter()
            .filter(|p| p.x.abs() < 0.004 && p.y > knee_y && p.y < waist_y)
            .map(|p| p.y)
            .fold(f32::MAX, f32::min);
        let crotch_y = if crotch_y == f32::MAX {
            0.5 * (waist_y + knee_y)
        } else {
            crotch_y
        };
        BodyLandmarks {
            waist_y,
            chest_y,
            crotch_y,
            knee_y,
            shoulder_x: shoulder_x.unwrap_or(0.17),
        }
    }
}

/// How a piece goes round the legs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegCover {
    /// It does not reach below the crotch (or only in scraps).
    None,
    /// One loop round each leg: trousers, shorts, the legs of a suit.
    Separately,
    /// One loop round both legs: a skirt, a dress, a long coat.
    Together,
}

/// What a piece covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PieceCover {
    /// Share of its vertices further out than the shoulder joints and above the waist.
    pub arms: f32,
    /// Share of its vertices above the waist.
    pub above_waist: f32,
    /// Whether it reaches above the chest joint.
    pub reaches_chest: bool,
    /// How it goes round the legs.
    pub legs: LegCover,
}

impl PieceCover {
    /// Whether it has sleeves: more than 3 % of it out along the arms.
    pub fn has_sleeves(&self) -> bool {
        self.arms > 0.03
    }
}

/// Half-width of the band round the midline a loop must cross on both sides to go round both
/// legs, metres: the inner legs of trousers stay outside it below the crotch.
const MIDLINE_HALF_WIDTH_M: f32 = 0.02;
/// Below the body's crotch, where the slices start: a loose trouser's own crotch hangs lower.
const SLICE_START_BELOW_CROTCH_M: f32 = 0.06;
/// Spacing of the slices between there and the knees.
const SLICE_STEP_M: f32 = 0.02;
/// A section shorter than this is a scrap (a pocket's edge, a belt loop), not a loop.
const MIN_LOOP_LENGTH_M: f32 = 0.1;

/// Classifies a piece: `pos` are its vertices on the rest body, `triangles` over them.
pub fn piece_cover(pos: &[Vec3], triangles: &[[u32; 3]], marks: &BodyLandmarks) -> PieceCover {
    let n = pos.len().max(1) as f32;
    let arms = pos
        .iter()
        .filter(|p| p.x.abs() > marks.shoulder_x && p.y > marks.waist_y)
        .count() as f32
        / n;
    let above_waist = pos.iter().filter(|p| p.y > marks.waist_y).count() as f32 / n;
    let reaches_chest = pos.iter().any(|p| p.y > marks.chest_y);
    let (mut together, mut separately) = (0, 0);
    let mut y = marks.crotch_y - SLICE_START_BELOW_CROTCH_M;
    while y > marks.knee_y {
        let loops: Vec<SectionLoop> = plane_sections(pos, triangles, y)
            .into_iter()
            .filter(|l| l.length >= MIN_LOOP_LENGTH_M)
            .collect();
        let crosses = loops
            .iter()
            .any(|l| l.min_x < -MIDLINE_HALF_WIDTH_M && l.max_x > MIDLINE_HALF_WIDTH_M);
        let left = loops.iter().any(|l| l.min_x >= -MIDLINE_HALF_WIDTH_M);
        let right = loops.iter().any(|l| l.max_x <= MIDLINE_HALF_WIDTH_M);
        if crosses {
            together += 1;
        } else if left && right {
            separately += 1;
        }
        y -= SLICE_STEP_M;
    }
    let legs = if together == 0 && separately == 0 {
        LegCover::None
    } else if together > separately {
        LegCover::Together
    } else {
        LegCover::Separately
    };
    PieceCover {
        arms,
        above_waist,
        reaches_chest,
        legs,
    }
}

/// One connected part of a mesh's section by a horizontal plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionLoop {
    /// Its leftmost and rightmost x, metres.
    pub min_x: f32,
    /// See `min_x`.
    pub max_x: f32,
    /// Its length, metres.
    pub length: f32,
}

/// The connected parts of the section of a mesh by the plane at height `y`: each triangle the
/// plane crosses gives a segment between two of its edges, and segments that share a mesh edge
/// belong to the same part.
pub fn plane_sections(pos: &[Vec3], triangles: &[[u32; 3]], y: f32) -> Vec<SectionLoop> {
    use std::collections::HashMap;
    // Union-find over the crossed edges; each crossed triangle joins its two crossed edges.
    let mut edge_id: HashMap<(u32, u32), usize> = HashMap::new();
    let mut points: Vec<Vec3> = Vec::new();
    let mut parent: Vec<usize> = Vec::new();
    let mut segments: Vec<(usize, usize)> = Vec::new();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in triangles {
        let mut crossed = [0usize; 2];
        let mut k = 0;
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            let (pa, pb) = (pos[a as usize], pos[b as usize]);
            if (pa.y >= y) == (pb.y >= y) || k == 2 {
                continue;
            }
            let key = (a.min(b), a.max(b));
            let id = *edge_id.entry(key).or_insert_with(|| {
                let s = (y - pa.y) / (pb.y - pa.y);
                points.push(pa.lerp(pb, s));
                parent.push(parent.len());
                parent.len() - 1
            });
            crossed[k] = id;
            k += 1;
        }
        if k == 2 {
            let (a, b) = (find(&mut parent, crossed[0]), find(&mut parent, crossed[1]));
            if a != b {
                parent[a] = b;
            }
            segments.push((crossed[0], crossed[1]));
        }
    }
    let mut parts: HashMap<usize, SectionLoop> = HashMap::new();
    for &(a, b) in &segments {
        let root = find(&mut parent, a);
        let l = parts.entry(root).or_insert(SectionLoop {
            min_x: f32::MAX,
            max_x: f32::MIN,
            length: 0.0,
        });
        for p in [points[a], points[b]] {
            l.min_x = l.min_x.min(p.x);
            l.max_x = l.max_x.max(p.x);
        }
        l.length += points[a].distance(points[b]);
    }
    parts.into_values().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A vertical tube of radius `r` round `(cx, cz)` from `y0` to `y1`.
    fn tube(cx: f32, r: f32, y0: f32, y1: f32, base: u32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let (seg, rows) = (16u32, 10u32);
        let mut pos = Vec::new();
        for j in 0..=rows {
            let y = y0 + (y1 - y0) * j as f32 / rows as f32;
            for i in 0..seg {
                let a = std::f32::consts::TAU * i as f32 / seg as f32;
                pos.push(Vec3::new(cx + r * a.cos(), y, r * a.sin()));
            }
        }
        let mut tris = Vec::new();
        for j in 0..rows {
            for i in 0..seg {
                let v = |i: u32, j: u32| base + j * seg + i % seg;
                tris.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                tris.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        (pos, tris)
    }

    fn marks() -> BodyLandmarks {
        BodyLandmarks {
            waist_y: 1.0,
            chest_y: 1.2,
            crotch_y: 0.8,
            knee_y: 0.45,
            shoulder_x: 0.17,
        }
    }

    #[test]
    fn a_tube_round_each_leg_is_separate_and_one_round_both_is_together() {
        let (mut pos, mut tris) = tube(-0.1, 0.07, 0.5, 0.8, 0);
        let (p2, t2) = tube(0.1, 0.07, 0.5, 0.8, pos.len() as u32);
        pos.extend(p2);
        tris.extend(t2);
        let c = piece_cover(&pos, &tris, &marks());
        assert_eq!(c.legs, LegCover::Separately);
        assert!(!c.has_sleeves() && !c.reaches_chest);
        let (pos, tris) = tube(0.0, 0.22, 0.5, 1.0, 0);
        assert_eq!(piece_cover(&pos, &tris, &marks()).legs, LegCover::Together);
        // Above the crotch only: neither.
        let (pos, tris) = tube(0.0, 0.2, 0.85, 1.3, 0);
        let c = piece_cover(&pos, &tris, &marks());
        assert_eq!(c.legs, LegCover::None);
        assert!(c.reaches_chest);
    }

    #[test]
    fn a_section_of_a_tube_is_one_loop_of_its_circumference() {
        let (pos, tris) = tube(0.3, 0.1, 0.0, 1.0, 0);
        let s = plane_sections(&pos, &tris, 0.55);
        assert_eq!(s.len(), 1);
        // A 16-gon's perimeter is within 1 % of the circle's.
        assert!((s[0].length - std::f32::consts::TAU * 0.1).abs() < 0.01);
        assert!((s[0].min_x - 0.2).abs() < 1e-3 && (s[0].max_x - 0.4).abs() < 1e-3);
        assert!(plane_sections(&pos, &tris, 1.5).is_empty());
    }
}
