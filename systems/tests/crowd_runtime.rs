//! The crowd runtime end to end: the stages' order and no ambiguities, a crowd stepped a few
//! frames with assertions on its meshes (body and layer penetration, hidden skin), the
//! simulated deformer, characters added and removed while running, and the crowd's golden hash.

use bevy_app::{App, Update};
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{LogLevel, ScheduleBuildSettings};
use deepcloth::body::{BodyModel, MeshId};
use deepcloth::sim::MeshCollider;
use deepcloth::uv::MapResolution;
use deepcloth_systems::crowd::{CrowdAssets, CrowdPlan, crowd_app, plan_crowd, spawn_crowd};
use deepcloth_systems::crowd_run::run_crowd;
use deepcloth_systems::*;
use std::sync::OnceLock;

/// The crowd's plan and assets, built once for the file (preparing garments takes seconds).
fn crowd(n: usize) -> &'static (BodyModel, CrowdPlan, CrowdAssets) {
    static CROWD: OnceLock<(BodyModel, CrowdPlan, CrowdAssets)> = OnceLock::new();
    let c = CROWD.get_or_init(|| {
        let model = BodyModel::load_default().unwrap();
        let plan = plan_crowd(3, 7).unwrap();
        let assets = CrowdAssets::load(&model, &plan, MapResolution::R64).unwrap();
        (model, plan, assets)
    });
    assert!(n <= c.1.characters.len());
    c
}

fn config() -> RuntimeConfig {
    RuntimeConfig {
        map_resolution: MapResolution::R64,
        ..RuntimeConfig::default()
    }
}

#[derive(Resource, Default)]
struct Order(Vec<&'static str>);

#[test]
fn stages_run_in_the_cards_order_with_no_ambiguities() {
    let (model, _, _) = crowd(1);
    let mut app = crowd_app(model, config(), ActiveDeformer::skinned());
    app.init_resource::<Order>();
    use DeepClothSystems as S;
    let names = [
        (S::PoseUpdate, "pose"),
        (S::NormalMapRender, "maps"),
        (S::AnimNetDecode, "decode"),
        (S::CollisionResolve, "collision"),
        (S::MeshRebuild, "rebuild"),
    ];
    // Probes added in reverse, so that only the sets' chain can order them.
    for (set, name) in names.into_iter().rev() {
        app.add_systems(
            Update,
            (move |mut o: ResMut<Order>| o.0.push(name)).in_set(set),
        );
    }
    app.world_mut().schedule_scope(Update, |world, schedule| {
        schedule.set_build_settings(ScheduleBuildSettings {
            ambiguity_detection: LogLevel::Error,
            ..Default::default()
        });
        // The probes write one resource from five sets; only the chain orders them, so an
        // ambiguity anywhere in the plugin's systems would fail this build.
        schedule
            .initialize(world)
            .expect("no system-order ambiguities");
    });
    app.update();
    assert_eq!(
        app.world().resource::<Order>().0,
        vec!["pose", "maps", "decode", "collision", "rebuild"]
    );
}

#[test]
fn a_crowd_steps_resolves_its_layers_and_hides_skin_under_clothes() {
    let (model, plan, assets) = crowd(3);
    let mut app = crowd_app(model, config(), ActiveDeformer::skinned());
    let entities = spawn_crowd(app.world_mut(), plan, assets).unwrap();
    let stats = run_crowd(&mut app, &entities, 0, 4, None, &[], |_| {});
    assert_eq!(stats.frames, 4);
    assert!(
        stats.stage_ms.iter().all(|&t| t > 0.0),
        "{:?}",
        stats.stage_ms
    );
    assert!(
        stats.penetration_after < 0.01 && stats.penetration_after <= stats.penetration_before,
        "{stats:?}"
    );
    assert!(stats.layer_penetration_after <= stats.layer_penetration_before);
    let w = app.world();
    let tris = &model.mesh(MeshId::Body).triangles;
    for (body, garments) in &entities.characters {
        let posed = w.get::<PosedBodyState>(*body).unwrap().0.as_ref().unwrap();
        let collider = MeshCollider::new(posed.mesh_positions(model, MeshId::Body), tris);
        let skin = w.get::<BodyMesh>(*body).unwrap();
        assert!(skin.hidden_vertices > 0, "real outfits hide skin");
        assert!(skin.visible_triangles.len() < tris.len());
        let mut layers = Vec::new();
        for &g in garments {
            let mesh = w.get::<GarmentMesh>(g).unwrap();
            let prep = &w.get::<GarmentModel>(g).unwrap().0;
            assert_eq!(mesh.positions.len(), prep.rest.len());
            assert_eq!(mesh.normals.len(), prep.rest.len());
            assert!(mesh.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-3));
            // The report matches the mesh.
            let inside = mesh
                .positions
                .iter()
                .filter(|p| collider.signed_distance(**p).0 < 0.0)
                .count();
            assert!(
                inside as f32 / mesh.positions.len() as f32 <= 0.01,
                "{}",
                prep.garment.name
            );
            if let Some(l) = w.get::<GarmentLayer>(g) {
                layers.push((l.rank, mesh.layers));
            }
        }
        // The innermost garment is never moved by the layer resolve.
        layers.sort_by_key(|l| l.0);
        if let Some((_, first)) = layers.first() {
            assert_eq!(first.moved, 0);
        }
    }
}

