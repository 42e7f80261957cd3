//! Real MakeHuman outfits: fit, push-out, split, correspondence, UV maps and the round trip.

use deepcloth::body::{BodyModel, MacroParams, ShapedBody};
use deepcloth::garment::round_trip;
use deepcloth::garment::{BodySurface, CorrespondencePath, GarmentKind, Outfit};
use deepcloth::garment::{prepare_outfit, resolve_garment_spec};
use deepcloth::uv::MapResolution;

fn setup() -> (BodyModel, ShapedBody, BodySurface) {
    let m = BodyModel::load_default().unwrap();
    let body = m.shape(&MacroParams::default()).unwrap();
    let surface = BodySurface::new(&m, &body);
    (m, body, surface)
}

fn tmp() -> std::path::PathBuf {
    std::env::temp_dir().join(format!("dc-garments-{}", std::process::id()))
}

/// Connected surfaces of a triangle mesh (through shared vertices).
fn surfaces(triangles: &[[u32; 3]], vertex_count: usize) -> usize {
    let mut parent: Vec<usize> = (0..vertex_count).collect();
    fn root(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for t in triangles {
        for k in 1..3 {
            let (a, b) = (
                root(&mut parent, t[0] as usize),
                root(&mut parent, t[k] as usize),
            );
            parent[a] = b;
        }
    }
    let used: std::collections::HashSet<usize> = triangles
        .iter()
        .flatten()
        .map(|&v| root(&mut parent, v as usize))
        .collect();
    used.len()
}

#[test]
fn outfits_split_into_their_garments() {
    let (m, body, _) = setup();
    let kinds = |name: &str| -> Vec<(GarmentKind, usize)> {
        let o = Outfit::load(&deepcloth::assets::outfit_path(name), &m).unwrap();
        o.split(&body)
            .iter()
            .map(|g| (g.kind, g.vertices.len()))
            .collect()
    };
    use GarmentKind::*;
    assert_eq!(
        kinds("female_casualsuit01")
            .iter()
            .map(|k| k.0)
            .collect::<Vec<_>>(),
        vec![Upper, Lower]
    );
    // One connected surface with no waist edge: cut along the waist.
    let c = kinds("male_casualsuit01");
    assert_eq!(
        c.iter().map(|k| k.0).collect::<Vec<_>>(),
        vec![Upper, Lower]
    );
    assert!(c[0].1 > 2000 && c[1].1 > 2000, "{c:?}");
    // The cut leaves no strip of the shirt's hem on the trousers' side (loose flaps the hands
    // carried away): each garment is one connected surface.
    let o = Outfit::load(&deepcloth::assets::outfit_path("male_casualsuit01"), &m).unwrap();
    for g in o.split(&body) {
        assert_eq!(surfaces(&g.triangles, g.vertices.len()), 1, "{}", g.name);
    }
    // Overalls over a T-shirt.
    assert_eq!(
        kinds("male_worksuit01")
            .iter()
            .map(|k| k.0)
            .collect::<Vec<_>>(),
        vec![Upper, Jumpsuit]
    );
    // A shirt that hangs below the waist over the trousers stays one top: its hem is not cut
    // off into the lower garment.
    let o = Outfit::load(&deepcloth::assets::outfit_path("male_casualsuit02"), &m).unwrap();
    let split = o.split(&body);
    let (label, _) = o.pieces();
    let top = split.iter().find(|g| g.kind == Upper).unwrap();
    let shirt = label[top.vertices[0] as usize];
    let whole = label.iter().filter(|&&l| l == shirt).count();
    assert_eq!(top.vertices.len(), whole, "the shirt is whole");
    let s = &body.skeleton;
    let waist = s.heads[s.bone("LowerBack").unwrap()].y;
    let fitted = o.fit(&body);
    assert!(
        top.vertices
            .iter()
            .filter(|&&v| fitted[v as usize].y < waist)
            .count()
            > 100,
        "and hangs below the waist"
    );
    // The belt (third piece) joins the shorts.
    let o = Outfit::load(&deepcloth::assets::outfit_path("female_casualsuit02"), &m).unwrap();
    assert_eq!(o.pieces().1, 3);
    let lower = o
        .split(&body)
        .into_iter()
        .find(|g| g.kind == Lower)
        .unwrap();
    let (label, _) = o.pieces();
    let pieces_in_lower: std::collections::HashSet<u32> =
        lower.vertices.iter().map(|&v| label[v as usize]).collect();
    assert_eq!(pieces_in_lower.len(), 2, "shorts and belt");
    // Every outfit vertex lands in a garment; only vertices on a cut are in two.
    for name in deepcloth::assets::outfit_names() {
        let o = Outfit::load(&deepcloth::assets::outfit_path(&name), &m).unwrap();
        let garments = o.split(&body);
        let mut seen = vec![0u8; o.mhclo.bindings.len()];
        garments
            .iter()
            .flat_map(|g| &g.vertices)
            .for_each(|&v| seen[v as usize] += 1);
        let used: std::collections::HashSet<u32> = o.triangles.iter().flatten().copied().collect();
        assert!(
            used.iter().all(|&v| seen[v as usize] >= 1),
            "{name}: a vertex is in no garment"
        );
        let twice = seen.iter().filter(|&&s| s > 1).count();
        assert!(
            twice * 20 < seen.len(),
            "{name}: {twice} vertices in two garments"
        );
    }
}

#[test]
fn push_out_leaves_no_vertex_inside_and_correspondences_reproduce_the_garment() {
    let (m, body, surface) = setup();
    let (path, _) = resolve_garment_spec("female_sportsuit01").unwrap();
    let prepared = prepare_outfit(&path, None, &m, &body, &surface).unwrap();
    assert!(
        prepared.iter().map(|p| p.pushed_out).sum::<usize>() > 100,
        "the sports suit starts inside the skin"
    );
    for p in &prepared {
        let mut projected = 0;
        for (g, c) in p.rest.iter().zip(&p.correspondences) {
            let (q, n) = surface.point_normal(c.triangle, c.bary);
            if c.path == CorrespondencePath::Projected {
                assert!(
                    (q + n * c.distance).distance(*g) < 1e-4,
                    "projection must satisfy g = p + d n"
                );
                projected += 1;
            }
            let hit = surface.closest(*g);
            let (cq, cn) = surface.point_normal(hit.triangle, hit.bary);
            assert!(
                (*g - cq).dot(cn) > 0.0015,
                "a vertex is still inside the body"
            );
        }
        assert!(
            projected * 10 > p.rest.len() * 9,
            "{}: most vertices project",
            p.garment.name
        );
    }
}

#[test]
fn round_trip_meets_the_representation_goals_on_every_real_garment() {
    // The goals at R = 128, rest pose: mean <= 2 mm, p95 <= 6 mm (resample mode, over
    // the outer layer's vertices and over every vertex), chamfer <= 5 mm (regenerate mode).
    // The loose male outfits met them once close layers were merged and off-chart hems placed
    // on the extended chart; the one-piece suit over every vertex once its inner sheets (under
    // collar, cuffs and pocket flaps) were read from the second layer.
    let (m, body, surface) = setup();
    let dir = tmp().join("goals");
    let mut garments = 0;
    for outfit in deepcloth::assets::outfit_names() {
        let (path, _) = resolve_garment_spec(&outfit).unwrap();
        for prep in prepare_outfit(&path, None, &m, &body, &surface).unwrap() {
            let (r, _) =
                round_trip(&prep, &m, &body, &surface, MapResolution::R128, None, &dir).unwrap();
            assert!(
                r.mean_mm <= 2.0 && r.p95_mm <= 6.0 && r.chamfer_mm <= 5.0,
                "{r:?}"
            );
            assert!(r.all_mean_mm <= 2.0 && r.all_p95_mm <= 6.0, "{r:?}");
            garments += 1;
        }
    }
    assert_eq!(garments, 14);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn round_trip_of_every_real_garment_posed() {
    // Posed shift maps carry no goal (BENCHMARKS.md); these bounds guard against regressions
    // on an extreme climbing frame.
    let (m, body, surface) = setup();
    let bvh = deepcloth::motion::Bvh::read(&deepcloth::assets::pose_clip_path("01_03")).unwrap();
    let rt = deepcloth::motion::Retargeter::for_clip(&bvh, &body.skeleton).unwrap();
    let posed = body
        .pose(&rt.pose(&bvh, 1000).unwrap(), Default::default())
        .unwrap();
    let dir = tmp().join("all");
    for outfit in deepcloth::assets::outfit_names() {
        let (path, _) = resolve_garment_spec(&outfit).unwrap();
        for prep in prepare_outfit(&path, None, &m, &body, &surface).unwrap() {
            let (p, meshes) = round_trip(
                &prep,
                &m,
                &body,
                &surface,
                MapResolution::R128,
                Some(&posed),
                &dir,
            )
            .unwrap();
            assert!(p.mean_mm <= 4.0 && p.chamfer_mm <= 5.0, "{p:?}");
            assert!(!meshes.regenerated.triangles.is_empty());
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn map_files_round_trip_exactly_and_refuse_garbage() {
    let (m, body, surface) = setup();
    // The one-piece suit's top has an inner layer (under its collar and cuffs).
    let (path, part) = resolve_garment_spec("male_casualsuit01/upper").unwrap();
    let mut prep = prepare_outfit(&path, part.as_deref(), &m, &body, &surface)
        .unwrap()
        .remove(0);
    let plan = deepcloth::garment::GarmentMapPlan::new(
        &surface,
        &prep.rest,
        &prep.garment.triangles,
        &prep.correspondences,
        MapResolution::R64,
    );
    let map = plan.rest_map(&prep.correspondences);
    assert!(map.inner_distance.is_some(), "no inner layer to write");
    let layers = plan.multi_layer(&prep.correspondences, &map);
    for (c, inner) in prep.correspondences.iter_mut().zip(layers) {
        c.inner_layer = inner;
    }
    assert!(prep.correspondences.iter().any(|c| c.inner_layer));
    let dir = tmp().join("io");
    let f = dir.join("m.dcmap");
    deepcloth::garment::write_rest_map(&f, &map).unwrap();
    assert_eq!(deepcloth::garment::read_rest_map(&f).unwrap(), map);
    let c = dir.join("c.dccorr");
    deepcloth::garment::write_correspondences(&c, &prep.correspondences).unwrap();
    assert_eq!(
        deepcloth::garment::read_correspondences(&c, surface.triangles.len()).unwrap(),
        prep.correspondences
    );
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..bytes.len() / 2]).unwrap();
    assert!(matches!(
        deepcloth::garment::read_rest_map(&f),
        Err(deepcloth::Error::Parse { .. })
    ));
    assert!(
        deepcloth::garment::read_correspondences(&c, 10).is_err(),
        "triangles past the body"
    );
    assert!(
        deepcloth::garment::read_posed_map(&c).is_err(),
        "wrong magic"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn unknown_garments_and_bad_mhclo_files_are_errors() {
    assert!(resolve_garment_spec("no_such_outfit").is_err());
    let (m, body, surface) = setup();
    let (path, _) = resolve_garment_spec("female_casualsuit01").unwrap();
    assert!(prepare_outfit(&path, Some("hat"), &m, &body, &surface).is_err());
    // An outfit given by its file names one of its garments after a slash.
    let file = path.to_str().unwrap();
    assert_eq!(
        resolve_garment_spec(&format!("{file}/upper")).unwrap(),
        (path.clone(), Some("upper".to_string()))
    );
    let obj = path.with_extension("obj");
    assert_eq!(
        resolve_garment_spec(&format!("{}/lower", obj.display())).unwrap(),
        (path.clone(), Some("lower".to_string()))
    );
    assert!(resolve_garment_spec("/nonexistent/suit.mhclo/upper").is_err());
    // A binding past the base mesh names its line.
    let dir = tmp().join("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let broken = text.replacen("17090 17384 17383", "99999 17384 17383", 1);
    std::fs::write(dir.join("x.mhclo"), broken).unwrap();
    std::fs::copy(
        path.with_extension("obj"),
        dir.join("female_casualsuit01.obj"),
    )
    .unwrap();
    match Outfit::load(&dir.join("x.mhclo"), &m) {
        Err(deepcloth::Error::Parse { place, message, .. }) => {
            assert_eq!(place, deepcloth::error::Place::Line(30));
            assert!(message.contains("99999"));
        }
        other => panic!("{other:?}"),
    }
    // An OBJ whose vertex count differs from the bindings.
    std::fs::write(
        dir.join("female_casualsuit01.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",
    )
    .unwrap();
    std::fs::write(dir.join("x.mhclo"), &text).unwrap();
    assert!(matches!(
        Outfit::load(&dir.join("x.mhclo"), &m),
        Err(deepcloth::Error::Parse { .. })
    ));
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn real_outfit_meshes_are_valid_and_bad_meshes_are_refused() {
    let (m, body, surface) = setup();
    for name in deepcloth::assets::outfit_names() {
        let o = Outfit::load(&deepcloth::assets::outfit_path(&name), &m).unwrap();
        let fitted = o.fit(&body);
        for g in o.split(&body) {
            let pos: Vec<_> = g.vertices.iter().map(|&v| fitted[v as usize]).collect();
            deepcloth::mesh::validate_mesh(&g.name, &pos, &g.triangles).unwrap();
        }
    }
    // A degenerate face in an outfit's OBJ: the error names the file.
    let dir = tmp().join("degenerate");
    std::fs::create_dir_all(&dir).unwrap();
    let src = deepcloth::assets::outfit_path("male_casualsuit04");
    std::fs::copy(&src, dir.join("male_casualsuit04.mhclo")).unwrap();
    let obj = std::fs::read_to_string(src.with_extension("obj")).unwrap();
    let first_face = obj
        .lines()
        .find(|l| l.starts_with("f "))
        .unwrap()
        .to_string();
    let corner = first_face.split_whitespace().nth(1).unwrap().to_string();
    let degenerate = format!("f {corner} {corner} {corner}");
    std::fs::write(
        dir.join("male_casualsuit04.obj"),
        obj.replacen(&first_face, &degenerate, 1),
    )
    .unwrap();
    let err = prepare_outfit(
        &dir.join("male_casualsuit04.mhclo"),
        None,
        &m,
        &body,
        &surface,
    )
    .map(|_| ())
    .expect_err("must be refused");
    assert!(
        err.to_string().contains("degenerate")
            && err.to_string().contains("male_casualsuit04.mhclo"),
        "{err}"
    );
    // A garment far from the body (every binding offset huge) covers no part of it.
    let mhclo = std::fs::read_to_string(&src).unwrap();
    let far: String = mhclo
        .lines()
        .map(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            if w.len() == 9 && w[0].parse::<u32>().is_ok() {
                format!(
                    "{} {} {} {} {} {} 50.0 30.0 0.0",
                    w[0], w[1], w[2], w[3], w[4], w[5]
                )
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(dir.join("male_casualsuit04.mhclo"), far).unwrap();
    std::fs::write(dir.join("male_casualsuit04.obj"), &obj).unwrap();
    let err = prepare_outfit(
        &dir.join("male_casualsuit04.mhclo"),
        None,
        &m,
        &body,
        &surface,
    )
    .map(|_| ())
    .expect_err("must be refused");
    assert!(
        err.to_string().contains("covers no part of the body"),
        "{err}"
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn delete_verts_hide_the_skin_under_each_outfit() {
    let (m, _, _) = setup();
    for name in deepcloth::assets::outfit_names() {
        let o = Outfit::load(&deepcloth::assets::outfit_path(&name), &m).unwrap();
        let hidden = o.hidden_body_vertices(&m);
        // Every outfit hides some skin (torso at least) and never the head.
        assert!(hidden.len() > 500, "{name}: {} hidden", hidden.len());
        let body = m.mesh(deepcloth::body::MeshId::Body);
        assert!(hidden.iter().all(|&v| v < body.row_count));
    }
}

#[test]
fn off_chart_hems_are_placed_on_the_chart_extended_past_its_border() {
    // Trouser hems over the feet have their closest body point off the main chart. They are
    // placed on the closest chart triangle's plane extended past the border (as the maps'
    // dilation extends it), where the normal line through them reaches, instead of on the
    // border itself, whose tangential offset the 1-channel map cannot hold.
    let (m, body, surface) = setup();
    let (path, _) = resolve_garment_spec("male_casualsuit01").unwrap();
    let preps = prepare_outfit(&path, None, &m, &body, &surface).unwrap();
    let lower = preps
        .iter()
        .find(|p| p.garment.name.ends_with("/lower"))
        .unwrap();
    let (mut n, mut residual, mut on_border) = (0, 0.0f32, 0.0f32);
    for (g, c) in lower.rest.iter().zip(&lower.correspondences) {
        if !c.off_chart {
            continue;
        }
        assert!(surface.on_chart[c.triangle as usize]);
        assert!(c.uv.cmpge(glam::Vec2::ZERO).all() && c.uv.cmple(glam::Vec2::ONE).all());
        let (p, normal) = surface.point_normal(c.triangle, c.bary);
        residual += (p + normal * c.distance - *g).length();
        // What a point on the triangle itself would leave: the tangential part of g - q.
        let b = c.bary.max(glam::Vec3::ZERO) / c.bary.max(glam::Vec3::ZERO).element_sum();
        let (q, nq) = surface.point_normal(c.triangle, b);
        on_border += (*g - q - nq * (*g - q).dot(nq)).length();
        n += 1;
    }
    let (residual, on_border) = (1e3 * residual / n as f32, 1e3 * on_border / n as f32);
    // Measured: 248 vertices, 0.38 mm left against 14.1 mm on the triangle (406, 0.26 and
    // 12.6 while the shirt's hem flaps by the hands went with the trousers).
    assert!(n > 200, "{n} off-chart vertices");
    assert!(
        residual < 1.0 && on_border > 5.0 * residual,
        "{residual:.2} mm left, {on_border:.2} mm on the triangle"
    );
}

#[test]
fn regenerated_meshes_are_the_same_every_time() {
    // Seam welding must not depend on hash-map order (it did: a weld's direction changed from
    // run to run). Two round trips in one process use differently seeded maps.
    let (m, body, surface) = setup();
    let dir = tmp().join("determinism");
    let (path, _) = resolve_garment_spec("male_casualsuit04").unwrap();
    let prep = prepare_outfit(&path, Some("upper"), &m, &body, &surface)
        .unwrap()
        .remove(0);
    let run = || round_trip(&prep, &m, &body, &surface, MapResolution::R128, None, &dir).unwrap();
    let ((first, a), (second, b)) = (run(), run());
    assert!(a.regenerated.welded > 0, "the case must weld a seam");
    assert_eq!(a.regenerated.triangles, b.regenerated.triangles);
    assert_eq!(a.regenerated.positions, b.regenerated.positions);
    assert_eq!(first.chamfer_mm, second.chamfer_mm);
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn each_garment_hides_the_skin_it_covers_and_the_outfit_all_it_hides() {
    let (m, body, surface) = setup();
    let path = deepcloth::assets::outfit_path("male_casualsuit02");
    let outfit = Outfit::load(&path, &m).unwrap();
    let all = outfit.hidden_body_vertices(&m);
    let garments = prepare_outfit(&path, None, &m, &body, &surface).unwrap();
    assert!(garments.len() >= 2 && !all.is_empty());
    let mut union: Vec<u32> = garments
        .iter()
        .flat_map(|g| g.hidden_body.iter().copied())
        .collect();
    union.sort();
    let n = union.len();
    union.dedup();
    assert_eq!(union.len(), n, "a hidden vertex goes to one garment");
    let mut want = all.clone();
    want.sort();
    assert_eq!(union, want, "together they hide what the outfit hides");
    // The top hides skin above the hips, the trousers below: the mean heights say so.
    let rest = body.mesh_rest(deepcloth::body::MeshId::Body);
    let mean_y = |kind: GarmentKind| {
        let g = garments.iter().find(|g| g.garment.kind == kind).unwrap();
        assert!(!g.hidden_body.is_empty(), "{}", g.garment.name);
        g.hidden_body
            .iter()
            .map(|&v| rest[v as usize].y)
            .sum::<f32>()
            / g.hidden_body.len() as f32
    };
    assert!(mean_y(GarmentKind::Upper) > mean_y(GarmentKind::Lower) + 0.3);
    // Shown alone, a garment hides its share only.
    let top = prepare_outfit(&path, Some("upper"), &m, &body, &surface).unwrap();
    assert!(top[0].hidden_body.len() < all.len());
}
