//! The procedural garment family: fixed counts, valid meshes, recorded parameters, and every
//! member meeting the representation goals at R = 128.

use deepcloth::body::{BodyModel, MacroParams};
use deepcloth::garment::prepare;
use deepcloth::garment::procedural::{FAMILY_COUNTS, ProceduralSpec, family};
use deepcloth::garment::round_trip;
use deepcloth::garment::{BodySurface, GarmentKind};
use deepcloth::uv::MapResolution;

#[test]
fn family_has_its_counts_and_is_deterministic() {
    let f = family();
    assert_eq!(f.len(), FAMILY_COUNTS.iter().sum::<usize>());
    let count = |k: GarmentKind| f.iter().filter(|(_, s)| s.kind() == k).count();
    assert_eq!(count(GarmentKind::Upper), 200);
    assert_eq!(count(GarmentKind::Lower), 100);
    assert_eq!(count(GarmentKind::Skirt), 50);
    assert_eq!(count(GarmentKind::Jumpsuit), 20);
    assert_eq!(f, family(), "seeded");
    let openings = f
        .iter()
        .filter(|(_, s)| {
            matches!(
                s,
                ProceduralSpec::Upper {
                    opening: Some(_),
                    ..
                }
            )
        })
        .count();
    assert!(openings >= 60, "front openings: {openings}");
    let shorts = f
        .iter()
        .filter(|(_, s)| matches!(s, ProceduralSpec::Pants { leg, .. } if *leg < 0.5))
        .count();
    assert!(shorts >= 20, "shorts: {shorts}");
}

#[test]
fn every_member_is_a_valid_mesh_and_meets_the_round_trip_goals() {
    let m = BodyModel::load_default().unwrap();
    let body = m.shape(&MacroParams::default()).unwrap();
    let surface = BodySurface::new(&m, &body);
    let dir = std::env::temp_dir().join(format!("dc-family-{}", std::process::id()));
    // `prepare` builds each member and validates its mesh (no degenerate triangles, manifold
    // edges, no unused vertices).
    let all = prepare("procedural", &m, &body, &surface).unwrap();
    assert_eq!(all.len(), 370);
    for p in &all {
        let (r, _) = round_trip(p, &m, &body, &surface, MapResolution::R128, None, &dir).unwrap();
        assert!(
            r.mean_mm <= 2.0 && r.p95_mm <= 6.0 && r.chamfer_mm <= 5.0,
            "{r:?} {:?}",
            p.spec
        );
    }
    std::fs::remove_dir_all(dir).ok();
}
