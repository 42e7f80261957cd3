//! Rest-pose garment maps on one body, both ways: a prepared garment to its [`MapTensor`], and a
//! tensor (a garment's own, or one ParamNet decoded or interpolated) back to vertices at the
//! garment's own UVs (resample) and to a mesh of its own (regenerate). Training, evaluation and
//! the runtime all go through here.

use crate::body::{BodyModel, ShapedBody};
use crate::garment::BodySurface;
use crate::garment::MapTensor;
use crate::garment::{CylinderFrame, CylinderMapPlan, PositionMap};
use crate::garment::{GarmentMapPlan, GarmentUvMap, rebuild};
use crate::garment::{GarmentMapping, PreparedGarment};
use crate::garment::{RegeneratedMesh, regenerate};
use crate::rig::Pose;
use crate::uv::{BodyMaps, BodyUvRaster, MapResolution, MaskEncoding, sample_bilinear};
use crate::{Error, Result};
use glam::Vec3;

/// One body's rest surface and rest maps at one resolution.
#[derive(Debug, Clone)]
pub struct RestMapper {
    /// Resolution of the maps.
    pub res: MapResolution,
    /// The rest body surface (correspondences live on it).
    pub surface: BodySurface,
    /// The body's rest-pose position and normal maps (root frame = rest frame).
    pub body_maps: BodyMaps,
    /// The cylinder every skirt is mapped on for the networks: the body's own, so that a texel
    /// means the same place in every skirt (0.2 m above the root, as in the paper).
    pub skirt_frame: CylinderFrame,
}

impl RestMapper {
    /// The mapper of `body` at `res`.
    pub fn new(model: &BodyModel, body: &ShapedBody, res: MapResolution) -> Result<Self> {
        let rest = body.pose(&Pose::rest(body.skeleton.len()), Default::default())?;
        Ok(RestMapper {
            res,
            surface: BodySurface::new(model, body),
            body_maps: BodyUvRaster::new(model, res).render_new(model, &rest),
            skirt_frame: CylinderFrame::for_body(body, &[]),
        })
    }

    /// The garment's lossless tensor: its own maps at this resolution. A skirt that reaches
    /// above the standard cylinder's disk is refused (its map would fold onto the centre).
    pub fn tensor(&self, prep: &PreparedGarment, encoding: MaskEncoding) -> Result<MapTensor> {
        Ok(match prep.mapping {
            GarmentMapping::Body => MapTensor::from_rest_map(&self.body_map(prep), encoding),
            GarmentMapping::Cylinder(_) => {
                let (_, map) = self.cylinder_map(prep)?;
                MapTensor::from_position_map(&map, &self.skirt_frame, encoding)
            }
        })
    }

    fn body_map(&self, prep: &PreparedGarment) -> GarmentUvMap {
        GarmentMapPlan::new(
            &self.surface,
            &prep.rest,
            &prep.garment.triangles,
            &prep.correspondences,
            self.res,
        )
        .rest_map(&prep.correspondences)
    }

    fn cylinder_map(&self, prep: &PreparedGarment) -> Result<(CylinderMapPlan, PositionMap)> {
        let top = prep.rest.iter().map(|p| p.y).fold(f32::MIN, f32::max);
        if top >= self.skirt_frame.y0 {
            return Err(Error::InvalidArgument(format!(
                "{}: the skirt's top ({top:.3} m) is above the cylinder's disk at {:.3} m",
                prep.garment.name, self.skirt_frame.y0
            )));
        }
        let plan = CylinderMapPlan::new(
            &self.skirt_frame,
            &prep.rest,
            &prep.garment.triangles,
            self.res,
        );
        let map = plan.map(&prep.rest);
        Ok((plan, map))
    }

    /// The garment's vertices read from `tensor` at their own UVs (rest pose, artist topology).
    pub fn resample(
        &self,
        prep: &PreparedGarment,
        tensor: &MapTensor,
        encoding: MaskEncoding,
    ) -> Result<Vec<Vec3>> {
        self.check_res(tensor)?;
        match prep.mapping {
            GarmentMapping::Body => {
                let map = tensor.to_rest_map(encoding)?;
                Ok(rebuild::resample_rest(
                    &map,
                    &prep.correspondences,
                    &self.surface,
                ))
            }
            GarmentMapping::Cylinder(_) => {
                let map = tensor.to_position_map(&self.skirt_frame, encoding)?;
                Ok(prep
                    .rest
                    .iter()
                    .map(|p| sample_bilinear(&map.positions, map.res, self.skirt_frame.uv(*p)))
                    .collect())
            }
        }
    }

