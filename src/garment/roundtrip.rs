//! The representation round trip: a garment to maps, maps to files, files back, and the
//! garment rebuilt from them in both modes, with the errors that measures.

use crate::Result;
use crate::body::{BodyModel, MeshId, PosedBody, ShapedBody};
use crate::garment::{BodySurface, Correspondence};
use crate::garment::{CylinderFrame, CylinderMapPlan};
use crate::garment::{GarmentMapPlan, map_io, rebuild};
use crate::garment::{GarmentMapping, PreparedGarment};
use crate::garment::{RegeneratedMesh, regenerate};
use crate::geometry::TriangleBvh;
use crate::uv::{BodyUvRaster, MapResolution, sample_bilinear};
use glam::Vec3;
use std::path::Path;

/// One garment's round-trip figures (the `roundtrip --json` line).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RoundTripReport {
    /// Garment name.
    pub garment: String,
    /// Map resolution.
    pub res: usize,
    /// Whether the posed map was measured.
    pub posed: bool,
    /// Resample mode, mean vertex error over single-layer vertices, mm.
    pub mean_mm: f32,
    /// Resample mode, 95th percentile, mm.
    pub p95_mm: f32,
    /// Resample mode, maximum, mm.
    pub max_mm: f32,
    /// Regenerate mode, point-to-surface chamfer (mean of both directions), mm.
    pub chamfer_mm: f32,
    /// Resample mode over every vertex, multi-layer ones included (read from the map's inner
    /// layer), mean, mm.
    pub all_mean_mm: f32,
    /// The same, 95th percentile, mm.
    pub all_p95_mm: f32,
    /// Vertices of the outer layer (the one the networks read).
    pub single_layer_vertices: usize,
    /// Vertices under an outer layer (read from the inner layer).
    pub multi_layer_vertices: usize,
    /// Of those, the vertices the inner layer misses too (by at least the layer gap): beyond
    /// the two layers kept (a third sheet, or a wall along the normal).
    pub beyond_layers_vertices: usize,
    /// Correspondences by projection.
    pub projected_vertices: usize,
    /// Correspondences by closest point.
    pub closest_point_vertices: usize,
    /// Vertices over hands, feet or head, moved to the chart.
    pub off_chart_vertices: usize,
    /// Vertices the push-out moved.
    pub pushed_out_vertices: usize,
    /// Garment triangles across a UV seam (unfolded onto each side).
    pub seam_triangles: usize,
}

/// Meshes of a round trip, for `--save`.
#[derive(Debug, Clone)]
pub struct RoundTripMeshes {
    /// The source garment (rest or posed), world frame.
    pub source: Vec<Vec3>,
    /// Resampled vertices (artist topology), world frame.
    pub resampled: Vec<Vec3>,
    /// The regenerated mesh, world frame.
    pub regenerated: RegeneratedMesh,
}

fn mean_point_to_surface(points: &[Vec3], bvh: &TriangleBvh) -> f64 {
    if points.is_empty() {
        return 0.0;
    }
    points
        .iter()
        .map(|p| bvh.closest(*p).map(|h| h.distance as f64).unwrap_or(0.0))
        .sum::<f64>()
        / points.len() as f64
}

/// Point-to-surface chamfer between a source mesh and a regenerated one (the mean of both
/// directions' mean distances), millimetres; infinite when either mesh has no triangles.
pub fn chamfer_mm(source: &[Vec3], triangles: &[[u32; 3]], regenerated: &RegeneratedMesh) -> f32 {
    if triangles.is_empty() || regenerated.triangles.is_empty() {
        return f32::INFINITY;
    }
    let src_bvh = TriangleBvh::new(source, triangles);
    let regen_bvh = TriangleBvh::new(&regenerated.positions, &regenerated.triangles);
    (0.5 * (mean_point_to_surface(source, &regen_bvh)
        + mean_point_to_surface(&regenerated.positions, &src_bvh))
        * 1e3) as f32
}

