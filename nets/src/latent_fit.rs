//! Encoding by optimisation: the encoder gives a garment's latent in one pass, and the paper
//! also reconstructs a garment "by optimization ... in the latent space" (its abstract). Here
//! the encoder's latent is the start, and Adam moves it down the run's own training loss (the
//! map inside the mask plus the encoded mask) of the decoded map against the garment's map,
//! the decoder frozen. The encoder is amortised over thousands of garments; a few dozen steps
//! on one garment close part of what it leaves.

use crate::batch::{matrix, rows, stack_planes};
use crate::error::{NetError, Result};
use crate::paramnet_train::MaskBand;
use crate::style_model::StyleModel;
use burn::prelude::*;
use deepcloth::garment::{GarmentKind, MapTensor};

/// How a latent is fitted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatentFit {
    /// Adam steps (0: the encoder's latent as it is).
    pub steps: usize,
    /// Adam's learning rate, in latent units.
    pub lr: f64,
    /// The boundary-band mask term to fit with, in place of the run's (none: the run's own
    /// loss). A narrower, heavier band spends the steps where the mask's sign is decided.
    pub band: Option<MaskBand>,
}

impl LatentFit {
    /// The fit chosen on the validation styles (BENCHMARKS.md, "Encoding by optimisation"):
    /// 100 steps at 0.05 with a band term of weight 4 and half-width 2 texels for body-UV
    /// garments, whose mask IoU it lifts from about 0.93 to 0.95 for tops; none for skirts,
    /// whose error is the decoder's (the fit moved their figures by under 0.1 mm).
    pub fn chosen(kind: GarmentKind) -> LatentFit {
        match kind {
            // No steps; the rate is what `--fit-steps` alone would run at.
            GarmentKind::Skirt => LatentFit {
                steps: 0,
                lr: 0.05,
                band: None,
            },
            _ => LatentFit {
                steps: 100,
                lr: 0.05,
                band: Some(MaskBand {
                    weight: 4.0,
                    tau: 2.0,
                }),
            },
        }
    }

    /// Checks the settings: a finite, positive rate when there are steps.
    pub fn checked(self) -> Result<Self> {
        if self.steps > 0 && !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(NetError::Input(format!(
                "a latent fit's learning rate must be finite and positive, not {}",
                self.lr
            )));
        }
        Ok(self)
    }
}

/// A garment's latent and ParamNet's loss on it before and after the fit (equal when the fit
/// made no step or would have made it worse).
#[derive(Debug, Clone, PartialEq)]
pub struct FittedLatent {
    /// The latent.
    pub z: Vec<f32>,
    /// The loss of the encoder's latent.
    pub loss_encoded: f32,
    /// The loss of the returned latent.
    pub loss_fitted: f32,
}

/// Garments fitted together: a step costs about as much for 16 as for one.
const FIT_BATCH: usize = 16;

/// The latents of `maps` (bi-distance encoded, as [`StyleModel::encode`] takes them), each
/// refined by `fit` against its own map, with what the steps bought.
pub fn fit_latents(
    model: &StyleModel,
    maps: &[&MapTensor],
    fit: LatentFit,
) -> Result<Vec<FittedLatent>> {
    let fit = fit.checked()?;
    let mut out = Vec::with_capacity(maps.len());
    for chunk in maps.chunks(FIT_BATCH) {
        out.extend(fit_batch(model, chunk, fit)?);
    }
    Ok(out)
}

fn fit_batch(model: &StyleModel, maps: &[&MapTensor], fit: LatentFit) -> Result<Vec<FittedLatent>> {
    // The maps as the encoder reads them are also what the decoded maps are fitted to.
    let target = model.input(maps)?;
    let start = rows(model.net.encode(target.clone()))?;
    let device = &model.device;
    let res = model.res();
    let regions: Vec<Vec<f32>> = maps
        .iter()
        .map(|m| crate::paramnet_train::loss_region(m, res))
        .collect();
    let region = stack_planes(&regions, res, device)?;
    let mut cfg = model.run.train.clone();
    if fit.band.is_some() {
        cfg.mask_band = fit.band;
    }
    let per_sample = |net: &crate::ParamNet, z: Tensor<2>| {
        crate::paramnet_train::per_sample_loss(&cfg, net.decode(z), &target, &region)
    };
    let before = rows(per_sample(&model.net, matrix(&start, device)?).unsqueeze_dim(1))?;
    let kept = |z: Vec<f32>, loss: f32| FittedLatent {
        z,
        loss_encoded: loss,
        loss_fitted: loss,
    };
    if fit.steps == 0 {
        return Ok(start
            .into_iter()
            .zip(&before)
            .map(|(z, b)| kept(z, b[0]))
            .collect());
    }
    // Only the latent is tracked: the frozen network's weights enter as constants.
    let mut z = matrix(&start, device)?;
    let (mut m, mut v) = (z.zeros_like(), z.zeros_like());
    let (b1, b2, eps) = (0.9f64, 0.999f64, 1e-8f64);
    for step in 1..=fit.steps {
        let zt = z.clone().autodiff().require_grad();
        let loss = per_sample(&model.net, zt.clone());
        // The samples are independent: the sum's gradient is each one's own.
        let grads = loss.sum().backward();
        let g = zt
            .grad(&grads)
            .ok_or_else(|| NetError::Input("the latent fit found no gradient".into()))?;
        m = m * b1 + g.clone() * (1.0 - b1);
        v = v * b2 + g.clone() * g * (1.0 - b2);
        let mh = m.clone() / (1.0 - b1.powi(step as i32));
        let vh = v.clone() / (1.0 - b2.powi(step as i32));
        z = z - mh * fit.lr / (vh.sqrt() + eps);
    }
    let fitted = rows(z.clone())?;
    let after = rows(per_sample(&model.net, z).unsqueeze_dim(1))?;
    // A fit never makes a garment worse than the encoder left it.
    Ok(start
        .into_iter()
        .zip(fitted)
        .zip(before.iter().zip(&after))
        .map(|((z0, z1), (b, a))| {
            if a[0] <= b[0] && z1.iter().all(|x| x.is_finite()) {
                FittedLatent {
                    z: z1,
                    loss_encoded: b[0],
                    loss_fitted: a[0],
                }
            } else {
                kept(z0, b[0])
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rate_must_be_positive_when_there_are_steps() {
        let fit = |steps, lr| LatentFit {
            steps,
            lr,
            band: None,
        };
        assert!(fit(5, 0.0).checked().is_err());
        assert!(fit(5, f64::NAN).checked().is_err());
        assert!(fit(0, 0.0).checked().is_ok());
        for kind in GarmentKind::ALL {
            assert!(LatentFit::chosen(kind).checked().is_ok());
        }
        assert!(fit(5, 0.01).checked().is_ok());
    }
}
