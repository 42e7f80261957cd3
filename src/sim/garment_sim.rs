//! One garment's cloth with its attachments, and the settings of a garment simulation. The
//! cloth lives in the character's root frame (root translation and heading removed), so
//! locomotion does not fling it: only the body's motion relative to its root drives it. The
//! loop that drives it with a body in motion is [`GarmentStepper`](crate::sim::GarmentStepper).

use crate::garment::GarmentKind;
use crate::garment::PreparedGarment;
use crate::sim::{Attachment, Cloth, ClothParams, Collider, LongRange, MeshCollider};
use crate::{Divergence, Error, Result};
use glam::Vec3;

/// Settings of a garment simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveParams {
    /// Cloth settings. Default: 6 substeps a source frame, 4 constraint iterations a substep,
    /// damping 1/s, 2 mm thickness, friction 0.2 (cloth on skin).
    pub cloth: ClothParams,
    /// Area density, kg/m². Default: `0.15`.
    pub density: f32,
    /// Stretch compliance. Default: `1e-7`.
    pub stretch_compliance: f32,
    /// Bending stiffness of the fabric, N·m. Default: `1e-5` (cotton jersey; KES bending
    /// rigidities of shirting and knits are 1e-6 to 1e-5 N·m).
    pub bend_stiffness: f32,
    /// Seconds of draping in the rest pose. Default: `0.5`.
    pub drape_s: f32,
    /// Seconds of blending from the rest pose to the first frame. Default: `0.5`.
    pub blend_s: f32,
    /// Output frames per second. Default: `30.0`.
    pub output_fps: f32,
    /// Longest step, seconds: a longer source frame (a 60 fps clip, a runtime frame) is
    /// stepped in parts of about this, poses interpolated. Default: `1/120`, the CMU clips'
    /// frame.
    pub max_step_s: f32,
}

impl Default for DriveParams {
    fn default() -> Self {
        DriveParams {
            cloth: ClothParams {
                substeps: 6,
                iterations: 4,
                damping: 1.0,
                thickness: 0.002,
                friction: 0.2,
                ..Default::default()
            },
            density: 0.15,
            stretch_compliance: 1e-7,
            bend_stiffness: 1e-5,
            drape_s: 0.5,
            blend_s: 0.5,
            output_fps: 30.0,
            max_step_s: 1.0 / 120.0,
        }
    }
}

impl DriveParams {
    /// Source frames of length `source_dt` seconds an output frame spans (at least one).
    pub fn source_frames_per_output(&self, source_dt: f32) -> usize {
        ((1.0 / self.output_fps) / source_dt).round().max(1.0) as usize
    }

    /// Steps of about `max_step_s` a span of `dt` seconds is simulated in (at least one), so
    /// that a motion is simulated alike whatever rate its clip was sampled at.
    pub fn parts_of_step(&self, dt: f32) -> usize {
        (dt / self.max_step_s).round().max(1.0) as usize
    }
}

/// A particle faster than this means the simulation has become unstable.
pub const MAX_SPEED_M_S: f32 = 50.0;

/// Vertices attached to their skinned positions: the top band of a lower garment (waistband),
/// the top band of a top or jumpsuit (collar and shoulders).
fn attached_vertices(kind: GarmentKind, rest: &[Vec3]) -> Vec<u32> {
    let top = rest.iter().map(|p| p.y).fold(f32::MIN, f32::max);
    let band = kind.attached_band_m();
    (0..rest.len() as u32)
        .filter(|&v| rest[v as usize].y > top - band)
        .collect()
}

/// How far a garment's cloth is from where it should be, after a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClothMeasure {
    /// Fraction of the particles inside the body.
    pub penetration: f32,
    /// Mean relative edge stretch weighted by rest length, Σ|l − l0| / Σ l0: the fabric's
    /// strain, whatever the mesh density. (An unweighted mean counts the sub-4 mm edges of
    /// seams, pockets and belt loops, 29 % of the edges of female_casualsuit02/lower, as much
    /// as the panels, and a 0.1 mm contact push is a 20 % strain on a 0.5 mm edge.)
    pub stretch: f32,
    /// Unweighted mean of |l − l0| / l0 over the edges, kept for comparison.
    pub stretch_per_edge: f32,
}

impl ClothMeasure {
    /// A sequence's figures from its frames': the worst penetration and the mean stretches
    /// (zeros for no frames).
    pub fn over_frames(frames: impl IntoIterator<Item = ClothMeasure>) -> ClothMeasure {
        let (mut out, mut n) = (ClothMeasure::default(), 0usize);
        for m in frames {
            out.penetration = out.penetration.max(m.penetration);
            out.stretch += m.stretch;
            out.stretch_per_edge += m.stretch_per_edge;
            n += 1;
        }
        out.stretch /= n.max(1) as f32;
        out.stretch_per_edge /= n.max(1) as f32;
        out
    }
}

/// A garment's cloth with its attachments, in the root frame.
#[derive(Debug, Clone)]
pub struct GarmentSim {
    cloth: Cloth,
    params: DriveParams,
    name: String,
}

