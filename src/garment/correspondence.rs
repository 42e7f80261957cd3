//! Garment-to-body correspondence (the paper's Sec. 4): for each garment vertex g, a body
//! sub-vertex p on the rest-pose body surface with g = p + d·n(p), n the interpolated vertex
//! normal and d signed (negative inside). Found by Newton projection along interpolated normals,
//! starting from the closest point (a BVH query) and walking across triangle edges; when that
//! fails the closest point is used. Points over a triangle outside the main UV chart (hands,
//! feet, head) go to the closest chart triangle, projected along normals on its plane extended
//! a little past the chart border, where the maps' dilation holds the same extension.

use crate::body::{BodyModel, MeshId, ShapedBody};
use crate::geometry::TriangleBvh;
use crate::uv::UvChart;
use glam::{Mat3, Vec2, Vec3};
use std::collections::HashMap;

/// How far past the chart border, in square UV, an off-chart correspondence may be placed:
/// the body maps' dilation at R = 256 (4 texels), the smallest reach of the three resolutions,
/// so every resolution's maps hold the extended surface there.
pub const MAX_OFF_CHART_UV: f32 = 4.0 / 256.0;

/// How a correspondence was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum CorrespondencePath {
    /// Projection along the interpolated normal converged inside a triangle.
    Projected,
    /// The closest point (projection left the surface or did not converge).
    ClosestPoint,
}

/// A garment vertex's body sub-vertex.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Correspondence {
    /// Body-mesh triangle.
    pub triangle: u32,
    /// Barycentric weights on it (outside [0, 1] for off-chart points past the border).
    pub bary: Vec3,
    /// Signed distance along the unit interpolated normal, metres.
    pub distance: f32,
    /// UV in the unit square of the main chart.
    pub uv: Vec2,
    /// How it was found.
    pub path: CorrespondencePath,
    /// True when the closest body point was off the main chart.
    pub off_chart: bool,
    /// True when the vertex lies on an inner sheet of its garment, under another at least
    /// [`crate::garment::LAYER_GAP_M`] further out (set from the map plan,
    /// [`crate::garment::GarmentMapPlan::multi_layer`]): it reads the map's inner layer.
    pub inner_layer: bool,
}

/// Counts of each path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct CorrespondenceStats {
    /// Found by projection.
    pub projected: usize,
    /// Fell back to the closest point.
    pub closest_point: usize,
    /// Moved from off the chart to its closest chart triangle (extended past the border).
    pub off_chart: usize,
}

/// The rest-pose body surface with the structures the projection needs.
#[derive(Debug, Clone)]
pub struct BodySurface {
    /// Body-mesh positions (rest, shaped).
    pub positions: Vec<Vec3>,
    /// Unit vertex normals.
    pub normals: Vec<Vec3>,
    /// Body triangles.
    pub triangles: Vec<[u32; 3]>,
    /// Square UVs of each triangle's corners (meaningful on chart triangles).
    pub corner_uvs: Vec<[Vec2; 3]>,
    /// Whether each triangle is on the main chart.
    pub on_chart: Vec<bool>,
    /// The chart.
    pub chart: UvChart,
    bvh: TriangleBvh,
    chart_bvh: TriangleBvh,
    chart_tris: Vec<u32>,
    /// Neighbour across the edge opposite corner k.
    adjacency: Vec<[u32; 3]>,
}

