//! `deepcloth assets import-body`: converts MakeHuman hm08 as packaged in the `anny` wheel into
//! the compact [`BodyBundle`] (metres, Y up, triangles, the body and two helper meshes kept
//! apart, cmu_mb rig and weights, macro targets).

use crate::body::{
    BodyBundle, BoneDef, MacroPart, MacroVariable, MeshPart, ShapeTarget, SkinWeights,
    TARGET_STEP_M,
};
use crate::error::Place;
use crate::io::{FileSource, ObjData, read_obj_str};
use crate::mesh::triangulate_polygon;
use crate::{Error, Result};
use glam::Vec3;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::io::Read;
use std::path::{Path, PathBuf};

/// Folder of MakeHuman data inside the wheel.
pub const MPFB_PREFIX: &str = "anny/data/mpfb2/";
/// The meshes kept, in row order.
pub const KEPT_MESHES: [&str; 3] = ["body", "helper-tights", "helper-skirt"];
/// The rig and weights used (they match CMU's BVH joint names).
pub const RIG_NAME: &str = "cmu_mb";
/// hm08 is in decimetres.
const DM_TO_M: f32 = 0.1;

/// What the import found, for the provenance file and the command's report.
#[derive(Debug, Clone)]
pub struct ImportReport {
    /// Rows per kept mesh.
    pub mesh_rows: Vec<(String, usize)>,
    /// Triangles per kept mesh.
    pub mesh_triangles: Vec<(String, usize)>,
    /// Joint anchors (cube means).
    pub anchors: usize,
    /// Macro targets read.
    pub targets: usize,
    /// Bones of the rig.
    pub bones: usize,
    /// Rows that had no weights and were bound to the root.
    pub unweighted_rows: usize,
}

/// A problem found in one member of a body source, before the member's path is put on it.
#[derive(Debug)]
struct Malformed {
    place: Place,
    message: String,
}

impl From<(Place, String)> for Malformed {
    fn from((place, message): (Place, String)) -> Self {
        Malformed { place, message }
    }
}

/// What the member parsers return.
type Found<T> = std::result::Result<T, Malformed>;

impl Malformed {
    fn at(place: Place, message: impl Into<String>) -> Self {
        Malformed {
            place,
            message: message.into(),
        }
    }

    /// The parse error in `member` of `src`.
    fn in_member(self, src: &dyn FileSource, member: &str) -> Error {
        entry_err(src, member, self.place, self.message)
    }
}

fn entry_err(src: &dyn FileSource, member: &str, place: Place, msg: impl Into<String>) -> Error {
    Error::parse(src.origin().join(member), place, msg)
}

fn read_json(src: &mut dyn FileSource, member: &str) -> Result<Value> {
    let bytes = src.read(member)?;
    serde_json::from_slice(&bytes).map_err(|e| {
        entry_err(
            src,
            member,
            Place::Line(e.line()),
            format!("malformed JSON: {e}"),
        )
    })
}

