//! Named physics cases for the XPBD simulator, with stated tolerances.

use deepcloth::sim::{Cloth, ClothParams, Distance, SphereCollider, energy};
use glam::Vec3;

fn chain(points: &[Vec3], mass: f32, compliance: f32) -> Cloth {
    let n = points.len();
    Cloth {
        x: points.to_vec(),
        v: vec![Vec3::ZERO; n],
        inv_mass: vec![1.0 / mass; n],
        distances: (0..n - 1)
            .map(|i| Distance {
                a: i as u32,
                b: i as u32 + 1,
                rest: points[i].distance(points[i + 1]),
                compliance,
            })
            .collect(),
        ..Default::default()
    }
}

/// Solves a cosh(s / a)-shaped catenary through (±span/2, 0) with arc length `length`.
fn catenary_a(span: f32, length: f32) -> f64 {
    let (s, l) = (span as f64, length as f64);
    let (mut lo, mut hi) = (1e-4f64, 100.0f64);
    for _ in 0..200 {
        let a = 0.5 * (lo + hi);
        if 2.0 * a * (s / (2.0 * a)).sinh() > l {
            lo = a
        } else {
            hi = a
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn chain_pinned_at_both_ends_converges_to_the_catenary_within_1_percent_of_the_span() {
    let (n, span, length) = (61usize, 1.0f32, 1.3f32);
    // Start as a straight zig-zag-free arc of the right length: a sagging parabola guess.
    let pts: Vec<Vec3> = (0..n)
        .map(|i| {
            let t = i as f32 / (n - 1) as f32;
            Vec3::new(
                -span / 2.0 + span * t,
                -0.3 * (1.0 - (2.0 * t - 1.0).powi(2)),
                0.0,
            )
        })
        .collect();
    let mut c = chain(&pts, 0.01, 0.0);
    // Re-set rest lengths so the chain's total length is exactly `length`.
    let seg = length / (n - 1) as f32;
    c.distances.iter_mut().for_each(|d| d.rest = seg);
    c.pin(0);
    c.pin(n - 1);
    c.x[0] = Vec3::new(-span / 2.0, 0.0, 0.0);
    c.x[n - 1] = Vec3::new(span / 2.0, 0.0, 0.0);
    let params = ClothParams {
        substeps: 40,
        damping: 5.0,
        ..Default::default()
    };
    for _ in 0..600 {
        c.step(1.0 / 60.0, &params, &[]);
    }
    let a = catenary_a(span, length);
    let sag = a * ((span as f64) / (2.0 * a)).cosh();
    let worst =
        c.x.iter()
            .map(|p| {
                let y = a * ((p.x as f64) / a).cosh() - sag;
                (p.y as f64 - y).abs()
            })
            .fold(0.0, f64::max);
    assert!(
        worst < 0.01 * span as f64,
        "worst deviation {worst:.4} m from the catenary"
    );
}

#[test]
fn hanging_strip_stretches_as_its_compliance_predicts_within_5_percent() {
    let (n, seg, mass, compliance) = (21usize, 0.05f32, 0.02f32, 2e-3f32);
    let pts: Vec<Vec3> = (0..n)
        .map(|i| Vec3::new(0.0, -(i as f32) * seg, 0.0))
        .collect();
    let mut c = chain(&pts, mass, compliance);
    c.pin(0);
    let params = ClothParams {
        substeps: 40,
        damping: 4.0,
        ..Default::default()
    };
    for _ in 0..900 {
        c.step(1.0 / 60.0, &params, &[]);
    }
    // Link i carries the weight of the n - 1 - i particles below it: extension α T.
    let g = 9.81f32;
    let predicted: f32 = (0..n - 1)
        .map(|i| compliance * (n - 1 - i) as f32 * mass * g)
        .sum();
    let measured = c.x[0].distance(c.x[n - 1]) - seg * (n - 1) as f32;
    let rel = (measured - predicted).abs() / predicted;
    assert!(
        rel < 0.05,
        "elongation {measured:.4} m, predicted {predicted:.4} m ({:.1} %)",
        rel * 100.0
    );
}

fn grid(nx: usize, ny: usize, size: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut p = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            p.push(Vec3::new(
                i as f32 / (nx - 1) as f32 * size - size / 2.0,
                0.0,
                j as f32 / (ny - 1) as f32 * size - size / 2.0,
            ));
        }
    }
    let mut t = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let v = (j * nx + i) as u32;
            t.push([v, v + nx as u32, v + 1]);
            t.push([v + 1, v + nx as u32, v + nx as u32 + 1]);
        }
    }
    (p, t)
}

