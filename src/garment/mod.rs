//! Garments: MakeHuman outfits bound to the body, their correspondence to the body surface,
//! their UV-position maps, and the mesh rebuild from maps.

mod correspondence;
mod coverage;
mod cut_islands;
mod cylindrical;
mod kind;
mod layer_order;
mod library;
mod map_io;
mod map_tensor;
mod mhclo;
mod mhclo_write;
mod outfit;
pub mod procedural;
mod push_out;
mod rebuild;
mod regenerate;
mod rest_maps;
mod roundtrip;
pub mod style_space;
mod uv_map;

pub use correspondence::{
    BodySurface, Correspondence, CorrespondencePath, CorrespondenceStats, MAX_OFF_CHART_UV,
    correspond,
};
pub use coverage::{BodyLandmarks, LegCover, PieceCover, SectionLoop, piece_cover, plane_sections};
pub use cylindrical::{CylinderFrame, CylinderMapPlan, PositionMap};
pub use kind::{COLLAR_DEPTH_M, GarmentKind, WAISTBAND_DEPTH_M};
pub use layer_order::layer_ranks;
pub use library::{
    GarmentMapping, PreparedGarment, binding_skin_weights, blend_skin_weights, expand_spec,
    prepare, prepare_outfit, prepare_procedural, prepare_regenerated, resolve_garment_spec,
};
pub(crate) use map_io::encode_correspondence;
pub use map_io::{
    read_correspondences, read_posed_map, read_position_map, read_rest_map, write_correspondences,
    write_posed_map, write_position_map, write_rest_map,
};
pub use map_tensor::{DISTANCE_SCALE_M, MapTensor, POSITION_SCALE_M};
pub use mhclo::{Binding, Mhclo, ScaleRef};
pub use mhclo_write::{bind_to_mesh, write_outfit};
pub use outfit::{Garment, Outfit};
pub use push_out::{DEFAULT_THICKNESS_M, push_out};
pub use rebuild::{posed_shifts, resample_posed, resample_rest};
pub use regenerate::{RegeneratedMesh, regenerate, regenerate_posed};
pub use rest_maps::{Reconstruction, RestMapper, mask_iou};
pub use roundtrip::{RoundTripMeshes, RoundTripReport, chamfer_mm, round_trip};
pub use uv_map::{GarmentMapPlan, GarmentUvMap, LAYER_GAP_M, PosedShiftMap, split_layers};
