//! Why the runtime skipped a garment this frame, typed: the garment keeps its last vertices and
//! carries the reason in its [`GarmentFault`](crate::GarmentFault); the rest of the crowd goes on.

use deepcloth::garment::GarmentKind;

/// Why a garment could not be deformed or rebuilt this frame.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RuntimeFault {
    /// The core refused the step: a simulation that diverged, a pose stream that jumped, a
    /// mesh it could not rebuild from a map.
    #[error(transparent)]
    Core(#[from] deepcloth::Error),
    /// A network's forward pass failed for the batch the garment was in (the weights do not fit
    /// the inputs, say).
    #[error("{network}: {source}")]
    Network {
        /// The network.
        network: &'static str,
        /// What failed.
        source: deepcloth_nets::NetError,
    },
    /// A network's output for this garment is not finite.
    #[error("{network}'s output is not finite")]
    NotFinite {
        /// The network (`AnimNet`, `ParamNet`).
        network: &'static str,
    },
    /// No model of the network is loaded for the garment's kind.
    #[error("no {network} model for {}", kind.name())]
    NoModel {
        /// The network.
        network: &'static str,
        /// The garment's kind.
        kind: GarmentKind,
    },
    /// The garment's layer plan is at another resolution than the runtime's maps.
    #[error("its map plan is {plan}² but the runtime renders {runtime}² maps")]
    Resolution {
        /// The plan's texels per side.
        plan: usize,
        /// The runtime's texels per side.
        runtime: usize,
    },
    /// The garment's body entity has no body shape.
    #[error("its body has no shape")]
    NoBody,
}
