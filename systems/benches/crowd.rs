//! Criterion benchmark of the crowd runtime: one frame (all five stages, a new pose for every
//! character) of a skinned crowd of 16 and 64 characters at R = 128, on two compute threads,
//! reported per garment-frame.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use deepcloth::body::BodyModel;
use deepcloth::uv::MapResolution;
use deepcloth_systems::crowd::{CrowdAssets, crowd_app, plan_crowd, spawn_crowd};
use deepcloth_systems::{ActiveDeformer, RuntimeConfig};

fn crowd_frame(c: &mut Criterion) {
    let model = BodyModel::load_default().unwrap();
    let mut g = c.benchmark_group("crowd_frame_skin");
    for n in [16, 64] {
        let plan = plan_crowd(n, 1).unwrap();
        let assets = CrowdAssets::load(&model, &plan, MapResolution::R128).unwrap();
        let mut app = crowd_app(&model, RuntimeConfig::default(), ActiveDeformer::skinned());
        let crowd = spawn_crowd(app.world_mut(), &plan, &assets).unwrap();
        app.update();
        let garments: usize = crowd.characters.iter().map(|(_, g)| g.len()).sum();
        // Elements are garment-frames: criterion's throughput is garment-frames a second.
        g.throughput(Throughput::Elements(garments as u64));
        g.sample_size(20);
        g.bench_function(format!("{n}_characters"), |b| b.iter(|| app.update()));
    }
    g.finish();
}

criterion_group!(benches, crowd_frame);
criterion_main!(benches);