#[test]
fn the_simulated_deformer_drives_garments_and_forgets_removed_ones() {
    let (model, plan, assets) = crowd(1);
    let mut plan = plan.clone();
    plan.characters.truncate(1);
    let mut app = crowd_app(model, config(), ActiveDeformer::simulated());
    let entities = spawn_crowd(app.world_mut(), &plan, assets).unwrap();
    for _ in 0..2 {
        app.update();
    }
    let (body, garments) = &entities.characters[0];
    let posed = app.world().get::<PosedBodyState>(*body).unwrap();
    let skeleton = &posed.0.as_ref().unwrap().skeleton;
    let shape = &app.world().get::<BodyShape>(*body).unwrap().0;
    for &g in garments {
        let w = app.world();
        assert!(w.get::<GarmentFault>(g).unwrap().0.is_none());
        let mesh = w.get::<GarmentMesh>(g).unwrap();
        let prep = &w.get::<GarmentModel>(g).unwrap().0;
        assert!(mesh.positions.iter().all(|p| p.is_finite()));
        assert!(mesh.collisions.inside_after < 0.01, "{:?}", mesh.collisions);
        // Simulated, not skinned: the cloth hangs and lags, so it differs from the skinning.
        let skinned = prep.skinned(shape, skeleton);
        let mean = skinned
            .iter()
            .zip(&mesh.positions)
            .map(|(a, b)| a.distance(*b))
            .sum::<f32>()
            / skinned.len() as f32;
        assert!(
            mean > 1e-4 && mean < 0.1,
            "{}: {mean} m from the skinning",
            prep.garment.name
        );
    }
    app.world_mut().despawn(garments[0]);
    app.update();
    // The deformer dropped the removed garment's state.
    let kept = garments.len() - 1;
    assert_eq!(app.world().resource::<ActiveDeformer>().0.states(), kept);
}

#[test]
fn characters_join_and_leave_a_running_crowd() {
    let (model, plan, assets) = crowd(3);
    let mut app: App = crowd_app(model, config(), ActiveDeformer::skinned());
    let mut first = plan.clone();
    first.characters.truncate(2);
    let entities = spawn_crowd(app.world_mut(), &first, assets).unwrap();
    app.update();
    // A third character arrives; the first leaves with its garments.
    let mut late = plan.clone();
    late.characters = vec![plan.characters[2].clone()];
    let more = spawn_crowd(app.world_mut(), &late, assets).unwrap();
    let (gone, gone_garments) = &entities.characters[0];
    app.world_mut().despawn(*gone);
    for &g in gone_garments {
        app.world_mut().despawn(g);
    }
    for _ in 0..2 {
        app.update();
    }
    let w = app.world();
    let (new_body, new_garments) = &more.characters[0];
    assert!(w.get::<PosedBodyState>(*new_body).unwrap().0.is_some());
    for &g in new_garments {
        assert!(!w.get::<GarmentMesh>(g).unwrap().positions.is_empty());
    }
    let (kept, kept_garments) = &entities.characters[1];
    assert!(w.get::<CurrentPose>(*kept).unwrap().fault.is_none());
    for &g in kept_garments {
        assert!(!w.get::<GarmentMesh>(g).unwrap().positions.is_empty());
    }
}

#[test]
fn regenerate_mode_rebuilds_each_garment_from_its_posed_map() {
    let (model, plan, assets) = crowd(1);
    let mut plan = plan.clone();
    plan.characters.truncate(1);
    let config = RuntimeConfig {
        mesh_rebuild: MeshRebuildMode::Regenerated,
        ..config()
    };
    let mut app = crowd_app(model, config, ActiveDeformer::skinned());
    let entities = spawn_crowd(app.world_mut(), &plan, assets).unwrap();
    for _ in 0..2 {
        app.update();
    }
    let w = app.world();
    for &g in &entities.characters[0].1 {
        let mesh = w.get::<GarmentMesh>(g).unwrap();
        let prep = &w.get::<GarmentModel>(g).unwrap().0;
        let Some(regen) = &mesh.regenerated else {
            assert!(
                w.get::<GarmentLayer>(g).is_none(),
                "a layered garment is regenerated"
            );
            continue;
        };
        assert!(regen.triangles.len() > 100, "{}", prep.garment.name);
        // The regenerated surface lies on the artist one (R = 64 texels are ~1.5 cm).
        let artist =
            deepcloth::geometry::TriangleBvh::new(&mesh.positions, &prep.garment.triangles);
        let mean = regen
            .positions
            .iter()
            .map(|p| artist.closest(*p).unwrap().distance)
            .sum::<f32>()
            / regen.positions.len() as f32;
        assert!(
            mean < 0.01,
            "{}: {mean} m from the artist mesh",
            prep.garment.name
        );
    }
}

