//! Styled garments in the runtime: a garment spawned from ParamNet style parameters is decoded
//! on the first frame, rebuilt on its body, and deformed, resolved and rebuilt like any other
//! garment; a changed style decodes again; a kind without a model is faulted alone. Uses the
//! shipped upper-garment model (`assets/models/paramnet_upper`).

use deepcloth::body::BodyModel;
use deepcloth::garment::GarmentKind;
use deepcloth::uv::MapResolution;
use deepcloth_nets::StyleModel;
use deepcloth_systems::bevy_app::App;
use deepcloth_systems::crowd::{CrowdAssets, CrowdEntities, crowd_app, plan_crowd, spawn_crowd};
use deepcloth_systems::*;
use std::path::Path;

/// A crowd of one character at 64² with `deformer` and the shipped top model.
fn one_character_with_the_top_model(deformer: ActiveDeformer) -> (App, CrowdEntities) {
    let model = BodyModel::load_default().unwrap();
    let plan = plan_crowd(1, 3).unwrap();
    let assets = CrowdAssets::load(&model, &plan, MapResolution::R64).unwrap();
    let config = RuntimeConfig {
        map_resolution: MapResolution::R64,
        ..RuntimeConfig::default()
    };
    let mut app = crowd_app(&model, config, deformer);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/paramnet_upper");
    let mut models = StyleModels::default();
    models
        .insert(StyleModel::load(&dir, &burn::tensor::Device::flex()).unwrap())
        .unwrap();
    app.insert_resource(models);
    let crowd = spawn_crowd(app.world_mut(), &plan, &assets).unwrap();
    (app, crowd)
}

#[test]
fn a_styled_garment_decodes_animates_and_redecodes_when_its_style_changes() {
    let (mut app, crowd) = one_character_with_the_top_model(ActiveDeformer::skinned());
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

#[test]
fn a_crowd_in_random_styles_wears_its_own_decoded_garments_and_animates_them_with_animnet() {
    let dir = std::env::temp_dir().join(format!("dc-styled-crowd-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_deepcloth"))
        .current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
        .args(["crowd", "--styles", "random", "--deform", "neural"])
        .args(["--characters", "3", "--frames", "4", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["faults"], 0, "{summary}");
    assert!(summary["style_decode_s"].as_f64().unwrap() > 0.0);
    let mut drawn = Vec::new();
    for c in summary["plan"]["characters"].as_array().unwrap() {
        let styles = c["styles"].as_array().expect("every character is styled");
        assert!(!styles.is_empty() && styles.len() <= 2, "{c}");
        for s in styles {
            let params: Vec<f64> = s["params"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert!(params.iter().all(|x| x.abs() <= 1.0), "within 1 sigma: {s}");
            drawn.push(params);
        }
    }
    assert_eq!(summary["garments"].as_u64().unwrap() as usize, drawn.len());
    // Every shipped style space is drawn from: this seed's three characters wear trousers
    // and a skirt (the skirt model decodes on the cylinder, and AnimNet skins it).
    let kinds: Vec<&str> = summary["plan"]["characters"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|c| c["styles"].as_array().unwrap())
        .map(|s| s["kind"].as_str().unwrap())
        .collect();
    for kind in ["upper", "lower", "skirt"] {
        assert!(kinds.contains(&kind), "no {kind} among {kinds:?}");
    }
    for (i, a) in drawn.iter().enumerate() {
        assert!(drawn[i + 1..].iter().all(|b| b != a), "two garments alike");
    }
    assert!(
        summary["penetration_after"].as_f64().unwrap() < 0.005,
        "{summary}"
    );
    assert!(std::fs::metadata(dir.join("scene.glb")).unwrap().len() > 10_000);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_simulated_garment_whose_style_changes_starts_a_new_simulation_on_the_new_mesh() {
    let sim = ActiveDeformer(Box::new(SimulatedDeformer::new()));
    let (mut app, crowd) = one_character_with_the_top_model(sim);
    let style = |params| GarmentStyle {
        kind: GarmentKind::Upper,
        params,
    };
    let styled = app
        .world_mut()
        .spawn((GarmentOf(crowd.characters[0].0), style(vec![0.0])))
        .id();
    for _ in 0..3 {
        app.update();
    }
    let before = app
        .world()
        .get::<GarmentModel>(styled)
        .unwrap()
        .0
        .rest
        .len();
    *app.world_mut().get_mut::<GarmentStyle>(styled).unwrap() = style(vec![2.0, -1.0]);
    for _ in 0..3 {
        app.update();
    }
    let world = app.world();
    let after = world.get::<GarmentModel>(styled).unwrap().0.rest.len();
    assert_ne!(before, after, "the new style has another mesh");
    assert!(world.get::<GarmentFault>(styled).unwrap().0.is_none());
    let mesh = world.get::<GarmentMesh>(styled).unwrap();
    assert_eq!(mesh.positions.len(), after, "simulated on the new mesh");
    assert!(mesh.positions.iter().all(|p| p.is_finite()));
}