/// Runs the round trip of `prep` on `body` at `res`, in the rest pose or in `posed` (the body
/// posed, with the garment skinned through its binding), writing the maps into `dir`.
pub fn round_trip(
    prep: &PreparedGarment,
    model: &BodyModel,
    body: &ShapedBody,
    surface: &BodySurface,
    res: MapResolution,
    posed: Option<&PosedBody>,
    dir: &Path,
) -> Result<(RoundTripReport, RoundTripMeshes)> {
    if let GarmentMapping::Cylinder(frame) = prep.mapping {
        return round_trip_cylinder(prep, body, &frame, res, posed, dir);
    }
    let g = &prep.garment;
    let corrs = &prep.correspondences;
    let plan = GarmentMapPlan::new(surface, &prep.rest, &g.triangles, corrs, res);
    let rest_map = plan.rest_map(corrs);
    let multi = plan.multi_layer(corrs, &rest_map);
    let beyond = plan.beyond_layers(corrs, &multi, &rest_map);
    let layered: Vec<Correspondence> = corrs
        .iter()
        .zip(&multi)
        .map(|(c, &inner_layer)| Correspondence { inner_layer, ..*c })
        .collect();
    let stem = g.name.replace('/', "_");
    let corr_path = dir.join(format!("{stem}.dccorr"));
    map_io::write_correspondences(&corr_path, &layered)?;
    let rest_path = dir.join(format!("{stem}_{}.dcmap", res.texels()));
    map_io::write_rest_map(&rest_path, &rest_map)?;
    // Everything below reads only the files and the body.
    let corrs = map_io::read_correspondences(&corr_path, surface.triangles.len())?;
    let rest_back = map_io::read_rest_map(&rest_path)?;
    let body_tris = &model.mesh(MeshId::Body).triangles;
    let raster = BodyUvRaster::new(model, res);
    let r = res.texels();
    let (source, resampled, regenerated) = match posed {
        None => {
            let rest_body = body.pose(
                &crate::rig::Pose::rest(body.skeleton.len()),
                Default::default(),
            )?;
            let maps = raster.render_new(model, &rest_body);
            let pts: Vec<Option<Vec3>> = (0..r * r)
                .map(|i| {
                    (rest_back.t_mask[i] > 0.0 && maps.coverage[i] != 0)
                        .then(|| maps.positions[i] + maps.normals[i] * rest_back.distance[i])
                })
                .collect();
            (
                prep.rest.clone(),
                rebuild::resample_rest(&rest_back, &corrs, surface),
                regenerate(&pts, r, &|i| maps.normals[i]),
            )
        }
        Some(pb) => {
            let sk = &pb.skeleton;
            let root = pb.root;
            let garment = prep.skinned(body, sk);
            let posed_body = pb.mesh_positions(model, MeshId::Body);
            let shifts = rebuild::posed_shifts(&garment, &corrs, posed_body, body_tris, &root);
            let posed_path = dir.join(format!("{stem}_{}_posed.dcmap", res.texels()));
            map_io::write_posed_map(&posed_path, &plan.posed_map(&shifts))?;
            let back = map_io::read_posed_map(&posed_path)?;
            let maps = raster.render_new(model, pb);
            let pts: Vec<Option<Vec3>> = (0..r * r)
                .map(|i| {
                    (rest_back.t_mask[i] > 0.0 && maps.coverage[i] != 0)
                        .then(|| maps.positions[i] + back.shift[i])
                })
                .collect();
            let mut regen = regenerate(&pts, r, &|i| maps.normals[i]);
            regen
                .positions
                .iter_mut()
                .for_each(|p| *p = root.point_to_world(*p));
            regen
                .normals
                .iter_mut()
                .for_each(|n| *n = root.heading * *n);
            let resampled = rebuild::resample_posed(&back, &corrs, posed_body, body_tris, &root);
            (garment, resampled, regen)
        }
    };
    let mut report = measure(
        prep,
        &source,
        &resampled,
        &regenerated,
        &multi,
        r,
        posed.is_some(),
    );
    report.seam_triangles = plan.seam_triangles;
    report.beyond_layers_vertices = beyond;
    Ok((
        report,
        RoundTripMeshes {
            source,
            resampled,
            regenerated,
        },
    ))
}

