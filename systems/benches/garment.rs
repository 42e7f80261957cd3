//! Criterion benchmarks of the garment representation: map rasterization (plan and gather),
//! the bi-distance transform, and both rebuild modes, at 64, 128 and 256.

use criterion::{Criterion, criterion_group, criterion_main};
use deepcloth::body::{BodyModel, MacroParams};
use deepcloth::garment::prepare;
use deepcloth::garment::regenerate;
use deepcloth::garment::{BodySurface, GarmentMapPlan};
use deepcloth::rig::Pose;
use deepcloth::uv::{BodyUvRaster, MapResolution, bi_distance_transform};
use std::hint::black_box;

fn garment_maps(c: &mut Criterion) {
    let m = BodyModel::load_default().unwrap();
    let body = m.shape(&MacroParams::default()).unwrap();
    let surface = BodySurface::new(&m, &body);
    // A real T-shirt of 810 vertices.
    let prep = prepare("male_casualsuit04/upper", &m, &body, &surface)
        .unwrap()
        .remove(0);
    let rest_body = body
        .pose(&Pose::rest(body.skeleton.len()), Default::default())
        .unwrap();
    let mut g = c.benchmark_group("garment_maps");
    for res in [MapResolution::R64, MapResolution::R128, MapResolution::R256] {
        let r = res.texels();
        let corrs = &prep.correspondences;
        g.bench_function(format!("plan_{r}"), |b| {
            b.iter(|| {
                GarmentMapPlan::new(
                    &surface,
                    black_box(&prep.rest),
                    &prep.garment.triangles,
                    corrs,
                    res,
                )
            })
        });
        let plan = GarmentMapPlan::new(&surface, &prep.rest, &prep.garment.triangles, corrs, res);
        let map = plan.rest_map(corrs);
        g.bench_function(format!("bi_distance_transform_{r}"), |b| {
            b.iter(|| bi_distance_transform(black_box(&map.mask), r, r))
        });
        g.bench_function(format!("rest_map_{r}"), |b| {
            b.iter(|| plan.rest_map(black_box(corrs)))
        });
        g.bench_function(format!("resample_{r}"), |b| {
            b.iter(|| deepcloth::garment::resample_rest(black_box(&map), corrs, &surface))
        });
        let maps = BodyUvRaster::new(&m, res).render_new(&m, &rest_body);
        let pts: Vec<Option<glam::Vec3>> = (0..r * r)
            .map(|i| {
                (map.t_mask[i] > 0.0 && maps.coverage[i] != 0)
                    .then(|| maps.positions[i] + maps.normals[i] * map.distance[i])
            })
            .collect();
        g.bench_function(format!("regenerate_{r}"), |b| {
            b.iter(|| regenerate(black_box(&pts), r, &|i| maps.normals[i]))
        });
    }
    g.finish();
}

criterion_group!(benches, garment_maps);
criterion_main!(benches);