impl BodySurface {
    /// The rest surface of a shaped body.
    pub fn new(model: &BodyModel, body: &ShapedBody) -> Self {
        let mesh = model.mesh(MeshId::Body);
        let positions = body.mesh_rest(MeshId::Body).to_vec();
        let chart = UvChart::main_chart(mesh);
        let mut on_chart = vec![false; mesh.triangles.len()];
        for &t in &chart.triangles {
            on_chart[t as usize] = true;
        }
        let corner_uvs = mesh
            .triangle_uvs
            .iter()
            .map(|t| t.map(|i| chart.to_square(mesh.uvs[i as usize])))
            .collect();
        let chart_tris: Vec<u32> = chart.triangles.clone();
        let chart_triangles: Vec<[u32; 3]> = chart_tris
            .iter()
            .map(|&t| mesh.triangles[t as usize])
            .collect();
        let mut edges: HashMap<(u32, u32), Vec<(u32, usize)>> = HashMap::new();
        for (t, tri) in mesh.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (tri[(k + 1) % 3], tri[(k + 2) % 3]);
                edges
                    .entry((a.min(b), a.max(b)))
                    .or_default()
                    .push((t as u32, k));
            }
        }
        let mut adjacency = vec![[u32::MAX; 3]; mesh.triangles.len()];
        for list in edges.values() {
            if let [(t0, k0), (t1, k1)] = list[..] {
                adjacency[t0 as usize][k0] = t1;
                adjacency[t1 as usize][k1] = t0;
            }
        }
        BodySurface {
            bvh: TriangleBvh::new(&positions, &mesh.triangles),
            chart_bvh: TriangleBvh::new(&positions, &chart_triangles),
            normals: body.body_rest_normals.clone(),
            positions,
            triangles: mesh.triangles.clone(),
            corner_uvs,
            on_chart,
            chart,
            chart_tris,
            adjacency,
        }
    }

    /// Point and unit normal at a barycentric location.
    pub fn point_normal(&self, triangle: u32, bary: Vec3) -> (Vec3, Vec3) {
        let [a, b, c] = self.triangles[triangle as usize].map(|i| i as usize);
        let p =
            self.positions[a] * bary.x + self.positions[b] * bary.y + self.positions[c] * bary.z;
        let n = self.normals[a] * bary.x + self.normals[b] * bary.y + self.normals[c] * bary.z;
        (p, n.normalize_or_zero())
    }

    /// The closest point of the body to `p`.
    pub fn closest(&self, p: Vec3) -> crate::geometry::ClosestHit {
        self.bvh.closest(p).expect("the body has triangles")
    }

    /// Barycentric coordinates of `q` projected onto the plane of `triangle`, unclamped.
    pub fn plane_barycentric(&self, triangle: u32, q: Vec3) -> Vec3 {
        let [a, b, c] = self.triangles[triangle as usize].map(|i| self.positions[i as usize]);
        let (e0, e1, e2) = (b - a, c - a, q - a);
        let (d00, d01, d11) = (e0.dot(e0), e0.dot(e1), e1.dot(e1));
        let (d20, d21) = (e2.dot(e0), e2.dot(e1));
        let den = d00 * d11 - d01 * d01;
        if den.abs() < 1e-20 {
            return Vec3::X;
        }
        let v = (d11 * d20 - d01 * d21) / den;
        let w = (d00 * d21 - d01 * d20) / den;
        Vec3::new(1.0 - v - w, v, w)
    }

    /// Square UV at a barycentric location.
    pub fn uv(&self, triangle: u32, bary: Vec3) -> Vec2 {
        let [a, b, c] = self.corner_uvs[triangle as usize];
        a * bary.x + b * bary.y + c * bary.z
    }

    /// Newton solve of p(w) + d·n(w) = g over the plane of `tri` (p and n interpolated
    /// linearly, extrapolating past its edges), from barycentrics `bary`. Returns the
    /// barycentrics, the distance along the unit normal, and whether it converged.
    fn solve_on_plane(&self, g: Vec3, tri: u32, bary: Vec3) -> Option<(Vec3, f32, bool)> {
        let [a, b, c] = self.triangles[tri as usize].map(|i| i as usize);
        let (pa, pb, pc) = (self.positions[a], self.positions[b], self.positions[c]);
        let (na, nb, nc) = (self.normals[a], self.normals[b], self.normals[c]);
        let (mut u, mut v) = (bary.y, bary.z);
        let n0 = (na * (1.0 - u - v) + nb * u + nc * v).normalize_or_zero();
        let mut d = (g - (pa * (1.0 - u - v) + pb * u + pc * v)).dot(n0);
        let mut converged = false;
        for _ in 0..12 {
            let p = pa * (1.0 - u - v) + pb * u + pc * v;
            let n = na * (1.0 - u - v) + nb * u + nc * v;
            let f = p + n * d - g;
            if f.length() < 1e-7 {
                converged = true;
                break;
            }
            let j = Mat3::from_cols(pb - pa + (nb - na) * d, pc - pa + (nc - na) * d, n);
            if j.determinant().abs() < 1e-14 {
                break;
            }
            let step = j.inverse() * -f;
            u += step.x;
            v += step.y;
            d += step.z;
            if !(u.is_finite() && v.is_finite() && d.is_finite())
                || u.abs() > 10.0
                || v.abs() > 10.0
            {
                return None;
            }
        }
        let w = Vec3::new(1.0 - u - v, u, v);
        let n = na * w.x + nb * w.y + nc * w.z;
        Some((w, d * n.length(), converged))
    }

    /// Location of an off-chart point `g` on chart triangle `tri` (its closest chart point at
    /// `bary`): the triangle's plane is extended past the chart border, as the maps' dilation
    /// extends it, and `g` is projected along the extended normals, at most
    /// [`MAX_OFF_CHART_UV`] away from the border in UV. Returns the (extrapolated)
    /// barycentrics and the distance along the unit normal; only the normal part of what
    /// remains is representable.
    fn extend_past_chart(&self, g: Vec3, tri: u32, bary: Vec3) -> (Vec3, f32) {
        let mut w = bary;
        if let Some((solved, _, true)) = self.solve_on_plane(g, tri, bary) {
            let reach = self.uv(tri, solved).distance(self.uv(tri, bary));
            let t = if reach > MAX_OFF_CHART_UV {
                MAX_OFF_CHART_UV / reach
            } else {
                1.0
            };
            w = bary + (solved - bary) * t;
        }
        let (p, n) = self.point_normal(tri, w);
        (w, (g - p).dot(n))
    }

    /// Newton projection of `g` along interpolated normals, walking from `start`.
    fn project(&self, g: Vec3, mut tri: u32, mut bary: Vec3) -> Option<(u32, Vec3, f32)> {
        const EPS: f32 = 1e-4;
        for _walk in 0..8 {
            let [a, b, c] = self.triangles[tri as usize].map(|i| i as usize);
            let (pa, pb, pc) = (self.positions[a], self.positions[b], self.positions[c]);
            let (w, d, converged) = self.solve_on_plane(g, tri, bary)?;
            if converged && w.min_element() >= -EPS {
                return Some((tri, w.max(Vec3::ZERO) / w.max(Vec3::ZERO).element_sum(), d));
            }
            // Leave across the edge opposite the most negative weight.
            let k = if w.x <= w.y && w.x <= w.z {
                0
            } else if w.y <= w.z {
                1
            } else {
                2
            };
            let next = self.adjacency[tri as usize][k];
            if next == u32::MAX {
                return None;
            }
            // Carry the clamped point over to the neighbour.
            let wc = w.max(Vec3::ZERO);
            let q = if wc.element_sum() > 0.0 {
                (pa * wc.x + pb * wc.y + pc * wc.z) / wc.element_sum()
            } else {
                pa
            };
            let [a2, b2, c2] = self.triangles[next as usize].map(|i| self.positions[i as usize]);
            bary = crate::geometry::closest_point_on_triangle(q, a2, b2, c2);
            tri = next;
        }
        None
    }
}