impl GarmentSim {
    /// The cloth of `prep` in its rest shape: top band attached, every other vertex hanging from
    /// its nearest attachment by a long-range limit 10 % past its rest distance.
    pub fn new(prep: &PreparedGarment, params: &DriveParams) -> Self {
        let mut cloth = Cloth::from_mesh(
            &prep.rest,
            &prep.garment.triangles,
            params.density,
            params.stretch_compliance,
            params.bend_stiffness,
        );
        let attached = attached_vertices(prep.garment.kind, &prep.rest);
        for &v in &attached {
            cloth.attachments.push(Attachment {
                v,
                target: prep.rest[v as usize],
                compliance: 1e-7,
            });
        }
        if !attached.is_empty() {
            for v in 0..prep.rest.len() as u32 {
                let (k, d) = attached
                    .iter()
                    .enumerate()
                    .map(|(k, &a)| (k, prep.rest[a as usize].distance(prep.rest[v as usize])))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("attachments exist");
                if d > 0.0 {
                    cloth.long_range.push(LongRange {
                        v,
                        anchor: k as u32,
                        max: d * 1.1,
                    });
                }
            }
        }
        GarmentSim {
            cloth,
            params: *params,
            name: prep.garment.name.clone(),
        }
    }

    /// Particle positions, root frame.
    pub fn positions(&self) -> &[Vec3] {
        &self.cloth.x
    }

    /// The settings.
    pub fn params(&self) -> &DriveParams {
        &self.params
    }

    /// One step of `dt` seconds (the settings' substeps) against the root-frame body collider,
    /// attachments moved to `targets` (the skinned garment, root frame). A step that diverges
    /// (NaN, or a particle faster than [`MAX_SPEED_M_S`]) is [`Error::Diverged`], without a frame
    /// (the caller knows it).
    pub fn step(&mut self, dt: f32, body: &MeshCollider, targets: &[Vec3]) -> Result<()> {
        self.step_with(dt, self.params.cloth.substeps, body, targets)
    }

    /// [`GarmentSim::step`] with `substeps` substeps.
    pub fn step_with(
        &mut self,
        dt: f32,
        substeps: usize,
        body: &MeshCollider,
        targets: &[Vec3],
    ) -> Result<()> {
        self.step_full(dt, substeps, &[body], targets)
    }

    /// [`GarmentSim::step`] against several colliders: the body and the garments under this
    /// one (an outfit simulated in layers).
    pub fn step_colliders(
        &mut self,
        dt: f32,
        colliders: &[&dyn Collider],
        targets: &[Vec3],
    ) -> Result<()> {
        self.step_full(dt, self.params.cloth.substeps, colliders, targets)
    }

    fn step_full(
        &mut self,
        dt: f32,
        substeps: usize,
        colliders: &[&dyn Collider],
        targets: &[Vec3],
    ) -> Result<()> {
        for a in self.cloth.attachments.iter_mut() {
            a.target = targets[a.v as usize];
        }
        let params = ClothParams {
            substeps,
            ..self.params.cloth
        };
        self.cloth.step(dt, &params, colliders);
        let fastest = self
            .cloth
            .v
            .iter()
            .map(|v| v.length())
            .fold(0.0f32, f32::max);
        let reason = if !fastest.is_finite() || self.cloth.x.iter().any(|p| !p.is_finite()) {
            Divergence::NotFinite
        } else if fastest > MAX_SPEED_M_S {
            Divergence::TooFast { speed_m_s: fastest }
        } else {
            return Ok(());
        };
        Err(Error::Diverged {
            garment: self.name.clone(),
            frame: None,
            reason,
        })
    }

    /// Penetration and stretch of the current state against `body` (root frame).
    pub fn measure(&self, body: &MeshCollider) -> ClothMeasure {
        let x = &self.cloth.x;
        let inside = x
            .iter()
            .filter(|p| body.signed_distance(**p).0 < 0.0)
            .count();
        let (stretch, stretch_per_edge) = edge_stretch(
            self.cloth
                .distances
                .iter()
                .map(|d| (d.rest, x[d.a as usize].distance(x[d.b as usize]))),
        );
        ClothMeasure {
            penetration: inside as f32 / x.len().max(1) as f32,
            stretch,
            stretch_per_edge,
        }
    }
}

/// The stretch of edges given as (rest length, length): the mean relative change weighted by
/// rest length, Σ|l − l0| / Σ l0, and the unweighted mean of |l − l0| / l0 (zeros for none).
pub fn edge_stretch(edges: impl IntoIterator<Item = (f32, f32)>) -> (f32, f32) {
    let (mut change, mut length, mut per_edge, mut n) = (0f64, 0f64, 0f64, 0usize);
    for (l0, l) in edges {
        let dl = (l - l0).abs() as f64;
        change += dl;
        length += l0 as f64;
        per_edge += dl / l0.max(1e-9) as f64;
        n += 1;
    }
    (
        (change / length.max(1e-12)) as f32,
        (per_edge / n.max(1) as f64) as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edge_stretch_weights_by_rest_length() {
        // A 1 m edge 2 % long and a 1 cm edge 50 % short: by length (0.02 + 0.005) / 1.01,
        // per edge (0.02 + 0.5) / 2.
        let (by_length, per_edge) = edge_stretch([(1.0, 1.02), (0.01, 0.005)]);
        assert!((by_length - 0.025 / 1.01).abs() < 1e-6, "{by_length}");
        assert!((per_edge - 0.26).abs() < 1e-6, "{per_edge}");
        assert_eq!(edge_stretch([]), (0.0, 0.0));
    }

    #[test]
    fn a_sequence_keeps_its_worst_penetration_and_mean_stretches() {
        let frame = |penetration, stretch, stretch_per_edge| ClothMeasure {
            penetration,
            stretch,
            stretch_per_edge,
        };
        let s = ClothMeasure::over_frames([frame(0.01, 0.02, 0.04), frame(0.03, 0.04, 0.02)]);
        assert_eq!(s, frame(0.03, 0.03, 0.03));
        assert_eq!(ClothMeasure::over_frames([]), ClothMeasure::default());
    }
}
