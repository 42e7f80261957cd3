//! Where AnimNet's maps of a garment live, and how its vertices go to and from them: on the
//! body's UV chart for body-UV garments (a vertex's value is its root-frame offset from its
//! posed body sub-vertex, the dataset's convention), or on the paper's cylinder for skirts (a
//! vertex's value is its root-frame position, also the dataset's convention; its map holds the
//! displacement from the rest position, so that all maps hold centimetres to decimetres).
//!
//! Maps are planar `[3, R, R]` in [`SHIFT_SCALE_M`] units.

use crate::body::{BodyModel, MeshId, PosedBody};
use crate::garment::GarmentMapPlan;
use crate::garment::{BodySurface, MapTensor};
use crate::garment::{CylinderFrame, CylinderMapPlan};
use crate::garment::{GarmentMapping, PreparedGarment};
use crate::uv::{MapResolution, MaskEncoding, bilinear_footprint, sample_bilinear};
use glam::{Vec2, Vec3};

/// Metres a unit of a shift map tensor: offsets from the body are centimetres to a decimetre.
pub const SHIFT_SCALE_M: f32 = 0.05;

/// A garment's map layout, borrowed.
#[derive(Debug, Clone, Copy)]
pub enum AnimLayout<'a> {
    /// On the body chart.
    Body(&'a GarmentMapPlan),
    /// On the cylinder of skirts.
    Cylinder(&'a CylinderFrame, &'a CylinderMapPlan),
}

/// A garment's map layout, owned: what a dataset or the runtime keeps per garment.
#[derive(Debug, Clone)]
pub enum GarmentMaps {
    /// On the body chart.
    Body(GarmentMapPlan),
    /// On the cylinder of skirts.
    Cylinder(CylinderFrame, CylinderMapPlan),
}

impl GarmentMaps {
    /// The layout of `prep` (prepared on a body whose surface is `surface`) at `res`: the
    /// cylinder for a garment mapped on it, else the body chart.
    pub fn new(prep: &PreparedGarment, surface: &BodySurface, res: MapResolution) -> Self {
        match prep.mapping {
            GarmentMapping::Cylinder(frame) => GarmentMaps::Cylinder(
                frame,
                CylinderMapPlan::new(&frame, &prep.rest, &prep.garment.triangles, res),
            ),
            GarmentMapping::Body => GarmentMaps::Body(GarmentMapPlan::new(
                surface,
                &prep.rest,
                &prep.garment.triangles,
                &prep.correspondences,
                res,
            )),
        }
    }

    /// The borrowed layout.
    pub fn layout(&self) -> AnimLayout<'_> {
        match self {
            GarmentMaps::Body(p) => AnimLayout::Body(p),
            GarmentMaps::Cylinder(f, p) => AnimLayout::Cylinder(f, p),
        }
    }
}

impl AnimLayout<'_> {
    /// The garment's rest map tensor: `[2, R, R]` (distance, encoded mask) on the body chart,
    /// `[4, R, R]` (position, encoded mask) on the cylinder.
    pub fn rest_tensor(&self, prep: &PreparedGarment, encoding: MaskEncoding) -> MapTensor {
        match self {
            AnimLayout::Body(p) => {
                MapTensor::from_rest_map(&p.rest_map(&prep.correspondences), encoding)
            }
            AnimLayout::Cylinder(f, p) => {
                MapTensor::from_position_map(&p.map(&prep.rest), f, encoding)
            }
        }
    }
}

pub(crate) use crate::uv::planar;

