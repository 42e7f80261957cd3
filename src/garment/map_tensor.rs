//! Garment maps as the networks read them: planar f32 images, channel-major `[C, R, R]`,
//! assembled here without burn so that training, evaluation and the runtime share one path.
//!
//! A body-UV garment is 2 channels: its normal distance in units of [`DISTANCE_SCALE_M`] and
//! its encoded mask. A skirt is 4 channels: its rest positions relative to the cylinder's disk
//! centre, in units of [`POSITION_SCALE_M`], and its encoded mask. Values are kept in the
//! rasterizer's dilation ring past the mask (zero beyond it), so that bilinear reads at the
//! garment's boundary vertices stay valid; the networks learn them too.

use crate::garment::GarmentUvMap;
use crate::garment::{CylinderFrame, PositionMap};
use crate::uv::MaskEncoding;
use crate::{Error, Result};
use glam::Vec3;

/// Normal distances are stored divided by this (garments sit 2 to 60 mm off the body).
pub const DISTANCE_SCALE_M: f32 = 0.05;
/// Skirt positions are stored divided by this (a skirt spans about a metre).
pub const POSITION_SCALE_M: f32 = 0.5;

/// A map as a planar image: `data[c * R * R + y * R + x]`.
#[derive(Debug, Clone, PartialEq)]
pub struct MapTensor {
    /// Texels per side.
    pub res: usize,
    /// Channels.
    pub channels: usize,
    /// Channel-major values.
    pub data: Vec<f32>,
}

impl MapTensor {
    /// A tensor from planar values, refused when the length does not match.
    pub fn new(res: usize, channels: usize, data: Vec<f32>) -> Result<Self> {
        if data.len() != res * res * channels {
            return Err(Error::InvalidArgument(format!(
                "map tensor of {} values, expected {channels} x {res} x {res}",
                data.len()
            )));
        }
        Ok(MapTensor {
            res,
            channels,
            data,
        })
    }

    /// One channel's texels.
    pub fn channel(&self, c: usize) -> &[f32] {
        let n = self.res * self.res;
        &self.data[c * n..(c + 1) * n]
    }

    /// The mask channel (always the last).
    pub fn mask_channel(&self) -> &[f32] {
        self.channel(self.channels - 1)
    }

    /// The mask the tensor stands for (encoded T > 0).
    pub fn mask(&self) -> Vec<bool> {
        self.mask_channel().iter().map(|&t| t > 0.0).collect()
    }

    /// The loss region of a bi-distance encoded tensor: 1 on the mask and `rings` texels past
    /// it, where boundary vertices still read the map bilinearly; 0 elsewhere.
    pub fn loss_region(&self, rings: f32) -> Vec<f32> {
        MaskEncoding::BiDistance
            .decode_texels(self.mask_channel(), self.res)
            .iter()
            .map(|&d| if d > -rings - 1e-3 { 1.0 } else { 0.0 })
            .collect()
    }

    /// A body-UV rest map: `[distance / DISTANCE_SCALE_M, encoded T]`.
    pub fn from_rest_map(m: &GarmentUvMap, encoding: MaskEncoding) -> Self {
        let mut data: Vec<f32> = m.distance.iter().map(|d| d / DISTANCE_SCALE_M).collect();
        data.extend(encoding.encode(&m.t_mask, m.res));
        MapTensor {
            res: m.res,
            channels: 2,
            data,
        }
    }

    /// The rest map a 2-channel tensor stands for (a decoded or interpolated garment).
    pub fn to_rest_map(&self, encoding: MaskEncoding) -> Result<GarmentUvMap> {
        self.expect_channels(2)?;
        let t_mask = encoding.decode_texels(self.channel(1), self.res);
        Ok(GarmentUvMap {
            res: self.res,
            distance: self
                .channel(0)
                .iter()
                .map(|d| d * DISTANCE_SCALE_M)
                .collect(),
            mask: t_mask.iter().map(|&t| t > 0.0).collect(),
            t_mask,
            inner_distance: None,
        })
    }

    /// A skirt's position map: `[(p − origin) / POSITION_SCALE_M (3 channels), encoded T]`, the
    /// origin being the cylinder's disk centre; texels no triangle reaches stay zero.
    pub fn from_position_map(
        m: &PositionMap,
        frame: &CylinderFrame,
        encoding: MaskEncoding,
    ) -> Self {
        let n = m.res * m.res;
        let origin = cylinder_origin(frame);
        let mut data = vec![0f32; 4 * n];
        for (i, p) in m.positions.iter().enumerate() {
            if *p != Vec3::ZERO {
                let q = (*p - origin) / POSITION_SCALE_M;
                data[i] = q.x;
                data[n + i] = q.y;
                data[2 * n + i] = q.z;
            }
        }
        data[3 * n..].copy_from_slice(&encoding.encode(&m.t_mask, m.res));
        MapTensor {
            res: m.res,
            channels: 4,
            data,
        }
    }

