//! Files for garment maps (`.dcmap`) and correspondences (`.dccorr`), written atomically.
//!
//! Both are little-endian: a 6-byte magic, a u16 format version, a kind byte, then the payload.
//! A rest map (kind 0) holds R, then R² f32 distances, R² f32 T(mask) values and R² mask bytes;
//! a posed map (kind 1) holds R, then 3R² f32 shifts (x, y, z interleaved) and R² mask bytes.
//! A garment with an inner layer writes kinds 3 and 4 instead, the same followed by the inner
//! layer (R² distances, or 3R² shifts). A correspondence file holds a u32 count, then per
//! vertex: triangle u32, barycentrics 3×f32, distance f32, uv 2×f32, flags u8 (bit 0
//! projected, bit 1 off-chart, bit 2 inner layer).

use crate::error::Place;
use crate::garment::PositionMap;
use crate::garment::{Correspondence, CorrespondencePath, GarmentUvMap, PosedShiftMap};
use crate::io::ByteReader;
use crate::{Error, Result};
use glam::{Vec2, Vec3};
use std::path::Path;

const MAP_MAGIC: &[u8; 6] = b"DCMAP\0";
const CORR_MAGIC: &[u8; 6] = b"DCCOR\0";
const VERSION: u16 = 1;

/// Kinds of the layered rest and posed maps: the single-layer kind plus this.
const LAYERED: u8 = 3;

/// Reads the header of a map or correspondence file and checks its kind byte.
fn open<'a>(bytes: &'a [u8], path: &'a Path, magic: &[u8; 6], kind: u8) -> Result<ByteReader<'a>> {
    let (c, layered) = open_layered(bytes, path, magic, kind, false)?;
    debug_assert!(!layered);
    Ok(c)
}

/// [`open`] for a kind that may come layered: the reader and whether it does.
fn open_layered<'a>(
    bytes: &'a [u8],
    path: &'a Path,
    magic: &[u8; 6],
    kind: u8,
    may_be_layered: bool,
) -> Result<(ByteReader<'a>, bool)> {
    let mut c = ByteReader::new(bytes, path);
    c.header(magic, VERSION, "deepcloth map or correspondence file")?;
    let k = c.u8()?;
    match k {
        _ if k == kind => Ok((c, false)),
        _ if may_be_layered && k == kind + LAYERED => Ok((c, true)),
        _ => Err(Error::parse(
            path,
            Place::Whole,
            format!("map kind {k}, expected {kind}"),
        )),
    }
}

/// A map resolution, refused when implausible.
fn res(c: &mut ByteReader<'_>) -> Result<usize> {
    let r = c.u32()? as usize;
    if !(1..=4096).contains(&r) {
        return Err(c.error(format!("resolution {r} is implausible")));
    }
    Ok(r)
}

fn header(out: &mut Vec<u8>, magic: &[u8; 6], kind: u8) {
    out.extend_from_slice(magic);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.push(kind);
}

/// Writes a rest map.
pub fn write_rest_map(path: &Path, m: &GarmentUvMap) -> Result<()> {
    let mut out = Vec::new();
    let layered = m.inner_distance.is_some() as u8 * LAYERED;
    header(&mut out, MAP_MAGIC, layered);
    out.extend_from_slice(&(m.res as u32).to_le_bytes());
    m.distance
        .iter()
        .chain(&m.t_mask)
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    out.extend(m.mask.iter().map(|&b| b as u8));
    m.inner_distance
        .iter()
        .flatten()
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    crate::io::write_atomic(path, &out)
}

/// Reads a rest map.
pub fn read_rest_map(path: &Path) -> Result<GarmentUvMap> {
    let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (mut c, layered) = open_layered(&b, path, MAP_MAGIC, 0, true)?;
    let res = res(&mut c)?;
    let n = res * res;
    let distance = (0..n).map(|_| c.f32()).collect::<Result<Vec<_>>>()?;
    let t_mask = (0..n).map(|_| c.f32()).collect::<Result<Vec<_>>>()?;
    let mask = c.take(n)?.iter().map(|&x| x != 0).collect();
    let inner_distance = layered
        .then(|| (0..n).map(|_| c.f32()).collect::<Result<Vec<_>>>())
        .transpose()?;
    Ok(GarmentUvMap {
        res,
        distance,
        mask,
        t_mask,
        inner_distance,
    })
}

/// Writes a posed map.
pub fn write_posed_map(path: &Path, m: &PosedShiftMap) -> Result<()> {
    let mut out = Vec::new();
    header(
        &mut out,
        MAP_MAGIC,
        1 + m.inner_shift.is_some() as u8 * LAYERED,
    );
    out.extend_from_slice(&(m.res as u32).to_le_bytes());
    let floats = |out: &mut Vec<u8>, v: &[Vec3]| {
        v.iter()
            .flat_map(|v| v.to_array())
            .for_each(|x| out.extend_from_slice(&x.to_le_bytes()))
    };
    floats(&mut out, &m.shift);
    out.extend(m.mask.iter().map(|&b| b as u8));
    if let Some(inner) = &m.inner_shift {
        floats(&mut out, inner);
    }
    crate::io::write_atomic(path, &out)
}