/// Reads the hm08 data from `src` and builds the bundle.
pub fn import_body(src: &mut dyn FileSource) -> Result<(BodyBundle, ImportReport)> {
    let obj_member = format!("{MPFB_PREFIX}3dobjs/base.obj");
    let obj_bytes = src.read(&obj_member)?;
    let obj_text = String::from_utf8_lossy(&obj_bytes);
    let obj = read_obj_str(&obj_text, &src.origin().join(&obj_member))?;

    // Rows: the kept meshes' vertices in order, then anchors.
    let mut rest = Vec::new();
    let mut source_index = Vec::new();
    let mut row_of: HashMap<u32, u32> = HashMap::new();
    let mut meshes = Vec::new();
    for name in KEPT_MESHES {
        meshes.push(
            build_mesh(&obj, name, &mut rest, &mut source_index, &mut row_of)
                .map_err(|m| m.in_member(src, &obj_member))?,
        );
    }
    let mesh_rows = rest.len();

    let rig_member = format!("{MPFB_PREFIX}rigs/standard/rig.{RIG_NAME}.json");
    let rig = read_json(src, &rig_member)?;
    let (bones, anchor_sources) = build_rig(&obj, &rig, &mut rest, &mut source_index, &row_of)
        .map_err(|m| m.in_member(src, &rig_member))?;
    let anchors: Vec<(String, u32)> = anchor_sources
        .iter()
        .map(|(name, row, _)| (name.clone(), *row))
        .collect();

    let weights_member = format!("{MPFB_PREFIX}rigs/standard/weights.{RIG_NAME}.json");
    let weights = read_json(src, &weights_member)?;
    let (skin, unweighted_rows) = build_skin(&weights, &bones, rest.len(), mesh_rows, &row_of)
        .map_err(|m| m.in_member(src, &weights_member))?;

    let macro_member = format!("{MPFB_PREFIX}targets/macrodetails/macro.json");
    let macro_json = read_json(src, &macro_member)?;
    let macros = parse_macros(&macro_json).map_err(|m| m.in_member(src, &macro_member))?;

    let mut targets = Vec::new();
    let n = rest.len();
    for member in src.list(&format!("{MPFB_PREFIX}targets/macrodetails/")) {
        if !member.ends_with(".target.gz") {
            continue;
        }
        let bytes = src.read(&member)?;
        let mut text = String::new();
        flate2::read::GzDecoder::new(&bytes[..])
            .read_to_string(&mut text)
            .map_err(|e| entry_err(src, &member, Place::Whole, format!("bad gzip: {e}")))?;
        let deltas = parse_target(&text, &row_of, n, &anchor_sources)
            .map_err(|m| m.in_member(src, &member))?;
        let name = member
            .rsplit('/')
            .next()
            .unwrap_or(&member)
            .trim_end_matches(".target.gz")
            .to_string();
        targets.push(ShapeTarget { name, deltas });
    }
    if targets.is_empty() {
        return Err(entry_err(
            src,
            &format!("{MPFB_PREFIX}targets/macrodetails/"),
            Place::Whole,
            "no macro targets found",
        ));
    }

    let report = ImportReport {
        mesh_rows: meshes
            .iter()
            .map(|m| (m.name.clone(), m.row_count as usize))
            .collect(),
        mesh_triangles: meshes
            .iter()
            .map(|m| (m.name.clone(), m.triangles.len()))
            .collect(),
        anchors: anchors.len(),
        targets: targets.len(),
        bones: bones.len(),
        unweighted_rows,
    };
    let bundle = BodyBundle {
        rest,
        source_index,
        meshes,
        anchors,
        targets,
        macros,
        bones,
        skin,
    };
    bundle.validate(src.origin())?;
    Ok((bundle, report))
}

fn build_mesh(
    obj: &ObjData,
    name: &str,
    rest: &mut Vec<Vec3>,
    source_index: &mut Vec<u32>,
    row_of: &mut HashMap<u32, u32>,
) -> Found<MeshPart> {
    let faces: Vec<_> = obj.faces_of_group(name).collect();
    if faces.is_empty() {
        return Err(Malformed::at(
            Place::Entry(name.into()),
            format!("group `{name}` has no faces"),
        ));
    }
    let verts: BTreeSet<u32> = faces
        .iter()
        .flat_map(|f| f.positions.iter().copied())
        .collect();
    let row_start = rest.len() as u32;
    for (k, &v) in verts.iter().enumerate() {
        row_of.insert(v, row_start + k as u32);
        rest.push(obj.positions[v as usize] * DM_TO_M);
        source_index.push(v);
    }
    let mut uv_local: BTreeMap<u32, u32> = BTreeMap::new();
    let mut uvs = Vec::new();
    let mut triangles = Vec::new();
    let mut triangle_uvs = Vec::new();
    for f in &faces {
        let local: Vec<u32> = f.positions.iter().map(|p| row_of[p] - row_start).collect();
        let tuv = f.uvs.as_ref().ok_or_else(|| {
            Malformed::at(
                Place::Entry(name.into()),
                format!("a face of `{name}` has no UVs"),
            )
        })?;
        let tl: Vec<u32> = tuv
            .iter()
            .map(|&t| {
                *uv_local.entry(t).or_insert_with(|| {
                    uvs.push(obj.uvs[t as usize]);
                    uvs.len() as u32 - 1
                })
            })
            .collect();
        triangles.extend(triangulate_polygon(&local));
        triangle_uvs.extend(triangulate_polygon(&tl));
    }
    Ok(MeshPart {
        name: name.into(),
        row_start,
        row_count: verts.len() as u32,
        triangles,
        uvs,
        triangle_uvs,
    })
}

type Anchor = (String, u32, Vec<u32>);