/// Update on purpose only when the crowd's output is meant to change: run
/// `cargo test --release --test crowd_runtime golden -- --nocapture` and paste the printed
/// checksum here, saying in the commit why the output changed.
const GOLDEN_CROWD_CHECKSUM: &str = "9ba090c77845aabd";

#[test]
fn golden_hash_of_the_crowds_vertex_buffers() {
    let (model, plan, assets) = crowd(3);
    let mut app = crowd_app(model, config(), ActiveDeformer::skinned());
    let entities = spawn_crowd(app.world_mut(), plan, assets).unwrap();
    let stats = run_crowd(&mut app, &entities, 0, 3, None, &[], |_| {});
    println!("crowd checksum: {}", stats.output_checksum);
    assert_eq!(
        stats.output_checksum, GOLDEN_CROWD_CHECKSUM,
        "the crowd's final vertex buffers changed; if on purpose, update GOLDEN_CROWD_CHECKSUM \
         (see its comment)"
    );
}

#[test]
fn a_bodys_garments_simulated_together_match_each_simulated_alone() {
    // The simulated deformer poses a body and builds its collider once a step for all of the
    // body's garments; it must give what stepping each garment on its own body gives.
    let (model, _, assets) = crowd(1);
    let ((shape, _), outfit) = assets
        .garments
        .iter()
        .find(|(_, g)| g.len() >= 2)
        .expect("an outfit of two garments");
    let body = &assets.bodies[*shape];
    let clip = assets.clips.values().next().unwrap();
    let mut world = World::new();
    let garments: Vec<Entity> = outfit.iter().map(|_| world.spawn_empty().id()).collect();
    let shared_body = world.spawn_empty().id();
    let own_bodies: Vec<Entity> = outfit.iter().map(|_| world.spawn_empty().id()).collect();
    let mut together = SimulatedDeformer::new();
    together.share_bodies = Some(true);
    let mut alone = SimulatedDeformer::new();
    alone.share_bodies = Some(false);
    let no_maps = deepcloth::uv::BodyMaps::default();
    for frame in [10usize, 14, 18] {
        let posed = body
            .pose(&clip.poses[frame], deepcloth::body::SkinningMethod::Linear)
            .unwrap();
        let inputs = |bodies: &[Entity]| -> Vec<DeformInput<'_>> {
            outfit
                .iter()
                .zip(&garments)
                .zip(bodies)
                .map(|((g, &entity), &body_entity)| DeformInput {
                    entity,
                    body_entity,
                    garment: &g.prepared,
                    body,
                    posed: &posed,
                    model,
                    maps: &no_maps,
                    plan: None,
                    dt: 1.0 / 30.0,
                })
                .collect()
        };
        let a = together.deform(&inputs(&vec![shared_body; outfit.len()]));
        let b = alone.deform(&inputs(&own_bodies));
        for (x, y) in a.iter().zip(&b) {
            let (x, y) = (x.as_ref().unwrap(), y.as_ref().unwrap());
            assert_eq!(
                x, y,
                "frame {frame}: grouped and separate simulations differ"
            );
        }
    }
}

#[test]
fn the_map_resolution_has_one_source_and_a_disagreement_is_refused() {
    let (model, plan, assets) = crowd(1);
    let mut plan = plan.clone();
    plan.characters.truncate(1);
    // Assets planned at 64² do not spawn into a runtime rendering 128² maps.
    let mut app = crowd_app(model, RuntimeConfig::default(), ActiveDeformer::skinned());
    let refused = spawn_crowd(app.world_mut(), &plan, assets).unwrap_err();
    assert!(refused.to_string().contains("planned at 64²"), "{refused}");
    // Changing the resolution after the plugin is built reaches the raster; garments planned at
    // the old one are faulted, naming both, instead of being silently skipped.
    let mut app = crowd_app(model, config(), ActiveDeformer::skinned());
    let entities = spawn_crowd(app.world_mut(), &plan, assets).unwrap();
    app.update();
    app.world_mut()
        .resource_mut::<RuntimeConfig>()
        .map_resolution = MapResolution::R128;
    app.update();
    let w = app.world();
    assert_eq!(
        w.resource::<BodyModelResource>().raster.res,
        MapResolution::R128
    );
    let body = entities.characters[0].0;
    assert_eq!(w.get::<BodyMapsState>(body).unwrap().0.res, 128);
    let mut layered = 0;
    for &g in &entities.characters[0].1 {
        if w.get::<GarmentLayer>(g).is_some() {
            layered += 1;
            let fault = &w.get::<GarmentFault>(g).unwrap().0;
            assert!(
                matches!(
                    fault,
                    Some(RuntimeFault::Resolution {
                        plan: 64,
                        runtime: 128
                    })
                ),
                "{fault:?}"
            );
        }
    }
    assert!(layered > 0);
}