#[test]
fn undamped_swinging_cloth_keeps_its_energy_within_5_percent_over_10000_steps() {
    let (p, t) = grid(8, 8, 0.4);
    let mut c = Cloth::from_mesh(&p, &t, 0.2, 0.0, 0.2);
    c.pin(0);
    c.pin(7);
    let params = ClothParams {
        substeps: 10,
        damping: 0.0,
        ..Default::default()
    };
    let dt = 1.0 / 1000.0;
    let e0 = energy(&c, params.gravity);
    let (mut worst, mut ke_max) = (0f64, 0f64);
    for _ in 0..10_000 {
        c.step(dt, &params, &[]);
        let e = energy(&c, params.gravity);
        worst = worst.max((e - e0).abs());
        let ke: f64 =
            c.v.iter()
                .zip(&c.inv_mass)
                .filter(|(_, w)| **w > 0.0)
                .map(|(v, w)| 0.5 / *w as f64 * v.length_squared() as f64)
                .sum();
        ke_max = ke_max.max(ke);
    }
    // Relative to the energy that swings between potential and kinetic.
    assert!(ke_max > 1e-3, "the cloth must swing");
    assert!(
        worst < 0.05 * ke_max,
        "energy drift {worst:.5} J against a swing of {ke_max:.5} J"
    );
}

#[test]
fn cloth_dropped_on_a_sphere_rests_with_no_vertex_inside() {
    let (mut p, t) = grid(16, 16, 0.6);
    p.iter_mut().for_each(|v| v.y = 0.6);
    // Bending stiffness of a stiff fabric, N·m.
    let mut c = Cloth::from_mesh(&p, &t, 0.2, 1e-6, 1e-4);
    let sphere = SphereCollider {
        centre: Vec3::ZERO,
        radius: 0.3,
    };
    let params = ClothParams {
        substeps: 20,
        damping: 1.0,
        thickness: 0.003,
        friction: 0.8,
        ..Default::default()
    };
    for _ in 0..240 {
        c.step(1.0 / 60.0, &params, &[&sphere]);
    }
    let inside = c.x.iter().filter(|x| x.length() < sphere.radius).count();
    assert_eq!(inside, 0, "{inside} vertices inside the sphere");
    let speed = c.v.iter().map(|v| v.length()).fold(0.0, f32::max);
    assert!(speed < 0.2, "still moving at {speed} m/s");
    // It rests on the sphere, draped: the centre on top, the corners below it.
    let centre = c.x[8 * 16 + 8];
    assert!(
        (centre.y - 0.303).abs() < 0.01 && centre.x.abs() < 0.05 && centre.z.abs() < 0.05,
        "centre at {centre:?}"
    );
    assert!(c.x[0].y < 0.2, "corner at {:?}", c.x[0]);
}

/// The default body, garments `spec` prepared on it, and clip `clip` retargeted onto it with
/// its first `skip` frames dropped.
fn garments_on_clip(
    spec: &str,
    clip: &str,
    skip: usize,
) -> (
    deepcloth::body::BodyModel,
    deepcloth::body::ShapedBody,
    Vec<deepcloth::garment::PreparedGarment>,
    deepcloth::motion::RetargetedClip,
) {
    use deepcloth::motion::{Bvh, Retargeter};
    let m = deepcloth::body::BodyModel::load_default().unwrap();
    let body = m.shape(&Default::default()).unwrap();
    let surface = deepcloth::garment::BodySurface::new(&m, &body);
    let preps = deepcloth::garment::prepare(spec, &m, &body, &surface).unwrap();
    let bvh = Bvh::read(&deepcloth::assets::pose_clip_path(clip)).unwrap();
    let rt = Retargeter::for_clip(&bvh, &body.skeleton).unwrap();
    let mut clip = rt.clip(&bvh).unwrap();
    clip.poses.drain(..skip);
    (m, body, preps, clip)
}

