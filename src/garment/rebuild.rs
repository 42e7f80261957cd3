//! Mesh rebuild, resample mode: read a map at each garment vertex's UV (bilinear; the maps are
//! dilated past the mask, so border vertices read valid texels) and place the vertex from its
//! stored body sub-vertex, keeping the artist's topology. A vertex of an inner sheet
//! ([`Correspondence::inner_layer`]) reads the map's inner layer when it has one.

use crate::garment::BodySurface;
use crate::garment::{Correspondence, GarmentUvMap, PosedShiftMap};
use crate::rig::RootFrame;
use crate::uv::sample_bilinear;
use glam::Vec3;

/// The layer a vertex reads: the inner one for an inner sheet's vertex, where the map has one.
fn layer_of<'a, T>(c: &Correspondence, outer: &'a [T], inner: &'a Option<Vec<T>>) -> &'a [T] {
    match inner {
        Some(inner) if c.inner_layer => inner,
        _ => outer,
    }
}

/// Rest-pose garment vertices from a rest map: p + d(uv) n(p).
pub fn resample_rest(
    map: &GarmentUvMap,
    corrs: &[Correspondence],
    surface: &BodySurface,
) -> Vec<Vec3> {
    corrs
        .iter()
        .map(|c| {
            let (p, n) = surface.point_normal(c.triangle, c.bary);
            let layer = layer_of(c, &map.distance, &map.inner_distance);
            p + n * sample_bilinear(layer, map.res, c.uv)
        })
        .collect()
}

/// Posed garment vertices from a shift map: the posed body point plus the shift, rotated from
/// the root frame into the world.
pub fn resample_posed(
    map: &PosedShiftMap,
    corrs: &[Correspondence],
    posed_body: &[Vec3],
    body_triangles: &[[u32; 3]],
    root: &RootFrame,
) -> Vec<Vec3> {
    corrs
        .iter()
        .map(|c| {
            let [a, b, d] = body_triangles[c.triangle as usize].map(|i| posed_body[i as usize]);
            let p = a * c.bary.x + b * c.bary.y + d * c.bary.z;
            let layer = layer_of(c, &map.shift, &map.inner_shift);
            p + root.heading * sample_bilinear(layer, map.res, c.uv)
        })
        .collect()
}

/// Root-frame shifts of posed garment vertices from their posed body sub-vertices.
pub fn posed_shifts(
    posed_garment: &[Vec3],
    corrs: &[Correspondence],
    posed_body: &[Vec3],
    body_triangles: &[[u32; 3]],
    root: &RootFrame,
) -> Vec<Vec3> {
    posed_garment
        .iter()
        .zip(corrs)
        .map(|(g, c)| {
            let [a, b, d] = body_triangles[c.triangle as usize].map(|i| posed_body[i as usize]);
            let p = a * c.bary.x + b * c.bary.y + d * c.bary.z;
            root.dir_to_root(*g - p)
        })
        .collect()
}
