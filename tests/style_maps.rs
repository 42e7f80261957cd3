//! ParamNet's data path on the real body: a style's lossless map tensor gives the garment back
//! (resampled at its own UVs and regenerated) as the round trip does, a regenerated garment
//! prepares like an artist one, and the style-map set is rebuilt, written and read back
//! identically, refusing another recipe in its place.

use deepcloth::body::{BodyModel, MacroParams};
use deepcloth::dataset::Split;
use deepcloth::dataset::style_maps::{StyleMapRecipe, StyleMapSet};
use deepcloth::garment::RestMapper;
use deepcloth::garment::{GarmentMapping, prepare, prepare_regenerated};
use deepcloth::uv::{MapResolution, MaskEncoding};

#[test]
fn lossless_tensors_give_the_garment_back_and_regenerate_into_a_garment() {
    let model = BodyModel::load_default().unwrap();
    let body = model.shape(&MacroParams::default()).unwrap();
    let mapper = RestMapper::new(&model, &body, MapResolution::R64).unwrap();
    let garments = prepare(
        "style/upper_test_0001,style/lower_train_0002,style/skirt_train_0003,female_casualsuit01/upper",
        &model,
        &body,
        &mapper.surface,
    )
    .unwrap();
    for g in &garments {
        let t = mapper.tensor(g, MaskEncoding::BiDistance).unwrap();
        assert_eq!(
            (t.res, t.channels),
            (
                64,
                if g.mapping == GarmentMapping::Body {
                    2
                } else {
                    4
                }
            )
        );
        let r = mapper
            .reconstruction(g, &t, MaskEncoding::BiDistance)
            .unwrap();
        let name = &g.garment.name;
        assert_eq!(r.mask_iou, 1.0, "{name}");
        // At 64² a texel spans about 23 mm of the body; the round trip's own figures.
        assert!(r.v2v_mean_mm < 3.0 && r.chamfer_mm < 6.0, "{name}: {r:?}");
        // Another encoding of the same mask reads back to the same mask.
        let cos = t.reencoded(MaskEncoding::BiDistance, MaskEncoding::Cosine { tau: 6.0 });
        assert_eq!(cos.mask(), t.mask(), "{name}");
        let mesh = mapper.regenerate(&t, MaskEncoding::BiDistance).unwrap();
        let prep = prepare_regenerated(
            "style/regenerated",
            g.garment.kind,
            mesh.positions.clone(),
            mesh.triangles.clone(),
            &model,
            &body,
            &mapper.surface,
        )
        .unwrap();
        assert_eq!(prep.rest.len(), mesh.positions.len());
        assert_eq!(prep.skin.offsets.len(), prep.rest.len() + 1);
        let w: f32 = prep.skin.weights
            [prep.skin.offsets[0] as usize..prep.skin.offsets[1] as usize]
            .iter()
            .sum();
        assert!((w - 1.0).abs() < 1e-4, "{name}: weights sum to {w}");
    }
}

#[test]
fn style_map_sets_are_rebuilt_written_and_read_back() {
    let model = BodyModel::load_default().unwrap();
    let body = model.shape(&MacroParams::default()).unwrap();
    let recipe = StyleMapRecipe {
        kind: "lower".into(),
        res: 64,
        train: 6,
        val: 2,
        test: 3,
        real: true,
    };
    let dir = std::env::temp_dir().join(format!("dc-style-maps-{}", std::process::id()));
    let path = dir.join("set.dcstyles");
    let set = StyleMapSet::load_or_build(&path, &recipe, &model, &body).unwrap();
    // Real lower garments: four outfits in training, the two held-out ones in test (the
    // overalls are a jumpsuit).
    let real = |split| {
        set.indices(split)
            .iter()
            .filter(|&&i| set.entries[i].real)
            .count()
    };
    assert_eq!((real(Split::Train), real(Split::Test)), (4, 2));
    assert_eq!(set.indices(Split::Val).len(), 2);
    assert_eq!(StyleMapSet::read(&path).unwrap(), set);
    assert_eq!(
        StyleMapSet::load_or_build(&path, &recipe, &model, &body).unwrap(),
        set
    );
    let other = StyleMapRecipe {
        train: 7,
        ..recipe.clone()
    };
    let err = StyleMapSet::load_or_build(&path, &other, &model, &body).unwrap_err();
    assert!(
        err.to_string()
            .contains("remove it or choose another folder"),
        "{err}"
    );
    // A damaged file is a typed error naming it, never a panic.
    let bytes = std::fs::read(&path).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 5]).unwrap();
    let err = StyleMapSet::read(&path).unwrap_err().to_string();
    assert!(err.contains("set.dcstyles"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