#[test]
fn a_real_tshirt_follows_a_cmu_clip_without_blowing_up() {
    use deepcloth::sim::{DriveParams, simulate_clip};
    let (m, body, mut preps, clip) = garments_on_clip("male_casualsuit04/upper", "01_01", 600);
    let prep = preps.remove(0);
    let params = DriveParams {
        drape_s: 0.2,
        blend_s: 0.3,
        ..Default::default()
    };
    let frames = simulate_clip(&prep, &m, &body, &clip, 10, &params).unwrap();
    assert_eq!(frames.len(), 10);
    for (k, f) in frames.iter().enumerate() {
        assert!(f.garment.iter().all(|p| p.is_finite()));
        // Measured on 60 frames from here: at worst 0.74 % inside, 2.7 % mean stretch
        // (BENCHMARKS.md, "Simulator, second pass").
        assert!(
            f.measure.penetration < 0.02 && f.measure.stretch < 0.06,
            "frame {k}: {:.3} inside, {:.3} stretch",
            f.measure.penetration,
            f.measure.stretch
        );
    }
    // The shirt moves with the body: its centroid stays within 15 cm of the chest joint.
    let last = frames.last().unwrap();
    let centroid = last.garment.iter().copied().sum::<glam::Vec3>() / last.garment.len() as f32;
    let chest = body.skeleton.forward(&last.pose).heads[body.skeleton.bone("Spine1").unwrap()];
    assert!(
        centroid.distance(chest) < 0.15,
        "shirt {centroid:?}, chest {chest:?}"
    );
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let (p, t) = grid(40, 40, 1.0);
    let run = |threads: usize, parallel: bool| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut c = Cloth::from_mesh(&p, &t, 0.2, 1e-7, 1e-4);
            c.pin(0);
            c.pin(39);
            let params = ClothParams {
                substeps: 8,
                parallel,
                ..Default::default()
            };
            for _ in 0..20 {
                c.step(
                    1.0 / 60.0,
                    &params,
                    &[&SphereCollider {
                        centre: Vec3::new(0.0, -0.5, 0.0),
                        radius: 0.3,
                    }],
                );
            }
            c.x
        })
    };
    let serial = run(1, false);
    assert_eq!(serial, run(1, true));
    assert_eq!(
        serial,
        run(2, true),
        "two threads must give bit-identical positions"
    );
}

#[test]
fn a_pose_jump_and_a_divergence_are_reported_with_their_frame() {
    use deepcloth::sim::{DriveParams, simulate_clip};
    // Frame 0 of the cgspeed files is a T-pose reference (itself a jump).
    let (m, body, mut preps, mut clip) = garments_on_clip("procedural/skirt_000", "01_01", 1);
    let prep = preps.remove(0);
    clip.poses.truncate(40);
    let mut slow = clip.clone();
    let params = DriveParams {
        drape_s: 0.05,
        blend_s: 0.05,
        ..Default::default()
    };
    // A jump of the root alone (a clip starting over, a character moved) does not reach the
    // cloth, simulated in the root frame: accepted.
    let mut moved = clip.clone();
    for p in &mut moved.poses[20..] {
        p.root_translation.x += 1.0;
        p.rotations[body.skeleton.root()] *= glam::Quat::from_rotation_y(2.0);
    }
    assert_eq!(
        simulate_clip(&prep, &m, &body, &moved, 10, &params)
            .unwrap()
            .len(),
        10
    );
    // A leg swung by 90 degrees between two frames is a broken stream.
    let thigh = body.skeleton.bone("LeftUpLeg").expect("a left thigh");
    for p in &mut clip.poses[20..] {
        p.rotations[thigh] *= glam::Quat::from_rotation_x(std::f32::consts::FRAC_PI_2);
    }
    match simulate_clip(&prep, &m, &body, &clip, 10, &params) {
        Err(deepcloth::Error::InvalidPose {
            frame: Some(20),
            message,
        }) => assert!(message.contains("jumps"), "{message}"),
        other => panic!("{:?}", other.map(|f| f.len())),
    }
    // XPBD stays bounded even at an absurd 0.5 s step; the speed guard (MAX_SPEED_M_S) is a
    // safety net that this clip cannot trip.
    slow.frame_time = 0.5;
    let rough = DriveParams {
        drape_s: 0.0,
        blend_s: 0.0,
        // One step a source frame, not 60 parts of 1/120 s each.
        max_step_s: 1.0,
        cloth: ClothParams {
            substeps: 1,
            ..DriveParams::default().cloth
        },
        ..Default::default()
    };
    let frames = simulate_clip(&prep, &m, &body, &slow, 10, &rough).unwrap();
    assert!(
        frames
            .iter()
            .all(|f| f.garment.iter().all(|p| p.is_finite()))
    );
}