/// The figures of a round trip from its meshes.
fn measure(
    prep: &PreparedGarment,
    source: &[Vec3],
    resampled: &[Vec3],
    regenerated: &RegeneratedMesh,
    multi: &[bool],
    r: usize,
    posed: bool,
) -> RoundTripReport {
    let g = &prep.garment;
    let sorted_errors = |single_only: bool| {
        let mut e: Vec<f32> = source
            .iter()
            .zip(resampled)
            .zip(multi)
            .filter(|(_, m)| !(single_only && **m))
            .map(|((a, b), _)| a.distance(*b))
            .collect();
        e.sort_by(f32::total_cmp);
        e
    };
    let pick = |errs: &[f32], q: f32| {
        errs.get(((errs.len() as f32 * q) as usize).min(errs.len().saturating_sub(1)))
            .copied()
            .unwrap_or(0.0)
            * 1e3
    };
    let mean = |errs: &[f32]| {
        if errs.is_empty() {
            0.0
        } else {
            errs.iter().sum::<f32>() / errs.len() as f32 * 1e3
        }
    };
    let (errs, all) = (sorted_errors(true), sorted_errors(false));
    let chamfer = chamfer_mm(source, &g.triangles, regenerated);
    RoundTripReport {
        garment: g.name.clone(),
        res: r,
        posed,
        mean_mm: mean(&errs),
        p95_mm: pick(&errs, 0.95),
        max_mm: errs.last().copied().unwrap_or(0.0) * 1e3,
        chamfer_mm: chamfer,
        all_mean_mm: mean(&all),
        all_p95_mm: pick(&all, 0.95),
        single_layer_vertices: errs.len(),
        multi_layer_vertices: multi.iter().filter(|&&m| m).count(),
        beyond_layers_vertices: 0,
        projected_vertices: prep.stats.projected,
        closest_point_vertices: prep.stats.closest_point,
        off_chart_vertices: prep.stats.off_chart,
        pushed_out_vertices: prep.pushed_out,
        seam_triangles: 0,
    }
}

/// The round trip of a skirt in its cylindrical UV: texels hold positions (root frame).
fn round_trip_cylinder(
    prep: &PreparedGarment,
    body: &ShapedBody,
    frame: &CylinderFrame,
    res: MapResolution,
    posed: Option<&PosedBody>,
    dir: &Path,
) -> Result<(RoundTripReport, RoundTripMeshes)> {
    let g = &prep.garment;
    let plan = CylinderMapPlan::new(frame, &prep.rest, &g.triangles, res);
    let (source, root) = match posed {
        None => (prep.rest.clone(), None),
        Some(pb) => (prep.skinned(body, &pb.skeleton), Some(pb.root)),
    };
    let to_root = |p: Vec3| root.map(|rf| rf.point_to_root(p)).unwrap_or(p);
    let to_world = |p: Vec3| root.map(|rf| rf.point_to_world(p)).unwrap_or(p);
    let local: Vec<Vec3> = source.iter().map(|p| to_root(*p)).collect();
    let stem = g.name.replace('/', "_");
    let path = dir.join(format!(
        "{stem}_{}{}.dcmap",
        res.texels(),
        if posed.is_some() { "_posed" } else { "" }
    ));
    map_io::write_position_map(&path, &plan.map(&local))?;
    let back = map_io::read_position_map(&path)?;
    let r = res.texels();
    let resampled: Vec<Vec3> = plan
        .uvs
        .iter()
        .map(|uv| to_world(sample_bilinear(&back.positions, r, *uv)))
        .collect();
    let pts: Vec<Option<Vec3>> = (0..r * r)
        .map(|i| (back.t_mask[i] > 0.0).then(|| back.positions[i]))
        .collect();
    let centre = Vec3::new(frame.centre.x, 0.0, frame.centre.y);
    let mut regenerated = regenerate(&pts, r, &|i| {
        let p = back.positions[i] - centre;
        Vec3::new(p.x, 0.0, p.z)
    });
    regenerated
        .positions
        .iter_mut()
        .for_each(|p| *p = to_world(*p));
    if let Some(rf) = root {
        regenerated
            .normals
            .iter_mut()
            .for_each(|n| *n = rf.heading * *n);
    }
    let single = vec![false; source.len()];
    let report = measure(
        prep,
        &source,
        &resampled,
        &regenerated,
        &single,
        r,
        posed.is_some(),
    );
    Ok((
        report,
        RoundTripMeshes {
            source,
            resampled,
            regenerated,
        },
    ))
}