    /// The position map a 4-channel tensor stands for.
    pub fn to_position_map(
        &self,
        frame: &CylinderFrame,
        encoding: MaskEncoding,
    ) -> Result<PositionMap> {
        self.expect_channels(4)?;
        let origin = cylinder_origin(frame);
        let (x, y, z) = (self.channel(0), self.channel(1), self.channel(2));
        let positions = (0..self.res * self.res)
            .map(|i| {
                let q = Vec3::new(x[i], y[i], z[i]);
                if q == Vec3::ZERO {
                    Vec3::ZERO
                } else {
                    q * POSITION_SCALE_M + origin
                }
            })
            .collect();
        let t_mask = encoding.decode_texels(self.channel(3), self.res);
        Ok(PositionMap {
            res: self.res,
            positions,
            mask: t_mask.iter().map(|&t| t > 0.0).collect(),
            t_mask,
        })
    }

    /// The same map with its mask channel encoded by `to` instead of `from`.
    pub fn reencoded(&self, from: MaskEncoding, to: MaskEncoding) -> MapTensor {
        if from == to {
            return self.clone();
        }
        let texels = from.decode_texels(self.mask_channel(), self.res);
        let mut out = self.clone();
        let n = self.res * self.res;
        out.data[(self.channels - 1) * n..].copy_from_slice(&to.encode(&texels, self.res));
        out
    }

    fn expect_channels(&self, c: usize) -> Result<()> {
        if self.channels != c || self.data.len() != c * self.res * self.res {
            return Err(Error::InvalidArgument(format!(
                "map tensor has {} channels ({} values at {}²), expected {c}",
                self.channels,
                self.data.len(),
                self.res
            )));
        }
        Ok(())
    }
}

/// The point skirt positions are stored relative to: the cylinder's disk centre.
fn cylinder_origin(frame: &CylinderFrame) -> Vec3 {
    Vec3::new(frame.centre.x, frame.y0, frame.centre.y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::uv::bi_distance_transform;
    use glam::Vec2;

    fn square_mask(res: usize) -> Vec<bool> {
        (0..res * res)
            .map(|i| (2..6).contains(&(i % res)) && (1..7).contains(&(i / res)))
            .collect()
    }

    #[test]
    fn rest_map_round_trips_inside_the_mask() {
        let res = 8;
        let mask = square_mask(res);
        let m = GarmentUvMap {
            res,
            distance: (0..res * res).map(|i| 0.001 * i as f32).collect(),
            t_mask: bi_distance_transform(&mask, res, res),
            mask: mask.clone(),
            inner_distance: None,
        };
        let t = MapTensor::from_rest_map(&m, MaskEncoding::BiDistance);
        assert_eq!((t.channels, t.data.len()), (2, 2 * res * res));
        assert_eq!(t.mask(), mask);
        let back = t.to_rest_map(MaskEncoding::BiDistance).unwrap();
        assert_eq!(back.mask, mask);
        for i in 0..res * res {
            assert!((back.distance[i] - m.distance[i]).abs() < 1e-6);
            assert!((back.t_mask[i] - m.t_mask[i]).abs() < 1e-5);
        }
        assert!(
            t.to_position_map(&frame(), MaskEncoding::BiDistance)
                .is_err()
        );
    }

    fn frame() -> CylinderFrame {
        CylinderFrame {
            centre: Vec2::new(0.01, -0.02),
            y0: 1.1,
            max_length: 1.0,
        }
    }

    #[test]
    fn position_map_round_trips_relative_to_the_disk_centre() {
        let res = 8;
        let mask = square_mask(res);
        let positions: Vec<Vec3> = (0..res * res)
            .map(|i| Vec3::new(0.1, 1.0 - 0.01 * i as f32, 0.05))
            .collect();
        let m = PositionMap {
            res,
            positions: positions.clone(),
            t_mask: bi_distance_transform(&mask, res, res),
            mask: mask.clone(),
        };
        let enc = MaskEncoding::Cosine { tau: 3.0 };
        let t = MapTensor::from_position_map(&m, &frame(), enc);
        assert_eq!(t.channels, 4);
        // The disk centre maps to zero.
        let n = res * res;
        let c = 3 * res + 3;
        assert!((t.data[c] - (0.1 - 0.01) / POSITION_SCALE_M).abs() < 1e-6);
        assert!((t.data[n + c] - (positions[c].y - 1.1) / POSITION_SCALE_M).abs() < 1e-6);
        let back = t.to_position_map(&frame(), enc).unwrap();
        assert_eq!(back.mask, mask);
        for i in (0..n).filter(|&i| mask[i]) {
            assert!(back.positions[i].distance(positions[i]) < 1e-6);
        }
        assert!(MapTensor::new(4, 2, vec![0.0; 31]).is_err());
    }
}
