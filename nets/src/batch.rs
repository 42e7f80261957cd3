//! Map tensors (the core's planar images) to burn tensors and back.

use crate::error::{NetError, Result};
use burn::prelude::*;
use deepcloth::garment::MapTensor;

/// Stacks maps of one resolution and channel count into a batch.
///
/// # Shapes
/// - output: `[maps.len(), channels, res, res]`
pub fn stack(maps: &[&MapTensor], device: &Device) -> Result<Tensor<4>> {
    let first = maps
        .first()
        .ok_or_else(|| NetError::Input("an empty batch".into()))?;
    let (res, channels) = (first.res, first.channels);
    let mut data = Vec::with_capacity(maps.len() * channels * res * res);
    for m in maps {
        if m.res != res || m.channels != channels || m.data.len() != channels * res * res {
            return Err(NetError::Input(format!(
                "a {}-channel {}² map in a batch of {channels}-channel {res}² maps",
                m.channels, m.res
            )));
        }
        if let Some(i) = m.data.iter().position(|x| !x.is_finite()) {
            return Err(NetError::Input(format!("map value {i} is not finite")));
        }
        data.extend_from_slice(&m.data);
    }
    Ok(Tensor::from_data(
        TensorData::new(data, [maps.len(), channels, res, res]),
        device,
    ))
}

/// Stacks single-channel planes (loss regions) into `[n, 1, res, res]`.
pub fn stack_planes(planes: &[Vec<f32>], res: usize, device: &Device) -> Result<Tensor<4>> {
    let refs: Vec<&[f32]> = planes.iter().map(Vec::as_slice).collect();
    stack_channels(&refs, 1, res, device)
}

/// Stacks planar `[channels, res, res]` images into `[n, channels, res, res]`, refusing a
/// wrong size or a value that is not finite.
pub fn stack_channels(
    images: &[&[f32]],
    channels: usize,
    res: usize,
    device: &Device,
) -> Result<Tensor<4>> {
    let size = channels * res * res;
    let mut data = Vec::with_capacity(images.len() * size);
    for p in images {
        if p.len() != size {
            return Err(NetError::Input(format!(
                "an image of {} values in a batch of {channels}-channel {res}² images",
                p.len()
            )));
        }
        if let Some(i) = p.iter().position(|x| !x.is_finite()) {
            return Err(NetError::Input(format!("image value {i} is not finite")));
        }
        data.extend_from_slice(p);
    }
    Ok(Tensor::from_data(
        TensorData::new(data, [images.len(), channels, res, res]),
        device,
    ))
}

/// Splits a batch back into maps.
///
/// # Shapes
/// - batch: `[n, channels, res, res]` with square maps
pub fn unstack(batch: Tensor<4>) -> Result<Vec<MapTensor>> {
    let [n, channels, h, w] = batch.dims();
    if h != w {
        return Err(NetError::Input(format!("a {h}x{w} batch is not square")));
    }
    let data: Vec<f32> = batch
        .into_data()
        .try_into_vec()
        .map_err(|e| NetError::Input(format!("reading a batch back: {e:?}")))?;
    let per = channels * h * w;
    data.chunks(per)
        .take(n)
        .map(|c| MapTensor::new(h, channels, c.to_vec()).map_err(NetError::from))
        .collect()
}

/// Reads a `[n, k]` matrix back as rows.
pub fn rows(t: Tensor<2>) -> Result<Vec<Vec<f32>>> {
    let [_, k] = t.dims();
    let data: Vec<f32> = t
        .into_data()
        .try_into_vec()
        .map_err(|e| NetError::Input(format!("reading a matrix back: {e:?}")))?;
    Ok(data.chunks(k.max(1)).map(<[f32]>::to_vec).collect())
}

/// Rows to a `[n, k]` matrix.
pub fn matrix(rows: &[Vec<f32>], device: &Device) -> Result<Tensor<2>> {
    let k = rows.first().map(Vec::len).unwrap_or(0);
    if rows.is_empty() || k == 0 || rows.iter().any(|r| r.len() != k) {
        return Err(NetError::Input("rows of unequal or zero length".into()));
    }
    if rows.iter().flatten().any(|x| !x.is_finite()) {
        return Err(NetError::Input("a latent value is not finite".into()));
    }
    let data: Vec<f32> = rows.iter().flatten().copied().collect();
    Ok(Tensor::from_data(
        TensorData::new(data, [rows.len(), k]),
        device,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stack_and_unstack_round_trip_and_refuse_bad_input() {
        let device = Device::flex();
        let a = MapTensor::new(2, 2, (0..8).map(|x| x as f32).collect()).unwrap();
        let b = MapTensor::new(2, 2, (8..16).map(|x| x as f32).collect()).unwrap();
        let t = stack(&[&a, &b], &device).unwrap();
        assert_eq!(t.dims(), [2, 2, 2, 2]);
        assert_eq!(unstack(t).unwrap(), vec![a.clone(), b]);
        let c = MapTensor::new(2, 1, vec![0.0; 4]).unwrap();
        assert!(stack(&[&a, &c], &device).is_err());
        let nan = MapTensor::new(2, 2, vec![f32::NAN; 8]).unwrap();
        assert!(stack(&[&nan], &device).is_err());
        assert!(stack(&[], &device).is_err());
        let m = matrix(&[vec![1.0, 2.0], vec![3.0, 4.0]], &device).unwrap();
        assert_eq!(rows(m).unwrap(), vec![vec![1.0, 2.0], vec![3.0, 4.0]]);
        assert!(matrix(&[vec![1.0], vec![1.0, 2.0]], &device).is_err());
    }
}
