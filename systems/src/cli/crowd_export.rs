//! The crowd's outputs: the animated scene (.glb) and the contact sheet (PNG).

use crate::crowd::{CrowdAssets, CrowdCharacter, CrowdPlan};
use crate::crowd_run::CrowdRecord;
use deepcloth::Result;
use deepcloth::body::top_four_influences;
use deepcloth::body::{BodyModel, MeshId};
use deepcloth::garment::PreparedGarment;
use deepcloth::io::{AnimatedMesh, AnimatedScene, SkinnedBody};
use deepcloth::render::{Canvas, OrthoView, SHEET_BACKGROUND};
use glam::{Quat, Vec3};
use std::sync::Arc;

const SKIN: [f32; 3] = [0.80, 0.62, 0.50];
const OUTFIT_COLOURS: [[f32; 3]; 7] = [
    [0.20, 0.35, 0.75],
    [0.70, 0.20, 0.25],
    [0.25, 0.55, 0.30],
    [0.55, 0.45, 0.25],
    [0.45, 0.25, 0.60],
    [0.15, 0.55, 0.60],
    [0.60, 0.60, 0.62],
];

/// The colour of garment `garment` of character `c`: one hue an outfit in `outfits` order, or
/// one a character when it is dressed in styles (each of its garments is its own).
fn garment_colour(outfits: &[String], c: &CrowdCharacter, garment: usize) -> [f32; 3] {
    let k = if c.styles.is_empty() {
        outfits.iter().position(|o| *o == c.outfit).unwrap_or(0)
    } else {
        c.index
    };
    let c = OUTFIT_COLOURS[k % OUTFIT_COLOURS.len()];
    // The second garment of an outfit a shade darker, so the layers read apart.
    c.map(|x| x * if garment == 0 { 1.0 } else { 0.7 })
}

/// What each character wears, in spawn order ([`crate::crowd::crowd_dressing`]).
pub type Dressing = [Vec<Arc<PreparedGarment>>];

/// Builds the animated scene of a recorded run and returns its `.glb` bytes.
pub fn crowd_glb(
    model: &BodyModel,
    plan: &CrowdPlan,
    assets: &CrowdAssets,
    dressing: &Dressing,
    record: &CrowdRecord,
    frame_time: f32,
) -> Result<Vec<u8>> {
    let body = model.mesh(MeshId::Body);
    let rows = body.row_start as usize..(body.row_start + body.row_count) as usize;
    let (joints, weights) = top_four_influences(&model.bundle().skin, rows);
    let outfits = deepcloth::assets::outfit_names();
    let names: Vec<String> = plan
        .characters
        .iter()
        .map(|c| format!("character_{:03}", c.index))
        .collect();
    let garment_names: Vec<Vec<String>> = plan
        .characters
        .iter()
        .zip(dressing)
        .map(|(c, garments)| {
            garments
                .iter()
                .map(|g| format!("character_{:03}/{}", c.index, g.garment.name))
                .collect()
        })
        .collect();
    let mut scene = AnimatedScene {
        bodies: Vec::new(),
        meshes: Vec::new(),
        frame_time,
    };
    for (ci, c) in plan.characters.iter().enumerate() {
        let shaped = &assets.bodies[c.shape];
        scene.bodies.push(SkinnedBody {
            name: &names[ci],
            positions: shaped.mesh_rest(MeshId::Body),
            normals: &shaped.body_rest_normals,
            triangles: &record.visible_triangles[ci],
            joints: &joints,
            weights: &weights,
            skeleton: &shaped.skeleton,
            placement: Vec3::from_array(c.placement),
            poses: &record.poses[ci],
            colour: SKIN,
        });
        for (gi, g) in dressing[ci].iter().enumerate() {
            scene.meshes.push(AnimatedMesh {
                name: &garment_names[ci][gi],
                triangles: &g.garment.triangles,
                positions: &record.garment_positions[ci][gi],
                normals: &record.garment_normals[ci][gi],
                colour: garment_colour(&outfits, c, gi),
            });
        }
    }
    deepcloth::io::animated_scene_glb(&scene)
}

/// Bytes the scene of `plan` will take over `frames` frames, before running it.
pub fn estimated_glb_bytes(
    model: &BodyModel,
    plan: &CrowdPlan,
    assets: &CrowdAssets,
    dressing: &Dressing,
    frames: usize,
) -> usize {
    use deepcloth::io::{animated_mesh_bytes, skinned_body_bytes};
    let body = model.mesh(MeshId::Body);
    // All body triangles: the skin the outfits hide is only known once the crowd runs.
    plan.characters
        .iter()
        .zip(dressing)
        .map(|(c, garments)| {
            let bones = assets.bodies[c.shape].skeleton.len();
            skinned_body_bytes(body.row_count as usize, body.triangles.len(), bones, frames)
                + garments
                    .iter()
                    .map(|p| animated_mesh_bytes(p.rest.len(), p.garment.triangles.len(), frames))
                    .sum::<usize>()
        })
        .sum()
}

/// A contact sheet: one tile a recorded body frame, the whole crowd seen from the front-left
/// and above (orthographic), skin under its garments hidden.
pub fn crowd_sheet(
    model: &BodyModel,
    plan: &CrowdPlan,
    dressing: &Dressing,
    record: &CrowdRecord,
) -> Canvas {
    let outfits = deepcloth::assets::outfit_names();
    let view_rot = Quat::from_rotation_x(0.35) * Quat::from_rotation_y(-0.45);
    let eye = |p: Vec3| view_rot * p;
    // Frame the crowd: the bounding box of every recorded body.
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for bodies in &record.body_positions {
        for b in bodies {
            for p in b.iter().step_by(50) {
                lo = lo.min(eye(*p));
                hi = hi.max(eye(*p));
            }
        }
    }
    let extent = (hi - lo).max(Vec3::splat(0.5));
    let (tw, th) = (480usize, 360usize);
    let scale = (tw as f32 / extent.x).min(th as f32 / extent.y) * 0.85;
    let view = OrthoView {
        centre: (lo + hi) * 0.5,
        scale,
    };
    let mut sheet = Vec::new();
    for (k, bodies) in record.body_positions.iter().enumerate() {
        let frame = record.body_frames[k];
        let mut tile = Canvas::new(tw, th, SHEET_BACKGROUND);
        for (ci, c) in plan.characters.iter().enumerate() {
            let skin: Vec<Vec3> = bodies[ci].iter().map(|p| eye(*p)).collect();
            if !skin.is_empty() {
                let tris = &record.visible_triangles[ci];
                let tris = if tris.is_empty() {
                    &model.mesh(MeshId::Body).triangles
                } else {
                    &**tris
                };
                tile.draw_mesh(&view, &skin, tris, SKIN.map(|x| (x * 255.0) as u8));
            }
            for (gi, g) in dressing[ci].iter().enumerate() {
                let Some(pos) = record.garment_positions[ci][gi].get(frame) else {
                    continue;
                };
                let pos: Vec<Vec3> = pos.iter().map(|p| eye(*p)).collect();
                let col = garment_colour(&outfits, c, gi).map(|x| (x * 255.0) as u8);
                tile.draw_mesh(&view, &pos, &g.garment.triangles, col);
            }
        }
        sheet.push(tile);
    }
    Canvas::sheet(&sheet, 3)
}
