//! OBJ export of triangle meshes.

use crate::Result;
use glam::{Vec2, Vec3};
use std::path::Path;

/// One object of an OBJ file to write.
pub struct ObjMesh<'a> {
    /// Object name.
    pub name: &'a str,
    /// Vertex positions.
    pub positions: &'a [Vec3],
    /// Vertex normals, one per position, if any.
    pub normals: Option<&'a [Vec3]>,
    /// Triangles as position indices.
    pub triangles: &'a [[u32; 3]],
    /// Texture coordinates and per-triangle UV indices, if any.
    pub uvs: Option<(&'a [Vec2], &'a [[u32; 3]])>,
}

/// Writes the objects into one OBJ file, atomically.
pub fn write_obj(path: &Path, objects: &[ObjMesh<'_>]) -> Result<()> {
    crate::io::write_atomic_with(path, |w| {
        writeln!(w, "# written by deepcloth; units are metres, Y up")?;
        let (mut v0, mut t0) = (1usize, 1usize);
        for o in objects {
            writeln!(w, "o {}", o.name)?;
            for p in o.positions {
                writeln!(w, "v {:.6} {:.6} {:.6}", p.x, p.y, p.z)?;
            }
            if let Some(ns) = o.normals {
                for n in ns {
                    writeln!(w, "vn {:.5} {:.5} {:.5}", n.x, n.y, n.z)?;
                }
            }
            if let Some((uvs, _)) = o.uvs {
                for t in uvs {
                    writeln!(w, "vt {:.6} {:.6}", t.x, t.y)?;
                }
            }
            for (i, tri) in o.triangles.iter().enumerate() {
                let [a, b, c] = tri.map(|x| x as usize + v0);
                match (o.uvs, o.normals.is_some()) {
                    (Some((_, tuv)), true) => {
                        let [ta, tb, tc] = tuv[i].map(|x| x as usize + t0);
                        writeln!(w, "f {a}/{ta}/{a} {b}/{tb}/{b} {c}/{tc}/{c}")?
                    }
                    (Some((_, tuv)), false) => {
                        let [ta, tb, tc] = tuv[i].map(|x| x as usize + t0);
                        writeln!(w, "f {a}/{ta} {b}/{tb} {c}/{tc}")?
                    }
                    (None, true) => writeln!(w, "f {a}//{a} {b}//{b} {c}//{c}")?,
                    (None, false) => writeln!(w, "f {a} {b} {c}")?,
                }
            }
            v0 += o.positions.len();
            t0 += o.uvs.map(|(u, _)| u.len()).unwrap_or(0);
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::read_obj;

    #[test]
    fn written_obj_reads_back() {
        let path = std::env::temp_dir().join(format!("dc-objw-{}.obj", std::process::id()));
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::ONE];
        let tris = [[0, 1, 2], [1, 3, 2]];
        let uv = [Vec2::ZERO, Vec2::X, Vec2::Y];
        let tuv = [[0, 1, 2], [1, 2, 0]];
        let objs = [
            ObjMesh {
                name: "a",
                positions: &p,
                normals: None,
                triangles: &tris,
                uvs: Some((&uv, &tuv)),
            },
            ObjMesh {
                name: "b",
                positions: &p,
                normals: Some(&p),
                triangles: &tris,
                uvs: None,
            },
        ];
        write_obj(&path, &objs).unwrap();
        let back = read_obj(&path).unwrap();
        assert_eq!(back.positions.len(), 8);
        assert_eq!(back.faces.len(), 4);
        assert_eq!(back.faces[2].positions, vec![4, 5, 6]);
        assert_eq!(back.faces[1].uvs, Some(vec![1, 2, 0]));
        std::fs::remove_file(path).unwrap();
    }
}