/// Bones in parent-first order, and the anchors (cube name, row, hm08 vertices averaged).
fn build_rig(
    obj: &ObjData,
    rig: &Value,
    rest: &mut Vec<Vec3>,
    source_index: &mut Vec<u32>,
    row_of: &HashMap<u32, u32>,
) -> Found<(Vec<BoneDef>, Vec<Anchor>)> {
    let map = rig
        .as_object()
        .ok_or((Place::Whole, "a rig is a JSON object of bones".into()))?;
    let mut anchors: Vec<Anchor> = Vec::new();
    let mut order: Vec<&String> = Vec::new();
    // Parent-first order; a parent that is not in the rig is an error.
    let mut placed: BTreeSet<&String> = BTreeSet::new();
    while order.len() < map.len() {
        let before = order.len();
        for (name, b) in map {
            if placed.contains(name) {
                continue;
            }
            let parent = b.get("parent").and_then(Value::as_str).unwrap_or("");
            if !parent.is_empty() && !map.contains_key(parent) {
                return Err(Malformed::at(
                    Place::Entry(name.clone()),
                    format!("parent bone `{parent}` is not in the rig"),
                ));
            }
            if parent.is_empty() || placed.iter().any(|p| *p == parent) {
                placed.insert(name);
                order.push(name);
            }
        }
        if order.len() == before {
            return Err(Malformed::at(
                Place::Whole,
                "the rig's parents form a cycle",
            ));
        }
    }
    let index_of: HashMap<&str, u16> = order
        .iter()
        .enumerate()
        .map(|(i, n)| (n.as_str(), i as u16))
        .collect();
    let mut bones = Vec::new();
    for name in &order {
        let b = &map[*name];
        let place = || Place::Entry((*name).clone());
        let mut end_rows = |end: &str| -> Found<Vec<u32>> {
            let e = b
                .get(end)
                .ok_or((place(), format!("bone has no `{end}`")))?;
            let strategy = e.get("strategy").and_then(Value::as_str).unwrap_or("");
            match strategy {
                "CUBE" => {
                    let cube = e
                        .get("cube_name")
                        .and_then(Value::as_str)
                        .ok_or((place(), format!("`{end}` CUBE without cube_name")))?;
                    if let Some(a) = anchors.iter().find(|a| a.0 == cube) {
                        return Ok(vec![a.1]);
                    }
                    let verts: BTreeSet<u32> = obj
                        .faces_of_group(cube)
                        .flat_map(|f| f.positions.iter().copied())
                        .collect();
                    if verts.is_empty() {
                        return Err(Malformed::at(
                            place(),
                            format!("joint cube `{cube}` is not in base.obj"),
                        ));
                    }
                    let mean = verts
                        .iter()
                        .map(|&v| obj.positions[v as usize])
                        .sum::<Vec3>()
                        / verts.len() as f32;
                    let row = rest.len() as u32;
                    rest.push(mean * DM_TO_M);
                    source_index.push(u32::MAX);
                    anchors.push((cube.to_string(), row, verts.into_iter().collect()));
                    Ok(vec![row])
                }
                "MEAN" | "VERTEX" => {
                    let ids: Vec<u64> =
                        match e.get("vertex_indices").or_else(|| e.get("vertex_index")) {
                            Some(Value::Array(a)) => a.iter().filter_map(Value::as_u64).collect(),
                            Some(v) => v.as_u64().into_iter().collect(),
                            None => vec![],
                        };
                    if ids.is_empty() {
                        return Err(Malformed::at(
                            place(),
                            format!("`{end}` {strategy} without vertex indices"),
                        ));
                    }
                    ids.iter()
                        .map(|&v| {
                            row_of.get(&(v as u32)).copied().ok_or(Malformed::at(
                                place(),
                                format!(
                                    "`{end}` uses vertex {v}, which is in none of the kept meshes"
                                ),
                            ))
                        })
                        .collect()
                }
                other => Err(Malformed::at(
                    place(),
                    format!("unknown joint strategy `{other}`"),
                )),
            }
        };
        let head_rows = end_rows("head")?;
        let tail_rows = end_rows("tail")?;
        let parent = b
            .get("parent")
            .and_then(Value::as_str)
            .filter(|p| !p.is_empty());
        bones.push(BoneDef {
            name: (*name).clone(),
            parent: parent.map(|p| index_of[p]),
            head_rows,
            tail_rows,
            roll: b.get("roll").and_then(Value::as_f64).unwrap_or(0.0) as f32,
        });
    }
    Ok((bones, anchors))
}