/// A clip is simulated alike at any sampling rate: a 60 fps clip gives the frames of the
/// 120 fps clip with a pose interpolated before each of its frames (each source frame is
/// stepped in parts of `max_step_s`, drape and blend included), up to rounding (the first
/// frame's interpolation with itself is not bit for bit itself).
#[test]
fn a_60_fps_clip_is_simulated_as_its_120_fps_interpolation() {
    use deepcloth::sim::{DriveParams, simulate_clip};
    let (m, body, mut preps, clip) = garments_on_clip("procedural/skirt_000", "01_01", 1);
    let prep = preps.remove(0);
    let mut at_60 = clip.clone();
    at_60.poses = clip.poses.iter().step_by(2).take(12).cloned().collect();
    at_60.frame_time = clip.frame_time * 2.0;
    let mut at_120 = clip.clone();
    let before = std::iter::once(&at_60.poses[0]).chain(&at_60.poses);
    at_120.poses = before
        .zip(&at_60.poses)
        .flat_map(|(a, b)| [a.interpolate(b, 0.5), b.clone()])
        .collect();
    let params = DriveParams {
        drape_s: 0.05,
        blend_s: 0.05,
        ..Default::default()
    };
    let farthest = |a: &[deepcloth::sim::SimFrame], b: &[deepcloth::sim::SimFrame]| {
        assert_eq!((a.len(), b.len()), (5, 5));
        a.iter()
            .zip(b)
            .flat_map(|(a, b)| {
                a.garment
                    .iter()
                    .zip(&b.garment)
                    .map(|(p, q)| p.distance(*q))
            })
            .fold(0f32, f32::max)
    };
    let b = simulate_clip(&prep, &m, &body, &at_120, 5, &params).unwrap();
    let a = simulate_clip(&prep, &m, &body, &at_60, 5, &params).unwrap();
    let alike = farthest(&a, &b);
    assert!(alike < 1e-4, "{:.3} mm apart", alike * 1e3);
    // Stepping whole 1/60 s frames, as before, is another simulation.
    let whole = DriveParams {
        max_step_s: 1.0 / 60.0,
        ..params
    };
    let a = simulate_clip(&prep, &m, &body, &at_60, 5, &whole).unwrap();
    let unlike = farthest(&a, &b);
    assert!(
        unlike > 10.0 * alike.max(1e-5),
        "{:.3} mm apart",
        unlike * 1e3
    );
}