/// Correspondences of garment points (rest pose) on the body surface.
pub fn correspond(
    surface: &BodySurface,
    points: &[Vec3],
) -> (Vec<Correspondence>, CorrespondenceStats) {
    let mut stats = CorrespondenceStats::default();
    let mut out = Vec::with_capacity(points.len());
    for &g in points {
        let hit = surface.bvh.closest(g).expect("the body has triangles");
        let (mut tri, mut bary, mut path) =
            (hit.triangle, hit.bary, CorrespondencePath::ClosestPoint);
        let mut distance;
        match surface.project(g, hit.triangle, hit.bary) {
            Some((t, w, d)) => {
                tri = t;
                bary = w;
                distance = d;
                path = CorrespondencePath::Projected;
            }
            None => {
                let (p, n) = surface.point_normal(tri, bary);
                distance = (g - p).length() * (g - p).dot(n).signum();
            }
        }
        let mut off_chart = false;
        if !surface.on_chart[tri as usize] {
            off_chart = true;
            let h = surface
                .chart_bvh
                .closest(g)
                .expect("the chart has triangles");
            tri = surface.chart_tris[h.triangle as usize];
            (bary, distance) = surface.extend_past_chart(g, tri, h.bary);
            path = CorrespondencePath::ClosestPoint;
        }
        match (path, off_chart) {
            (_, true) => stats.off_chart += 1,
            (CorrespondencePath::Projected, _) => stats.projected += 1,
            (CorrespondencePath::ClosestPoint, _) => stats.closest_point += 1,
        }
        out.push(Correspondence {
            triangle: tri,
            bary,
            distance,
            uv: surface.uv(tri, bary),
            path,
            off_chart,
            inner_layer: false,
        });
    }
    (out, stats)
}