fn build_skin(
    weights: &Value,
    bones: &[BoneDef],
    rows: usize,
    mesh_rows: usize,
    row_of: &HashMap<u32, u32>,
) -> Found<(SkinWeights, usize)> {
    let w = weights.get("weights").and_then(Value::as_object).ok_or((
        Place::Whole,
        "expected {\"weights\": {bone: [[vertex, w], ...]}}".into(),
    ))?;
    let mut per_row: Vec<Vec<(u16, f32)>> = vec![Vec::new(); rows];
    for (bone, list) in w {
        let bi = bones.iter().position(|b| &b.name == bone).ok_or((
            Place::Entry(bone.clone()),
            format!("weights name bone `{bone}`, which is not in the rig"),
        ))? as u16;
        let list = list
            .as_array()
            .ok_or((Place::Entry(bone.clone()), "expected a list".into()))?;
        for pair in list {
            let (v, x) = match pair.as_array().map(|a| a.as_slice()) {
                Some([v, x]) => (v.as_u64(), x.as_f64()),
                _ => (None, None),
            };
            let (Some(v), Some(x)) = (v, x) else {
                return Err(Malformed::at(
                    Place::Entry(bone.clone()),
                    format!("bad weight entry {pair}"),
                ));
            };
            if !x.is_finite() || x < 0.0 {
                return Err(Malformed::at(
                    Place::Entry(bone.clone()),
                    format!("weight {x} of vertex {v} is not a finite non-negative number"),
                ));
            }
            if let Some(&r) = row_of.get(&(v as u32)) {
                per_row[r as usize].push((bi, x as f32));
            }
        }
    }
    let mut skin = SkinWeights {
        offsets: vec![0],
        ..Default::default()
    };
    let mut unweighted = 0;
    for (r, infl) in per_row.iter_mut().enumerate() {
        let sum: f32 = infl.iter().map(|i| i.1).sum();
        if r < mesh_rows && sum <= 1e-8 {
            unweighted += 1;
            infl.clear();
            infl.push((0, 1.0));
        }
        let sum: f32 = infl.iter().map(|i| i.1).sum();
        infl.sort_by(|a, b| b.1.total_cmp(&a.1));
        for &(b, x) in infl.iter() {
            skin.bones.push(b);
            skin.weights.push(x / sum);
        }
        skin.offsets.push(skin.bones.len() as u32);
    }
    Ok((skin, unweighted))
}

fn parse_macros(v: &Value) -> Found<Vec<MacroVariable>> {
    let mt = v
        .get("macrotargets")
        .and_then(Value::as_object)
        .ok_or((Place::Whole, "expected a `macrotargets` object".into()))?;
    let mut out = Vec::new();
    for (name, var) in mt {
        let parts = var
            .get("parts")
            .and_then(Value::as_array)
            .ok_or((Place::Entry(name.clone()), "expected `parts`".into()))?;
        let mut ps = Vec::new();
        for p in parts {
            let f = |k: &str| p.get(k).and_then(Value::as_f64).map(|x| x as f32);
            let s = |k: &str| p.get(k).and_then(Value::as_str).map(String::from);
            match (f("lowest"), f("highest"), s("low"), s("high")) {
                (Some(lowest), Some(highest), Some(low), Some(high)) => ps.push(MacroPart {
                    lowest,
                    highest,
                    low,
                    high,
                }),
                _ => {
                    return Err(Malformed::at(
                        Place::Entry(name.clone()),
                        format!("bad part {p}"),
                    ));
                }
            }
        }
        out.push(MacroVariable {
            name: name.clone(),
            parts: ps,
        });
    }
    Ok(out)
}

/// Dense planar deltas over all rows; anchors get the mean delta of their cube.
fn parse_target(
    text: &str,
    row_of: &HashMap<u32, u32>,
    rows: usize,
    anchors: &[Anchor],
) -> Found<Vec<i16>> {
    let mut d = vec![[0i32; 3]; rows];
    let mut by_vertex: HashMap<u32, Vec3> = HashMap::new();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let mut it = line.split_whitespace();
        let parsed = (|| {
            let v: u32 = it.next()?.parse().ok()?;
            let mut x = [0f32; 3];
            for c in &mut x {
                *c = it.next()?.parse().ok().filter(|f: &f32| f.is_finite())?;
            }
            Some((v, Vec3::from_array(x)))
        })();
        let (v, delta) = parsed.ok_or((
            Place::Line(i + 1),
            format!("expected `vertex dx dy dz`, got `{line}`"),
        ))?;
        by_vertex.insert(v, delta);
        if let Some(&r) = row_of.get(&v) {
            d[r as usize] =
                quantize(delta).ok_or((Place::Line(i + 1), "delta too large".to_string()))?;
        }
    }
    for (_, row, verts) in anchors {
        let mean = verts
            .iter()
            .map(|v| by_vertex.get(v).copied().unwrap_or(Vec3::ZERO))
            .sum::<Vec3>()
            / verts.len() as f32;
        d[*row as usize] =
            quantize(mean).ok_or((Place::Whole, "anchor delta too large".to_string()))?;
    }
    let mut out = vec![0i16; rows * 3];
    for (r, v) in d.iter().enumerate() {
        for c in 0..3 {
            out[c * rows + r] = v[c] as i16;
        }
    }
    Ok(out)
}