/// Reads a posed map.
pub fn read_posed_map(path: &Path) -> Result<PosedShiftMap> {
    let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (mut c, layered) = open_layered(&b, path, MAP_MAGIC, 1, true)?;
    let res = res(&mut c)?;
    let n = res * res;
    let vectors = |c: &mut ByteReader<'_>| {
        (0..n)
            .map(|_| Ok(Vec3::new(c.f32()?, c.f32()?, c.f32()?)))
            .collect::<Result<Vec<_>>>()
    };
    let shift = vectors(&mut c)?;
    let mask = c.take(n)?.iter().map(|&x| x != 0).collect();
    let inner_shift = if layered {
        Some(vectors(&mut c)?)
    } else {
        None
    };
    Ok(PosedShiftMap {
        res,
        shift,
        mask,
        inner_shift,
    })
}

/// Writes a skirt's position map (kind 2: R, 3R² f32 positions, R² f32 T(mask), R² mask bytes).
pub fn write_position_map(path: &Path, m: &PositionMap) -> Result<()> {
    let mut out = Vec::new();
    header(&mut out, MAP_MAGIC, 2);
    out.extend_from_slice(&(m.res as u32).to_le_bytes());
    m.positions
        .iter()
        .flat_map(|v| v.to_array())
        .chain(m.t_mask.iter().copied())
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    out.extend(m.mask.iter().map(|&b| b as u8));
    crate::io::write_atomic(path, &out)
}

/// Reads a skirt's position map.
pub fn read_position_map(path: &Path) -> Result<PositionMap> {
    let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut c = open(&b, path, MAP_MAGIC, 2)?;
    let res = res(&mut c)?;
    let n = res * res;
    let positions = (0..n)
        .map(|_| Ok(Vec3::new(c.f32()?, c.f32()?, c.f32()?)))
        .collect::<Result<Vec<_>>>()?;
    let t_mask = (0..n).map(|_| c.f32()).collect::<Result<Vec<_>>>()?;
    let mask = c.take(n)?.iter().map(|&x| x != 0).collect();
    Ok(PositionMap {
        res,
        positions,
        mask,
        t_mask,
    })
}

/// One correspondence's location: u32 body triangle, 3 f32 barycentrics, f32 distance, 2 f32
/// square UV (shared by the correspondence and dataset garment files).
pub(crate) fn encode_correspondence(out: &mut Vec<u8>, c: &Correspondence) {
    out.extend_from_slice(&c.triangle.to_le_bytes());
    for x in c
        .bary
        .to_array()
        .into_iter()
        .chain([c.distance])
        .chain(c.uv.to_array())
    {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

/// Writes correspondences.
pub fn write_correspondences(path: &Path, corrs: &[Correspondence]) -> Result<()> {
    let mut out = Vec::new();
    header(&mut out, CORR_MAGIC, 0);
    out.extend_from_slice(&(corrs.len() as u32).to_le_bytes());
    for c in corrs {
        encode_correspondence(&mut out, c);
        out.push(
            (c.path == CorrespondencePath::Projected) as u8
                | ((c.off_chart as u8) << 1)
                | ((c.inner_layer as u8) << 2),
        );
    }
    crate::io::write_atomic(path, &out)
}

/// Reads correspondences; `triangles` bounds the triangle indices.
pub fn read_correspondences(path: &Path, triangles: usize) -> Result<Vec<Correspondence>> {
    let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut c = open(&b, path, CORR_MAGIC, 0)?;
    let n = c.u32()? as usize;
    if n > b.len() {
        return Err(Error::parse(
            path,
            Place::Whole,
            "count larger than the file",
        ));
    }
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let triangle = c.u32()?;
        if triangle as usize >= triangles {
            return Err(Error::parse(
                path,
                Place::Entry(format!("vertex {i}")),
                format!("triangle {triangle} is past the body's {triangles}"),
            ));
        }
        let bary = Vec3::new(c.f32()?, c.f32()?, c.f32()?);
        let distance = c.f32()?;
        let uv = Vec2::new(c.f32()?, c.f32()?);
        let flags = c.u8()?;
        let path_kind = if flags & 1 != 0 {
            CorrespondencePath::Projected
        } else {
            CorrespondencePath::ClosestPoint
        };
        out.push(Correspondence {
            triangle,
            bary,
            distance,
            uv,
            path: path_kind,
            off_chart: flags & 2 != 0,
            inner_layer: flags & 4 != 0,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layered_posed_maps_round_trip_and_single_layer_ones_stay_single() {
        let dir = std::env::temp_dir().join(format!("dc-map-io-{}", std::process::id()));
        let path = dir.join("p.dcmap");
        let shift: Vec<Vec3> = (0..4).map(|i| Vec3::splat(i as f32 * 0.01)).collect();
        let mut m = PosedShiftMap {
            res: 2,
            shift: shift.clone(),
            mask: vec![true, false, true, true],
            inner_shift: Some(shift.iter().map(|s| *s * 0.5).collect()),
        };
        write_posed_map(&path, &m).unwrap();
        assert_eq!(read_posed_map(&path).unwrap(), m);
        m.inner_shift = None;
        write_posed_map(&path, &m).unwrap();
        assert_eq!(read_posed_map(&path).unwrap(), m);
        assert!(
            read_rest_map(&path).is_err(),
            "a posed map is not a rest map"
        );
        std::fs::remove_dir_all(dir).ok();
    }
}
