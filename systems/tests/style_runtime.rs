//! Styled garments in the runtime: a garment spawned from ParamNet style parameters is decoded
//! on the first frame, rebuilt on its body, and deformed, resolved and rebuilt like any other
//! garment; a changed style decodes again; a kind without a model is faulted alone. Uses the
//! shipped upper-garment model (`assets/models/paramnet_upper`).

use deepcloth::body::BodyModel;
use deepcloth::garment::GarmentKind;
use deepcloth::uv::MapResolution;
use deepcloth_nets::StyleModel;
use deepcloth_systems::crowd::{CrowdAssets, crowd_app, plan_crowd, spawn_crowd};
use deepcloth_systems::*;
use std::path::Path;

#[test]
fn a_styled_garment_decodes_animates_and_redecodes_when_its_style_changes() {
    let model = BodyModel::load_default().unwrap();
    let plan = plan_crowd(1, 3).unwrap();
    let assets = CrowdAssets::load(&model, &plan, MapResolution::R64).unwrap();
    let config = RuntimeConfig {
        map_resolution: MapResolution::R64,
        ..RuntimeConfig::default()
    };
    let mut app = crowd_app(&model, config, ActiveDeformer::skinned());
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/paramnet_upper");
    let net = StyleModel::load(&dir, &burn::tensor::Device::flex()).unwrap();
    let mut models = StyleModels::default();
    models.insert(net).unwrap();
    app.insert_resource(models);
    let crowd = spawn_crowd(app.world_mut(), &plan, &assets).unwrap();
    let body = crowd.characters[0].0;
    let styled = app
        .world_mut()
        .spawn((
            GarmentOf(body),
            GarmentStyle {
                kind: GarmentKind::Upper,
                params: vec![0.0],
            },
        ))
        .id();
    let unmodelled = app
        .world_mut()
        .spawn((
            GarmentOf(body),
            GarmentStyle {
                kind: GarmentKind::Skirt,
                params: vec![],
            },
        ))
        .id();
    for _ in 0..3 {
        app.update();
    }
    let world = app.world();
    let fault = world.get::<GarmentFault>(unmodelled).unwrap();
    assert!(
        matches!(
            fault.0,
            Some(deepcloth_systems::RuntimeFault::NoModel {
                network: "ParamNet",
                ..
            })
        ),
        "{fault:?}"
    );
    let garment = world.get::<GarmentModel>(styled).expect("decoded");
    let n = garment.0.rest.len();
    let before = garment.0.rest.clone();
    assert!(
        n > 500,
        "a mean top has hundreds of texel vertices, got {n}"
    );
    let mesh = world.get::<GarmentMesh>(styled).unwrap();
    assert_eq!(mesh.positions.len(), n);
    assert!(mesh.positions.iter().all(|p| p.is_finite()));
    assert!(world.get::<GarmentFault>(styled).unwrap().0.is_none());
    // The artist garments of the crowd go on beside it.
    for &g in &crowd.characters[0].1 {
        assert!(!world.get::<GarmentMesh>(g).unwrap().positions.is_empty());
    }

    // Two sigmas along the first component: another garment, decoded again.
    app.world_mut()
        .get_mut::<GarmentStyle>(styled)
        .unwrap()
        .params = vec![2.0];
    app.update();
    app.update();
    let after = app.world().get::<GarmentModel>(styled).unwrap();
    assert_ne!(after.0.rest, before, "the style change was not decoded");
}