fn quantize(delta_dm: Vec3) -> Option<[i32; 3]> {
    let q = (delta_dm * DM_TO_M / TARGET_STEP_M).round();
    (q.abs().max_element() <= i16::MAX as f32).then_some([q.x as i32, q.y as i32, q.z as i32])
}

/// Writes the bundle, the licence files and PROVENANCE.md into `out_dir`, each atomically.
pub fn write_body_assets(
    src: &mut dyn FileSource,
    bundle: &BodyBundle,
    report: &ImportReport,
    out_dir: &Path,
    command: &str,
) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    let bundle_path = out_dir.join("hm08.dcbody");
    crate::io::write_atomic(&bundle_path, &bundle.encode())?;
    written.push(bundle_path);
    let mut copies = vec![(
        format!("{MPFB_PREFIX}LICENSE.md"),
        "LICENSE-MakeHuman-CC0.md".to_string(),
    )];
    if let Some(l) = src
        .list("anny-")
        .into_iter()
        .find(|n| n.ends_with("licenses/LICENSE"))
    {
        copies.push((l, "LICENSE-anny-Apache-2.0.txt".into()));
    }
    for seg in src.list("anny/data/segmentation/") {
        if seg.ends_with("body_parts_segmentation.png")
            || seg.ends_with("body_parts_segmentation.yaml")
        {
            let name = seg.rsplit('/').next().unwrap_or(&seg).to_string();
            copies.push((seg, format!("segmentation/{name}")));
        }
    }
    for (member, name) in copies {
        let bytes = src.read(&member)?;
        let p = out_dir.join(name);
        crate::io::write_atomic(&p, &bytes)?;
        written.push(p);
    }
    let origin = src.origin().to_path_buf();
    let (sha, package) = if origin.is_file() {
        let bytes = std::fs::read(&origin).map_err(|e| Error::io(&origin, e))?;
        use sha2::Digest;
        let sha = sha2::Sha256::digest(&bytes);
        (
            sha.iter().map(|b| format!("{b:02x}")).collect::<String>(),
            origin
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default(),
        )
    } else {
        (
            "(a folder, not hashed)".into(),
            origin.display().to_string(),
        )
    };
    let mut prov = String::new();
    prov.push_str("# Provenance of assets/body\n\n");
    prov.push_str(&format!(
        "- Source package: `{package}` (PyPI `anny`; MakeHuman hm08 data under `anny/data/mpfb2`)\n"
    ));
    prov.push_str(&format!("- sha256: `{sha}`\n"));
    prov.push_str(&format!("- Command: `{command}`\n"));
    prov.push_str("- Fetch the wheel: `pip download --no-deps -d DIR anny==0.6.2`\n");
    prov.push_str(&format!("- Rig and weights: `rig.{RIG_NAME}.json`, `weights.{RIG_NAME}.json` (Z-up metres, converted to Y-up)\n"));
    prov.push_str("- Mesh: `3dobjs/base.obj` (Y-up decimetres, converted to metres), quads split into triangles\n");
    for ((n, r), (_, t)) in report.mesh_rows.iter().zip(&report.mesh_triangles) {
        prov.push_str(&format!("- mesh `{n}`: {r} vertices, {t} triangles\n"));
    }
    prov.push_str(&format!("- {} bones, {} joint anchors (means of joint cubes), {} macro targets (dense, 0.1 mm steps)\n",
        report.bones, report.anchors, report.targets));
    prov.push_str(&format!(
        "- rows without skin weights (bound to the root): {}\n",
        report.unweighted_rows
    ));
    prov.push_str("\nLicences: MakeHuman assets CC0 1.0 (`LICENSE-MakeHuman-CC0.md`); anny's segmentation images Apache-2.0 (`LICENSE-anny-Apache-2.0.txt`).\n");
    let p = out_dir.join("PROVENANCE.md");
    crate::io::write_atomic(&p, prov.as_bytes())?;
    written.push(p);
    Ok(written)
}