impl AnimLayout<'_> {
    /// Texels per side.
    pub fn res(&self) -> usize {
        match self {
            AnimLayout::Body(p) => p.res,
            AnimLayout::Cylinder(_, p) => p.plan.res,
        }
    }

    /// Per texel: 0 empty, 1 covered, 2 in the dilation ring.
    pub fn coverage(&self) -> &[u8] {
        match self {
            AnimLayout::Body(p) => &p.plan.coverage,
            AnimLayout::Cylinder(_, p) => &p.plan.coverage,
        }
    }

    /// Per texel: 1 where covered or in the dilation ring (where the loss looks and vertices
    /// read), else 0.
    pub fn region(&self) -> Vec<f32> {
        self.coverage()
            .iter()
            .map(|&c| (c > 0) as u8 as f32)
            .collect()
    }

    /// Per texel `[R, R]`: the bilinear weights with which the garment's vertices read it
    /// ([`read`](Self::read)); summed over the texels, the vertex count. Zero outside the
    /// region, and on the region's texels that no vertex reads.
    pub fn vertex_footprint(&self, prep: &PreparedGarment) -> Vec<f32> {
        let res = self.res();
        match self {
            AnimLayout::Body(_) => {
                bilinear_footprint(prep.correspondences.iter().map(|c| c.uv), res)
            }
            AnimLayout::Cylinder(_, p) => bilinear_footprint(p.uvs.iter().copied(), res),
        }
    }

    /// The map `[3, R, R]` of per-vertex values `values` (the dataset's convention).
    pub fn map(&self, prep: &PreparedGarment, values: &[Vec3]) -> Vec<f32> {
        match self {
            AnimLayout::Body(p) => planar(&p.posed_map(values).shift, SHIFT_SCALE_M),
            AnimLayout::Cylinder(_, p) => {
                let d: Vec<Vec3> = values
                    .iter()
                    .zip(&prep.rest)
                    .map(|(v, r)| *v - *r)
                    .collect();
                planar(&p.map(&d).positions, SHIFT_SCALE_M)
            }
        }
    }

    /// Per-vertex values read back from a map `[3, R, R]` at each vertex's UV.
    pub fn read(&self, prep: &PreparedGarment, map: &[f32]) -> Vec<Vec3> {
        let res = self.res();
        let n = res * res;
        let grid: Vec<Vec3> = (0..n)
            .map(|t| Vec3::new(map[t], map[n + t], map[2 * n + t]) * SHIFT_SCALE_M)
            .collect();
        match self {
            AnimLayout::Body(_) => prep
                .correspondences
                .iter()
                .map(|c| sample_bilinear(&grid, res, c.uv))
                .collect(),
            AnimLayout::Cylinder(_, p) => p
                .uvs
                .iter()
                .zip(&prep.rest)
                .map(|(uv, r): (&Vec2, &Vec3)| *r + sample_bilinear(&grid, res, *uv))
                .collect(),
        }
    }

    /// Per-vertex values (the dataset's convention) of world positions `world` on `posed`.
    pub fn values(
        &self,
        model: &BodyModel,
        posed: &PosedBody,
        prep: &PreparedGarment,
        world: &[Vec3],
    ) -> Vec<Vec3> {
        let rf = posed.root;
        match self {
            AnimLayout::Body(_) => {
                let tris = &model.mesh(MeshId::Body).triangles;
                let pb = posed.mesh_positions(model, MeshId::Body);
                world
                    .iter()
                    .zip(&prep.correspondences)
                    .map(|(g, c)| {
                        let [a, b, d] = tris[c.triangle as usize].map(|i| pb[i as usize]);
                        rf.dir_to_root(*g - (a * c.bary.x + b * c.bary.y + d * c.bary.z))
                    })
                    .collect()
            }
            AnimLayout::Cylinder(..) => world.iter().map(|g| rf.point_to_root(*g)).collect(),
        }
    }

    /// World positions of per-vertex values on `posed`.
    pub fn world(
        &self,
        model: &BodyModel,
        posed: &PosedBody,
        prep: &PreparedGarment,
        values: &[Vec3],
    ) -> Vec<Vec3> {
        let rf = posed.root;
        match self {
            AnimLayout::Body(_) => {
                let tris = &model.mesh(MeshId::Body).triangles;
                let pb = posed.mesh_positions(model, MeshId::Body);
                prep.correspondences
                    .iter()
                    .zip(values)
                    .map(|(c, o)| {
                        let [a, b, d] = tris[c.triangle as usize].map(|i| pb[i as usize]);
                        a * c.bary.x + b * c.bary.y + d * c.bary.z + rf.heading * *o
                    })
                    .collect()
            }
            AnimLayout::Cylinder(..) => values.iter().map(|v| rf.point_to_world(*v)).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planar_splits_channels() {
        let v = [Vec3::new(1.0, 2.0, 3.0), Vec3::new(4.0, 5.0, 6.0)];
        assert_eq!(planar(&v, 0.5), vec![2.0, 8.0, 4.0, 10.0, 6.0, 12.0]);
    }
}
