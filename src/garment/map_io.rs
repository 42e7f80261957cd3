//! Files for garment maps (`.dcmap`) and correspondences (`.dccorr`), written atomically.
//!
//! Both are little-endian: a 6-byte magic, a u16 format version, then the payload. A rest map
//! holds R, then R² f32 distances, R² f32 T(mask) values and R² mask bytes; a posed map holds
//! R, then 3R² f32 shifts (x, y, z interleaved) and R² mask bytes. A correspondence file holds
//! a u32 count, then per vertex: triangle u32, barycentrics 3×f32, distance f32, uv 2×f32,
//! flags u8 (bit 0 projected, bit 1 off-chart).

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

/// Reads the header of a map or correspondence file and checks its kind byte.
fn open<'a>(bytes: &'a [u8], path: &'a Path, magic: &[u8; 6], kind: u8) -> Result<ByteReader<'a>> {
    let mut c = ByteReader::new(bytes, path);
    c.header(magic, VERSION, "deepcloth map or correspondence file")?;
    let k = c.u8()?;
    if k != kind {
        return Err(Error::parse(
            path,
            Place::Whole,
            format!("map kind {k}, expected {kind}"),
        ));
    }
    Ok(c)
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
    header(&mut out, MAP_MAGIC, 0);
    out.extend_from_slice(&(m.res as u32).to_le_bytes());
    m.distance
        .iter()
        .chain(&m.t_mask)
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    out.extend(m.mask.iter().map(|&b| b as u8));
    crate::io::write_atomic(path, &out)
}

/// Reads a rest map.
pub fn read_rest_map(path: &Path) -> Result<GarmentUvMap> {
    let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut c = open(&b, path, MAP_MAGIC, 0)?;
    let res = res(&mut c)?;
    let n = res * res;
    let distance = (0..n).map(|_| c.f32()).collect::<Result<Vec<_>>>()?;
    let t_mask = (0..n).map(|_| c.f32()).collect::<Result<Vec<_>>>()?;
    let mask = c.take(n)?.iter().map(|&x| x != 0).collect();
    Ok(GarmentUvMap {
        res,
        distance,
        mask,
        t_mask,
    })
}

/// Writes a posed map.
pub fn write_posed_map(path: &Path, m: &PosedShiftMap) -> Result<()> {
    let mut out = Vec::new();
    header(&mut out, MAP_MAGIC, 1);
    out.extend_from_slice(&(m.res as u32).to_le_bytes());
    m.shift
        .iter()
        .flat_map(|v| v.to_array())
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    out.extend(m.mask.iter().map(|&b| b as u8));
    crate::io::write_atomic(path, &out)
}

/// Reads a posed map.
pub fn read_posed_map(path: &Path) -> Result<PosedShiftMap> {
    let b = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let mut c = open(&b, path, MAP_MAGIC, 1)?;
    let res = res(&mut c)?;
    let n = res * res;
    let shift = (0..n)
        .map(|_| Ok(Vec3::new(c.f32()?, c.f32()?, c.f32()?)))
        .collect::<Result<Vec<_>>>()?;
    let mask = c.take(n)?.iter().map(|&x| x != 0).collect();
    Ok(PosedShiftMap { res, shift, mask })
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
        out.push((c.path == CorrespondencePath::Projected) as u8 | ((c.off_chart as u8) << 1));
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
        });
    }
    Ok(out)
}