/// Fast motion does not make cloth tunnel through the body: the boxing clip's punches move the
/// wrists at several m/s, and the sleeves must stay outside (penetration here is the fraction
/// of vertices inside, depth how far the worst one is).
#[test]
fn sleeves_do_not_tunnel_through_the_body_in_fast_punches() {
    use deepcloth::body::{MeshId, SkinningMethod};
    use deepcloth::sim::MeshCollider;
    use deepcloth::sim::{DriveParams, simulate_clip};
    let (m, body, mut preps, clip) = garments_on_clip("male_casualsuit04/upper", "Boxing_Toes", 0);
    let prep = preps.remove(0);
    // The clip is fast: the fastest wrist speed over the simulated second.
    let wrist = body.skeleton.bone("LeftHand").unwrap();
    let speed = clip.poses[..120]
        .windows(2)
        .map(|w| {
            let (a, b) = (body.skeleton.forward(&w[0]), body.skeleton.forward(&w[1]));
            a.heads[wrist].distance(b.heads[wrist]) / clip.frame_time
        })
        .fold(0.0f32, f32::max);
    let frames = simulate_clip(&prep, &m, &body, &clip, 30, &DriveParams::default()).unwrap();
    let tris = &m.mesh(MeshId::Body).triangles;
    let mut worst = (0.0f32, 0.0f32);
    for (k, f) in frames.iter().enumerate() {
        let posed = body.pose(&f.pose, SkinningMethod::Linear).unwrap();
        let collider = MeshCollider::new(posed.mesh_positions(&m, MeshId::Body), tris);
        let depth = f
            .garment
            .iter()
            .map(|p| -collider.signed_distance(*p).0)
            .fold(0.0f32, f32::max);
        worst = (worst.0.max(f.measure.penetration), worst.1.max(depth));
        assert!(
            f.measure.penetration < 0.01 && depth < 0.01,
            "frame {k}: {:.2} % inside, {:.1} mm deep (wrist up to {speed:.1} m/s)",
            f.measure.penetration * 100.0,
            depth * 1000.0
        );
    }
    eprintln!(
        "boxing: wrist up to {speed:.1} m/s; worst {:.2} % inside, {:.1} mm deep",
        worst.0 * 100.0,
        worst.1 * 1000.0
    );
    assert!(speed > 2.0, "the clip is fast ({speed} m/s)");
}

/// An outfit simulated in layers keeps its top over its pants; simulated apart, the same
/// garments cross (the test can fail: it measures both).
#[test]
fn a_layered_outfit_keeps_the_overalls_over_the_tshirt() {
    use deepcloth::body::MeshId;
    use deepcloth::sim::MeshCollider;
    use deepcloth::sim::simulate_outfit;
    use deepcloth::sim::{DriveParams, simulate_clip};
    use deepcloth::sim::{GarmentSurfaceCollider, outward_winding};
    let (m, body, preps, clip) = garments_on_clip("male_worksuit01", "01_01", 600);
    let params = DriveParams {
        drape_s: 0.2,
        blend_s: 0.3,
        ..Default::default()
    };
    let refs: Vec<_> = preps.iter().collect();
    let layered = simulate_outfit(&refs, &m, &body, &clip, 10, &params).unwrap();
    let (shirt, overalls) = (
        preps
            .iter()
            .position(|p| p.garment.name.ends_with("/upper"))
            .unwrap(),
        preps
            .iter()
            .position(|p| p.garment.name.ends_with("/jumpsuit"))
            .unwrap(),
    );
    let worst_layered = layered
        .iter()
        .map(|f| f.layer_penetration[overalls])
        .fold(0.0f32, f32::max);
    assert!(
        layered.iter().all(|f| f.layer_penetration[shirt] == 0.0),
        "the shirt is innermost"
    );
    // The same garments simulated apart, measured the same way.
    let apart: Vec<_> = preps
        .iter()
        .map(|p| simulate_clip(p, &m, &body, &clip, 10, &params).unwrap())
        .collect();
    let rest_body = MeshCollider::new(
        body.mesh_rest(MeshId::Body),
        &m.mesh(MeshId::Body).triangles,
    );
    let out = outward_winding(&preps[shirt].rest, &preps[shirt].garment.triangles, |x| {
        rest_body.signed_distance(x).2
    });
    let worst_apart = (0..10)
        .map(|k| {
            let surface = GarmentSurfaceCollider::new(
                &apart[shirt][k].garment,
                &preps[shirt].garment.triangles,
                out,
            );
            let g = &apart[overalls][k].garment;
            g.iter()
                .filter(|p| {
                    surface
                        .signed_distance(**p)
                        .is_some_and(|(d, _, _)| d < 0.0)
                })
                .count() as f32
                / g.len() as f32
        })
        .fold(0.0f32, f32::max);
    eprintln!(
        "overalls under the T-shirt: {:.2} % layered, {:.2} % apart",
        worst_layered * 100.0,
        worst_apart * 100.0
    );
    assert!(
        worst_layered < 0.01,
        "layered: {:.2} %",
        worst_layered * 100.0
    );
    assert!(worst_layered < worst_apart, "layering must help");
}