    /// A mesh of its own from `tensor` alone (regenerate mode): a body-UV garment when the
    /// tensor has 2 channels, a skirt when it has 4.
    pub fn regenerate(
        &self,
        tensor: &MapTensor,
        encoding: MaskEncoding,
    ) -> Result<RegeneratedMesh> {
        self.check_res(tensor)?;
        let r = tensor.res;
        if tensor.channels == 4 {
            let map = tensor.to_position_map(&self.skirt_frame, encoding)?;
            let pts: Vec<Option<Vec3>> = (0..r * r)
                .map(|i| map.mask[i].then(|| map.positions[i]))
                .collect();
            let c = self.skirt_frame.centre;
            return Ok(regenerate(&pts, r, &|i| {
                let p = map.positions[i];
                Vec3::new(p.x - c.x, 0.0, p.z - c.y)
            }));
        }
        let map = tensor.to_rest_map(encoding)?;
        let maps = &self.body_maps;
        let pts: Vec<Option<Vec3>> = (0..r * r)
            .map(|i| {
                (map.mask[i] && maps.coverage[i] != 0)
                    .then(|| maps.positions[i] + maps.normals[i] * map.distance[i])
            })
            .collect();
        Ok(regenerate(&pts, r, &|i| maps.normals[i]))
    }

    fn check_res(&self, tensor: &MapTensor) -> Result<()> {
        if tensor.res != self.res.texels() {
            return Err(Error::InvalidArgument(format!(
                "a {}² map on a mapper at {}²",
                tensor.res,
                self.res.texels()
            )));
        }
        Ok(())
    }
}

/// How well a map tensor gives a garment back (the `eval paramnet` figures).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Reconstruction {
    /// Resample mode: mean vertex error over every vertex, mm.
    pub v2v_mean_mm: f32,
    /// Resample mode: 95th percentile, mm.
    pub v2v_p95_mm: f32,
    /// Regenerate mode: chamfer against the garment's own mesh, mm.
    pub chamfer_mm: f32,
    /// The tensor's mask against the garment's own.
    pub mask_iou: f32,
}

impl RestMapper {
    /// The figures of `tensor` as a reconstruction of `prep`.
    pub fn reconstruction(
        &self,
        prep: &PreparedGarment,
        tensor: &MapTensor,
        encoding: MaskEncoding,
    ) -> Result<Reconstruction> {
        let own = self.tensor(prep, MaskEncoding::BiDistance)?;
        let resampled = self.resample(prep, tensor, encoding)?;
        let mut errs: Vec<f32> = resampled
            .iter()
            .zip(&prep.rest)
            .map(|(a, b)| a.distance(*b) * 1e3)
            .collect();
        errs.sort_by(f32::total_cmp);
        let n = errs.len().max(1);
        let regenerated = self.regenerate(tensor, encoding)?;
        Ok(Reconstruction {
            v2v_mean_mm: errs.iter().sum::<f32>() / n as f32,
            v2v_p95_mm: errs
                .get((errs.len() * 95 / 100).min(n - 1))
                .copied()
                .unwrap_or(0.0),
            chamfer_mm: crate::garment::chamfer_mm(
                &prep.rest,
                &prep.garment.triangles,
                &regenerated,
            ),
            mask_iou: mask_iou(&tensor.mask(), &own.mask()),
        })
    }
}

/// Intersection over union of two masks (1 when both are empty).
pub fn mask_iou(a: &[bool], b: &[bool]) -> f32 {
    let (mut inter, mut union) = (0usize, 0usize);
    for (x, y) in a.iter().zip(b) {
        inter += (*x && *y) as usize;
        union += (*x || *y) as usize;
    }
    if union == 0 {
        1.0
    } else {
        inter as f32 / union as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iou_of_simple_masks() {
        assert_eq!(mask_iou(&[true, true, false], &[true, false, false]), 0.5);
        assert_eq!(mask_iou(&[false; 3], &[false; 3]), 1.0);
        assert_eq!(mask_iou(&[true, false], &[false, true]), 0.0);
    }
}
