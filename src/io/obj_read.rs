//! A Wavefront OBJ reader that keeps the file's global vertex numbering and its groups.
//!
//! tobj re-indexes vertices per group, but MakeHuman's targets, weights and `.mhclo` bindings
//! address hm08 by its global vertex numbers, so this reader keeps them (and reports errors by
//! line, which tobj does not).

use crate::error::Place;
use crate::{Error, Result};
use glam::{Vec2, Vec3};
use std::path::Path;

/// One polygon: position and texture-coordinate indices (0-based), and its group.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjFace {
    /// Position indices, one per corner.
    pub positions: Vec<u32>,
    /// Texture-coordinate indices, one per corner, when the file gives them.
    pub uvs: Option<Vec<u32>>,
    /// Index into [`ObjData::groups`].
    pub group: usize,
}

/// The content of an OBJ file.
#[derive(Debug, Clone, Default)]
pub struct ObjData {
    /// `v` lines.
    pub positions: Vec<Vec3>,
    /// `vt` lines.
    pub uvs: Vec<Vec2>,
    /// `f` lines.
    pub faces: Vec<ObjFace>,
    /// Group (`g` or `o`) names; faces before any group are in group 0, "default".
    pub groups: Vec<String>,
}

impl ObjData {
    /// Indices of the groups whose name is `name`.
    pub fn faces_of_group<'a>(&'a self, name: &str) -> impl Iterator<Item = &'a ObjFace> + 'a {
        let ids: Vec<usize> = (0..self.groups.len())
            .filter(|&g| self.groups[g] == name)
            .collect();
        self.faces.iter().filter(move |f| ids.contains(&f.group))
    }
}

/// Reads an OBJ file.
pub fn read_obj(path: &Path) -> Result<ObjData> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    read_obj_str(&text, path)
}

/// Parses OBJ text; `path` only names the source in errors.
pub fn read_obj_str(text: &str, path: &Path) -> Result<ObjData> {
    let mut obj = ObjData {
        groups: vec!["default".into()],
        ..Default::default()
    };
    let mut group = 0usize;
    let err = |line: usize, msg: String| Error::parse(path, Place::Line(line), msg);
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut it = line.split_whitespace();
        let Some(tag) = it.next() else { continue };
        match tag {
            "v" => {
                let v = parse_floats::<3>(&mut it)
                    .ok_or_else(|| err(line_no, format!("expected `v x y z`, got `{line}`")))?;
                obj.positions.push(Vec3::from_array(v));
            }
            "vt" => {
                let v = parse_floats::<2>(&mut it)
                    .ok_or_else(|| err(line_no, format!("expected `vt u v`, got `{line}`")))?;
                obj.uvs.push(Vec2::from_array(v));
            }
            "g" | "o" => {
                let name = it.collect::<Vec<_>>().join(" ");
                group = obj.groups.len();
                obj.groups.push(name);
            }
            "f" => {
                let mut positions = Vec::new();
                let mut uvs = Vec::new();
                for corner in it {
                    let mut parts = corner.split('/');
                    let p = parse_index(parts.next(), obj.positions.len())
                        .ok_or_else(|| err(line_no, format!("bad vertex index in `{corner}`")))?;
                    positions.push(p);
                    if let Some(t) = parts.next().filter(|t| !t.is_empty()) {
                        let t = parse_index(Some(t), obj.uvs.len()).ok_or_else(|| {
                            err(line_no, format!("bad texture index in `{corner}`"))
                        })?;
                        uvs.push(t);
                    }
                }
                if positions.len() < 3 {
                    return Err(err(line_no, "a face needs at least 3 corners".into()));
                }
                let uvs = match uvs.len() {
                    0 => None,
                    n if n == positions.len() => Some(uvs),
                    _ => {
                        return Err(err(
                            line_no,
                            "some corners have texture coordinates and some do not".into(),
                        ));
                    }
                };
                obj.faces.push(ObjFace {
                    positions,
                    uvs,
                    group,
                });
            }
            _ => {} // vn, s, usemtl, mtllib, l: not needed here
        }
    }
    Ok(obj)
}

fn parse_floats<const N: usize>(it: &mut std::str::SplitWhitespace<'_>) -> Option<[f32; N]> {
    let mut out = [0.0f32; N];
    for o in out.iter_mut() {
        *o = it.next()?.parse().ok()?;
        if !o.is_finite() {
            return None;
        }
    }
    Some(out)
}

/// OBJ indices are 1-based, negative ones count back from the end; they must already exist.
fn parse_index(s: Option<&str>, count: usize) -> Option<u32> {
    let i: i64 = s?.parse().ok()?;
    let idx = if i > 0 {
        i - 1
    } else if i < 0 {
        count as i64 + i
    } else {
        return None;
    };
    (0..count as i64).contains(&idx).then_some(idx as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_groups_and_global_indices() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n\
                    g a\nf 1/1 2/2 3/3\ng b\nf 2 4 -2\n";
        let obj = read_obj_str(text, Path::new("t.obj")).unwrap();
        assert_eq!(obj.positions.len(), 4);
        assert_eq!(obj.faces.len(), 2);
        assert_eq!(obj.faces[1].positions, vec![1, 3, 2]);
        assert_eq!(obj.faces_of_group("a").count(), 1);
        assert_eq!(obj.faces[0].uvs, Some(vec![0, 1, 2]));
    }

    #[test]
    fn malformed_lines_name_the_line() {
        for (text, line) in [
            ("v 0 0\n", 1),
            ("v 0 0 0\nv 1 0 0\nf 1 2 9\n", 3),
            ("v 0 0 0\nv 1 0 nan\n", 2),
            ("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2 3\n", 5),
            ("v 0 0 0\nf 1 1\n", 2),
        ] {
            match read_obj_str(text, Path::new("bad.obj")) {
                Err(Error::Parse { place, path, .. }) => {
                    assert_eq!(place, Place::Line(line), "{text:?}");
                    assert_eq!(path, Path::new("bad.obj"));
                }
                other => panic!("expected a parse error for {text:?}, got {other:?}"),
            }
        }
    }
}
