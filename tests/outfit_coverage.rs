//! Outfits split by what each piece covers, tried on procedural garments written out as MakeHuman
//! outfits (`.obj` + `.mhclo`, bound to `helper-tights` as real skirts are, or to
//! `helper-skirt`): skirts come back as skirts with the cylindrical mapping, a long top stays one
//! top, trousers stay trousers.

use deepcloth::body::{BodyModel, MacroParams, MeshId, ShapedBody};
use deepcloth::garment::procedural::{ProceduralSpec, build};
use deepcloth::garment::{
    BodySurface, GarmentKind, GarmentMapping, PreparedGarment, bind_to_mesh, prepare_outfit,
    round_trip, write_outfit,
};
use deepcloth::geometry::TriangleBvh;
use deepcloth::uv::MapResolution;
use glam::Vec2;

fn setup() -> (BodyModel, ShapedBody, BodySurface) {
    let m = BodyModel::load_default().unwrap();
    let body = m.shape(&MacroParams::default()).unwrap();
    let surface = BodySurface::new(&m, &body);
    (m, body, surface)
}

/// Writes `spec` out as an outfit bound to `to` and reads it back through the real-outfit path.
fn through_outfit(
    name: &str,
    spec: &ProceduralSpec,
    to: MeshId,
    (m, body, surface): &(BodyModel, ShapedBody, BodySurface),
) -> (Vec<PreparedGarment>, usize) {
    let g = build(spec, m, body).unwrap();
    let (bindings, scales) = bind_to_mesh(&g.positions, m, body, to).unwrap();
    let uvs: Vec<Vec2> = g.positions.iter().map(|p| Vec2::new(p.x, p.y)).collect();
    let dir = std::env::temp_dir().join(format!("dc-coverage-{}-{name}", std::process::id()));
    let mhclo = write_outfit(
        &dir,
        name,
        &g.positions,
        &g.triangles,
        &uvs,
        &bindings,
        &scales,
    )
    .unwrap();
    let preps = prepare_outfit(&mhclo, None, m, body, surface).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    (preps, g.positions.len())
}

/// 95th percentile of the distance from each of `points` to the surface `tree`, mm.
fn p95_to_surface(points: &[glam::Vec3], tree: &TriangleBvh) -> f32 {
    let mut d: Vec<f32> = points
        .iter()
        .map(|&p| tree.closest(p).map_or(f32::MAX, |h| h.distance))
        .collect();
    d.sort_by(f32::total_cmp);
    d[(d.len() as f32 * 0.95) as usize] * 1e3
}

#[test]
fn written_skirts_come_back_as_skirts_with_the_cylindrical_mapping_and_no_spikes() {
    let setup = setup();
    let (m, body, surface) = &setup;
    let dir = std::env::temp_dir().join(format!("dc-coverage-rt-{}", std::process::id()));
    let cases = [
        ("long_flared_on_tights", 0.95, 0.7, MeshId::Tights),
        ("knee_on_tights", 0.6, 0.3, MeshId::Tights),
        ("short_on_skirt_helper", 0.35, 0.2, MeshId::Skirt),
    ];
    for (name, length, flare, to) in cases {
        let spec = ProceduralSpec::Skirt {
            length,
            flare,
            drop: 0.0,
        };
        let (preps, n) = through_outfit(name, &spec, to, &setup);
        assert_eq!(preps.len(), 1, "{name}: one garment");
        let p = &preps[0];
        assert_eq!(p.garment.kind, GarmentKind::Skirt, "{name}");
        assert_eq!(p.garment.vertices.len(), n, "{name}: kept whole");
        assert!(matches!(p.mapping, GarmentMapping::Cylinder(_)), "{name}");
        let (r, meshes) = round_trip(p, m, body, surface, MapResolution::R128, None, &dir).unwrap();
        assert!(
            r.mean_mm <= 2.0 && r.p95_mm <= 6.0 && r.chamfer_mm <= 5.0,
            "{name}: {r:?}"
        );
        let source = TriangleBvh::new(&meshes.source, &p.garment.triangles);
        let spikes = p95_to_surface(&meshes.regenerated.positions, &source);
        assert!(
            spikes <= 10.0,
            "{name}: regenerated → source p95 {spikes} mm"
        );
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_long_top_stays_one_top_and_trousers_stay_trousers() {
    let setup = setup();
    let top = ProceduralSpec::Upper {
        sleeve: 0.8,
        hem: 0.0,
        opening: None,
        looseness: 0.02,
        sleeve_ease: 0.0,
        neckline: 0.0,
        hem_flare: 0.03,
    };
    let (preps, n) = through_outfit("long_top", &top, MeshId::Tights, &setup);
    let kinds: Vec<_> = preps.iter().map(|p| p.garment.kind).collect();
    assert_eq!(
        kinds,
        vec![GarmentKind::Upper],
        "a hem below the hips is not cut off"
    );
    assert_eq!(preps[0].garment.vertices.len(), n);
    let pants = ProceduralSpec::Pants {
        leg: 0.9,
        looseness: 0.015,
        leg_flare: 0.02,
        rise: 0.0,
    };
    let (preps, _) = through_outfit("trousers", &pants, MeshId::Tights, &setup);
    let kinds: Vec<_> = preps.iter().map(|p| p.garment.kind).collect();
    assert_eq!(kinds, vec![GarmentKind::Lower]);
    assert!(matches!(preps[0].mapping, GarmentMapping::Body));
}

#[test]
fn layers_follow_what_covers_what() {
    let (m, body, surface) = setup();
    let top = |looseness| ProceduralSpec::Upper {
        sleeve: 0.5,
        hem: 0.0,
        opening: None,
        looseness,
        sleeve_ease: 0.0,
        neckline: 0.0,
        hem_flare: 0.0,
    };
    let pants = |looseness| ProceduralSpec::Pants {
        leg: 1.0,
        looseness,
        leg_flare: 0.0,
        rise: 0.05,
    };
    let prep = |name: &str, spec: &ProceduralSpec| {
        deepcloth::garment::prepare_procedural(name, spec, &m, &body, &surface).unwrap()
    };
    // A loose shirt over snug trousers is outside them; a snug one tucked into loose trousers
    // is inside, against the order of the kinds.
    let (over, under) = (prep("shirt", &top(0.03)), prep("trousers", &pants(0.005)));
    assert_eq!(
        deepcloth::garment::layer_ranks(&[&over, &under]),
        vec![1, 0]
    );
    let (tucked, loose) = (prep("shirt", &top(0.004)), prep("trousers", &pants(0.03)));
    assert_eq!(
        deepcloth::garment::layer_ranks(&[&tucked, &loose]),
        vec![0, 1]
    );
}
