//! The networks of DeepCloth (Su et al., TPAMI 2022) on burn: ParamNet, the encoder–decoder of
//! rest-pose garment maps whose latents give the PCA style space, with its training loop,
//! checkpoints and PCA. Library code takes a `&Device`; binaries and tests choose it
//! (`Device::flex()` on CPU, wgpu on GPU).

pub mod animnet;
pub mod animnet_cpu;
pub mod animnet_eval;
pub mod animnet_model;
pub mod animnet_train;
pub mod batch;
pub mod blocks;
pub mod checkpoint;
pub mod conv_gru;
pub mod error;
pub mod infernet;
pub mod infernet_train;
pub mod latent_fit;
pub mod nhwc;
pub mod paramnet;
pub mod paramnet_train;
pub mod pca;
pub mod pointnet;
pub mod pointnet_train;
pub mod residual_smoothing;
pub mod style_model;
pub mod train_loop;
pub mod up_cat_conv;
pub mod warm_start;

pub use animnet::{AnimNet, AnimNetConfig, animnet_loss};
pub use error::{NetError, Result};
pub use paramnet::{ParamNet, ParamNetConfig, ParamNetLoss, paramnet_loss};
pub use pca::Pca;
pub use style_model::StyleModel;
