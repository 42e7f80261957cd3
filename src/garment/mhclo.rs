//! MakeHuman `.mhclo` proxy bindings: each garment vertex is a barycentric combination of three
//! base-mesh vertices plus an offset scaled by reference distances of the current body, so the
//! garment follows any body shape (MakeHuman `proxy.py`, `getCoords`).

use crate::error::Place;
use crate::{Error, Result};
use glam::Vec3;
use std::path::{Path, PathBuf};

/// One garment vertex's binding.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Binding {
    /// hm08 vertex numbers.
    pub verts: [u32; 3],
    /// Barycentric weights.
    pub weights: [f32; 3],
    /// Offset in reference-scaled units, per axis.
    pub offset: Vec3,
}

/// A reference distance: `|V[a][axis] - V[b][axis]| / length` is the scale on that axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleRef {
    /// First hm08 vertex.
    pub a: u32,
    /// Second hm08 vertex.
    pub b: u32,
    /// The distance on the authoring body, hm08 units (decimetres).
    pub length: f32,
}

/// A parsed `.mhclo` file.
#[derive(Debug, Clone, PartialEq)]
pub struct Mhclo {
    /// The file.
    pub path: PathBuf,
    /// `name`.
    pub name: String,
    /// `obj_file`, relative to the `.mhclo`.
    pub obj_file: String,
    /// `x_scale`, `y_scale`, `z_scale`.
    pub scales: [ScaleRef; 3],
    /// One binding a garment vertex, in OBJ vertex order.
    pub bindings: Vec<Binding>,
    /// `delete_verts`: hm08 vertices hidden under the garment.
    pub delete_verts: Vec<u32>,
    /// The 1-based line of each binding, for error messages.
    pub binding_lines: Vec<usize>,
}

impl Mhclo {
    /// Reads a `.mhclo` file.
    pub fn read(path: &Path) -> Result<Mhclo> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses `.mhclo` text; `path` names the source in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Mhclo> {
        let err = |l: usize, m: String| Error::parse(path, Place::Line(l), m);
        let mut name = String::new();
        let mut obj_file = String::new();
        let mut scales: [Option<ScaleRef>; 3] = [None; 3];
        let mut bindings = Vec::new();
        let mut binding_lines = Vec::new();
        let mut delete_verts = Vec::new();
        #[derive(PartialEq)]
        enum Section {
            Header,
            Verts,
            Delete,
        }
        let mut section = Section::Header;
        for (i, raw) in text.lines().enumerate() {
            let no = i + 1;
            let line = raw.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let words: Vec<&str> = line.split_whitespace().collect();
            let num = |s: &str| -> Result<f32> {
                s.parse::<f32>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| err(no, format!("`{s}` is not a number")))
            };
            let idx = |s: &str| -> Result<u32> {
                s.parse::<u32>()
                    .map_err(|_| err(no, format!("`{s}` is not a vertex number")))
            };
            match words[0] {
                "verts" => {
                    section = Section::Verts;
                    continue;
                }
                "delete_verts" => {
                    section = Section::Delete;
                    continue;
                }
                "name" if section == Section::Header => name = words[1..].join(" "),
                "obj_file" => obj_file = words[1..].join(" "),
                k @ ("x_scale" | "y_scale" | "z_scale") => {
                    if words.len() != 4 {
                        return Err(err(no, format!("`{k}` needs two vertices and a length")));
                    }
                    let s = ScaleRef {
                        a: idx(words[1])?,
                        b: idx(words[2])?,
                        length: num(words[3])?,
                    };
                    if s.length <= 0.0 {
                        return Err(err(no, format!("`{k}` length must be positive")));
                    }
                    scales[(k.as_bytes()[0] - b'x') as usize] = Some(s);
                }
                _ if section == Section::Verts => {
                    let b = match words.len() {
                        1 => Binding {
                            verts: [idx(words[0])?; 3],
                            weights: [1.0, 0.0, 0.0],
                            offset: Vec3::ZERO,
                        },
                        9 => Binding {
                            verts: [idx(words[0])?, idx(words[1])?, idx(words[2])?],
                            weights: [num(words[3])?, num(words[4])?, num(words[5])?],
                            offset: Vec3::new(num(words[6])?, num(words[7])?, num(words[8])?),
                        },
                        n => {
                            return Err(err(
                                no,
                                format!("a binding has 1 or 9 fields, this line has {n}"),
                            ));
                        }
                    };
                    bindings.push(b);
                    binding_lines.push(no);
                }
                _ if section == Section::Delete => {
                    // Lists of vertex numbers and `a - b` ranges.
                    let mut k = 0;
                    while k < words.len() {
                        let a = idx(words[k])?;
                        if words.get(k + 1) == Some(&"-") {
                            let b = idx(words
                                .get(k + 2)
                                .ok_or_else(|| err(no, "range without an end".into()))?)?;
                            if b < a {
                                return Err(err(no, format!("range {a} - {b} runs backwards")));
                            }
                            delete_verts.extend(a..=b);
                            k += 3;
                        } else {
                            delete_verts.push(a);
                            k += 1;
                        }
                    }
                }
                _ => {} // uuid, tags, material, z_depth, max_pole...
            }
        }
        let [Some(x), Some(y), Some(z)] = scales else {
            return Err(Error::parse(
                path,
                Place::Whole,
                "missing x_scale, y_scale or z_scale",
            ));
        };
        if bindings.is_empty() {
            return Err(Error::parse(
                path,
                Place::Whole,
                "no `verts` section with bindings",
            ));
        }
        if obj_file.is_empty() {
            return Err(Error::parse(path, Place::Whole, "no `obj_file`"));
        }
        Ok(Mhclo {
            path: path.to_path_buf(),
            name,
            obj_file,
            scales: [x, y, z],
            bindings,
            delete_verts,
            binding_lines,
        })
    }

    /// Garment vertices on a body whose hm08 vertex `v` is at `vertex(v)` (metres): MakeHuman's
    /// fit, `sum(w_i V_i) + offset * scale`, with the scale measured on this body.
    pub fn fit(&self, vertex: impl Fn(u32) -> Vec3) -> Vec<Vec3> {
        let s = self.scale(&vertex);
        self.bindings
            .iter()
            .map(|b| {
                let base: Vec3 = (0..3).map(|k| vertex(b.verts[k]) * b.weights[k]).sum();
                base + b.offset * s
            })
            .collect()
    }

    /// Per-axis scale in metres per offset unit on the body `vertex` describes.
    pub fn scale(&self, vertex: &impl Fn(u32) -> Vec3) -> Vec3 {
        let axis = |k: usize| {
            let s = self.scales[k];
            (vertex(s.a)[k] - vertex(s.b)[k]).abs() / s.length
        };
        Vec3::new(axis(0), axis(1), axis(2))
    }

    /// Every hm08 vertex the file refers to, with the line that does.
    pub fn referenced_vertices(&self) -> impl Iterator<Item = (u32, usize)> + '_ {
        self.bindings
            .iter()
            .zip(&self.binding_lines)
            .flat_map(|(b, l)| b.verts.iter().map(move |v| (*v, *l)))
            .chain(self.scales.iter().flat_map(|s| [(s.a, 0), (s.b, 0)]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name t\nobj_file t.obj\nx_scale 0 1 2.0\ny_scale 0 2 1.0\nz_scale 0 3 4.0\nverts 0\n\
                        1 2 3 0.5 0.25 0.25 1.0 -2.0 0.5\n2\ndelete_verts\n4 - 6 9\n";

    #[test]
    fn parses_and_fits() {
        let m = Mhclo::parse(TEXT, Path::new("t.mhclo")).unwrap();
        assert_eq!(m.bindings.len(), 2);
        assert_eq!(m.delete_verts, vec![4, 5, 6, 9]);
        let v = |i: u32| {
            [
                Vec3::ZERO,
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
                Vec3::new(0.0, 0.0, 8.0),
            ][i as usize]
        };
        // scale = (1/2, 2/1, 8/4)
        let g = m.fit(v);
        let base = v(1) * 0.5 + v(2) * 0.25 + v(3) * 0.25;
        assert!((g[0] - (base + Vec3::new(0.5, -4.0, 1.0))).length() < 1e-6);
        assert_eq!(g[1], v(2));
    }

    #[test]
    fn malformed_lines_name_the_line() {
        for (bad, line) in [
            (TEXT.replace("1 2 3 0.5", "1 2 0.5"), 7),
            (TEXT.replace("0.25 1.0", "0.25 x"), 7),
            (TEXT.replace("4 - 6", "6 - 4"), 10),
            (TEXT.replace("x_scale 0 1 2.0", "x_scale 0 1 -2.0"), 3),
        ] {
            match Mhclo::parse(&bad, Path::new("bad.mhclo")) {
                Err(Error::Parse { place, .. }) => assert_eq!(place, Place::Line(line), "{bad}"),
                other => panic!("{other:?}"),
            }
        }
        assert!(
            Mhclo::parse("verts 0\n1\n", Path::new("x")).is_err(),
            "missing scales"
        );
    }
}
