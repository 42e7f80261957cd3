//! AnimNet's training samples, rendered from a dataset's stored frames as they are read (a
//! 128² map for every stored frame would be gigabytes): for a (sequence, frame), the garment's
//! rest map, the posed body's root-frame normal map, the garment skinned through its binding
//! as a shift map (the baseline, and the residual network's input), the simulated shift map
//! (the target) and the region the loss counts. Body-UV garments (upper, lower, jumpsuit) have
//! their maps on the body chart, skirts on their cylinder ([`AnimLayout`]).
//!
//! With positions on ([`AnimDataset::with_positions`]) the body input also carries the posed
//! body's position map (`crate::uv::position_channels`); with motion on
//! ([`AnimDataset::with_motion`]), after it, its motion maps (at `crate::uv::MOTION_LAGS_S` or the lags it is given), from
//! the stored poses before the frame. With the previous frame on
//! ([`AnimDataset::with_previous`]), last of all, the simulated garment's residual over its
//! skinned shift map one frame before (`[3, R, R]` in the region, zero at a sequence's first
//! frame): what an autoregressive network reads of its own last output at run time.
//!
//! Each garment is prepared again from its name on its body (the generator's own path) and
//! checked against the stored rest positions, so a changed garment pipeline cannot silently
//! pair new maps with old frames.

use crate::body::{BodyModel, MacroParams, MeshId, PosedBody, ShapedBody, SkinningMethod};
use crate::dataset::Split;
use crate::dataset::format::{DatasetManifest, Sequence, read_garment, read_sequence};
use crate::error::Place;
use crate::garment::{BodySurface, GarmentKind, MapTensor};
use crate::garment::{PreparedGarment, prepare};
use crate::uv::{BodyUvRaster, MOTION_LAGS_S, MapResolution, MaskEncoding, position_channels};
use crate::{Error, Result};
use glam::Vec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::dataset::anim_layout::planar;
use crate::dataset::{AnimLayout, GarmentMaps};

/// One training sample, planar f32 at the dataset's resolution R.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimSample {
    /// The garment's rest map tensor `[C, R, R]` (C = 2 on the body chart, 4 on the cylinder).
    pub rest: Vec<f32>,
    /// Root-frame body normals `[3, R, R]`, then, with positions, the body's position map
    /// `[POSITION_CHANNELS, R, R]`, then, with motion, its motion maps
    /// `[MOTION_CHANNELS, R, R]`, then, with the previous frame, its residual `[3, R, R]`.
    pub body: Vec<f32>,
    /// The garment skinned through its binding, as a shift map `[3, R, R]`.
    pub skinned: Vec<f32>,
    /// The simulated garment's shift map `[3, R, R]`.
    pub target: Vec<f32>,
    /// 1 where the loss counts (the mask and its dilation ring), else 0 `[R, R]`.
    pub region: Vec<f32>,
    /// The loss's weight of each texel `[R, R]`: the region, or with vertex weights
    /// ([`AnimDataset::with_vertex_weights`]) the garment's vertices' bilinear footprint, so
    /// that the loss counts vertices as the per-vertex error does, not texels.
    pub loss_weights: Vec<f32>,
}

/// What the network reads of a sample (borrowed, so the runtime need not copy its cached rest
/// maps into each frame's batch).
#[derive(Debug, Clone, Copy)]
pub struct AnimInput<'a> {
    /// The garment's rest map tensor `[C, R, R]`.
    pub rest: &'a [f32],
    /// The body input `[3 (+ POSITION_CHANNELS) (+ MOTION_CHANNELS), R, R]`.
    pub body: &'a [f32],
    /// The skinned shift map `[3, R, R]`.
    pub skinned: &'a [f32],
}

impl AnimSample {
    /// The network's inputs of this sample.
    pub fn input(&self) -> AnimInput<'_> {
        AnimInput {
            rest: &self.rest,
            body: &self.body,
            skinned: &self.skinned,
        }
    }
}

/// A dataset garment ready to make samples.
#[derive(Debug, Clone)]
pub struct AnimGarment {
    /// The garment, prepared again on its body.
    pub prep: PreparedGarment,
    /// Its maps' layout at the dataset's resolution.
    pub maps: GarmentMaps,
    /// Its rest map tensor.
    pub rest: MapTensor,
    /// Loss region, `[R, R]`.
    pub region: Vec<f32>,
    /// Index of its body in [`AnimDataset::bodies`].
    pub body: usize,
}

/// A dataset opened for AnimNet.
pub struct AnimDataset<'m> {
    /// Its folder.
    pub dir: PathBuf,
    /// Its manifest.
    pub manifest: DatasetManifest,
    model: &'m BodyModel,
    res: MapResolution,
    encoding: MaskEncoding,
    raster: BodyUvRaster,
    /// Shaped bodies met so far, with their surfaces.
    pub bodies: Vec<(MacroParams, ShapedBody, BodySurface)>,
    garments: HashMap<usize, AnimGarment>,
    /// Garments whose sequences are left out: [`set_aside_changed`](Self::set_aside_changed).
    set_aside: std::collections::HashSet<usize>,
    motion: bool,
    /// Lags of the motion maps, seconds.
    motion_lags_s: Vec<f32>,
    positions: bool,
    previous: bool,
    vertex_weights: bool,
}

/// A garment a dataset sets aside because today's code prepares it differently.
#[derive(Debug, Clone)]
pub struct SetAside {
    /// Its manifest name.
    pub garment: String,
    /// Its written sequences, now left out.
    pub sequences: usize,
    /// The difference, as [`Error::GarmentChanged`] says it.
    pub reason: String,
}

/// A rendered frame: the sample, and what evaluation needs beside it.
#[derive(Debug, Clone)]
pub struct RenderedFrame {
    /// The sample.
    pub sample: AnimSample,
    /// The posed body.
    pub posed: PosedBody,
    /// The garment skinned through its binding: values per vertex (the dataset's convention,
    /// see [`AnimLayout`]), metres.
    pub skinned: Vec<Vec3>,
}

/// The garment's unit name (what `prepare` takes) from its manifest name `NAME@shapeK`.
fn unit_name(name: &str) -> &str {
    name.rsplit_once("@shape").map_or(name, |(n, _)| n)
}

impl<'m> AnimDataset<'m> {
    /// Opens the dataset in `dir` for samples at `res` with masks encoded as `encoding`.
    pub fn open(
        dir: &Path,
        model: &'m BodyModel,
        res: MapResolution,
        encoding: MaskEncoding,
    ) -> Result<Self> {
        let path = dir.join("manifest.json");
        let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
        let manifest: DatasetManifest = serde_json::from_str(&text).map_err(|e| {
            Error::parse(
                &path,
                Place::Line(e.line()),
                format!("not a dataset manifest: {e}"),
            )
        })?;
        Ok(AnimDataset {
            dir: dir.to_path_buf(),
            manifest,
            model,
            res,
            encoding,
            raster: BodyUvRaster::new(model, res),
            bodies: Vec::new(),
            garments: HashMap::new(),
            set_aside: Default::default(),
            motion: false,
            motion_lags_s: MOTION_LAGS_S.to_vec(),
            positions: false,
            previous: false,
            vertex_weights: false,
        })
    }

    /// The same dataset with the body's motion maps in each sample's body input, or not.
    pub fn with_motion(mut self, motion: bool) -> Self {
        self.motion = motion;
        self
    }

    /// Whether samples carry the body's motion maps.
    pub fn motion(&self) -> bool {
        self.motion
    }

    /// The same dataset with motion maps at these lags (seconds) when it has motion maps.
    pub fn with_motion_lags(mut self, lags_s: &[f32]) -> Self {
        self.motion_lags_s = lags_s.to_vec();
        self
    }

    /// Lags of the motion maps, seconds.
    pub fn motion_lags(&self) -> &[f32] {
        &self.motion_lags_s
    }

    /// The same dataset with the posed body's position map in each sample's body input, or
    /// not.
    pub fn with_positions(mut self, positions: bool) -> Self {
        self.positions = positions;
        self
    }

    /// Whether samples carry the body's position map.
    pub fn positions(&self) -> bool {
        self.positions
    }

    /// The same dataset with the simulated garment's residual one frame before last in each
    /// sample's body input, or not.
    pub fn with_previous(mut self, previous: bool) -> Self {
        self.previous = previous;
        self
    }

    /// Whether samples carry the previous frame's residual.
    pub fn previous(&self) -> bool {
        self.previous
    }

    /// The same dataset with each sample's loss weights the garment's vertex footprint
    /// ([`AnimLayout::vertex_footprint`]) instead of its region, or not.
    pub fn with_vertex_weights(mut self, vertex_weights: bool) -> Self {
        self.vertex_weights = vertex_weights;
        self
    }

    /// Whether samples weight the loss by vertices.
    pub fn vertex_weights(&self) -> bool {
        self.vertex_weights
    }

    /// The kind of garment `g` of the manifest.
    pub fn kind(&self, g: usize) -> Option<GarmentKind> {
        self.manifest.garments.get(g).map(|r| r.kind)
    }

    /// Indices into the manifest's sequences of those written, in `split` (any split for
    /// `None`), of a garment of `kind` (`None`: every body-UV kind, the kinds one model takes
    /// on the body chart; skirts only when asked for).
    pub fn sequences(&self, split: Option<Split>, kind: Option<GarmentKind>) -> Vec<usize> {
        self.manifest
            .sequences
            .iter()
            .enumerate()
            .filter(|(_, s)| s.file.is_some() && split.is_none_or(|x| s.split == x))
            .filter(|(_, s)| !self.set_aside.contains(&s.garment))
            .filter(|(_, s)| {
                let k = self.kind(s.garment);
                match kind {
                    None => k.is_some_and(|k| !k.uses_cylinder()),
                    Some(_) => k == kind,
                }
            })
            .map(|(i, _)| i)
            .collect()
    }

    /// Prepares every garment the written sequences of `kind` use (as
    /// [`sequences`](Self::sequences) reads `kind`) and leaves out the sequences of each one
    /// today's code prepares differently from the stored one: a dataset made before a change
    /// to one outfit stays usable for the rest, and says what it left out. Any other error is
    /// returned.
    pub fn set_aside_changed(&mut self, kind: Option<GarmentKind>) -> Result<Vec<SetAside>> {
        let mut first: std::collections::BTreeMap<usize, (usize, usize)> = Default::default();
        for i in self.sequences(None, kind) {
            let g = self.manifest.sequences[i].garment;
            first.entry(g).or_insert((i, 0)).1 += 1;
        }
        let mut out = Vec::new();
        for (g, (i, count)) in first {
            let seq = self.read(i)?;
            match self.garment(g, &seq.shape) {
                Ok(_) => {}
                Err(Error::GarmentChanged { path, message, .. }) => {
                    self.set_aside.insert(g);
                    out.push(SetAside {
                        garment: self.manifest.garments[g].name.clone(),
                        sequences: count,
                        reason: format!("{}: {message}", path.display()),
                    });
                }
                Err(e) => return Err(e),
            }
        }
        Ok(out)
    }

    /// Reads sequence `i` of the manifest.
    pub fn read(&self, i: usize) -> Result<Sequence> {
        let rec = &self.manifest.sequences[i];
        let file = rec.file.as_ref().ok_or_else(|| {
            Error::InvalidArgument(format!("sequence {i} was skipped: it has no file"))
        })?;
        read_sequence(&self.dir.join(file))
    }

    fn body_index(&mut self, shape: &MacroParams) -> Result<usize> {
        if let Some(i) = self.bodies.iter().position(|(p, _, _)| p == shape) {
            return Ok(i);
        }
        let body = self.model.shape(shape)?;
        let surface = BodySurface::new(self.model, &body);
        self.bodies.push((*shape, body, surface));
        Ok(self.bodies.len() - 1)
    }

    /// Garment `g` of the manifest (on body `shape`), prepared on first use.
    pub fn garment(&mut self, g: usize, shape: &MacroParams) -> Result<&AnimGarment> {
        if !self.garments.contains_key(&g) {
            let made = self.prepare_garment(g, shape)?;
            self.garments.insert(g, made);
        }
        Ok(&self.garments[&g])
    }

    /// Garment `g`, if prepared.
    pub fn prepared(&self, g: usize) -> Option<&AnimGarment> {
        self.garments.get(&g)
    }

    /// Garment `g`'s style or outfit piece prepared afresh on body `shape`, not cached and not
    /// checked against the stored garment (which is of its own wearer): the garment as it is
    /// made for another wearer. A skirt's map holds positions, so ParamNet's skirt space is of
    /// the body it was trained on, and this is a worn skirt's style in that space.
    pub fn garment_on(&mut self, g: usize, shape: &MacroParams) -> Result<AnimGarment> {
        self.prepare(g, shape, false)
    }

    fn prepare_garment(&mut self, g: usize, shape: &MacroParams) -> Result<AnimGarment> {
        self.prepare(g, shape, true)
    }

    fn prepare(&mut self, g: usize, shape: &MacroParams, checked: bool) -> Result<AnimGarment> {
        let rec =
            self.manifest.garments.get(g).cloned().ok_or_else(|| {
                Error::InvalidArgument(format!("the manifest has no garment {g}"))
            })?;
        let file = self.dir.join(&rec.file);
        let stored = read_garment(&file)?;
        let b = self.body_index(shape)?;
        let (_, body, surface) = &self.bodies[b];
        let unit = unit_name(&rec.name);
        // A real garment was prepared with its whole outfit, or alone: whichever matches.
        let mut candidates = vec![unit];
        if let Some((outfit, _)) = unit.split_once('/')
            && !unit.starts_with("style/")
            && !unit.starts_with("procedural/")
        {
            candidates.push(outfit);
        }
        let mut best: Option<(f32, PreparedGarment)> = None;
        for c in candidates {
            let Some(p) = prepare(c, self.model, body, surface)?
                .into_iter()
                .find(|p| p.garment.name == unit)
            else {
                continue;
            };
            let drift = if p.rest.len() == stored.rest.len() {
                p.rest
                    .iter()
                    .zip(&stored.rest)
                    .map(|(a, b)| a.distance(*b))
                    .fold(0.0f32, f32::max)
            } else {
                f32::INFINITY
            };
            if best.as_ref().is_none_or(|(d, _)| drift < *d) {
                best = Some((drift, p));
            }
            if drift <= 1e-5 {
                break;
            }
        }
        let Some((drift, prep)) = best else {
            return Err(Error::parse(
                &file,
                Place::Whole,
                format!("`{unit}` prepares no garment of that name"),
            ));
        };
        if checked && drift > 1e-5 {
            return Err(Error::GarmentChanged {
                path: file,
                garment: unit.to_string(),
                message: if prep.rest.len() == stored.rest.len() {
                    format!(
                        "prepared today is {drift:.2e} m from the stored garment: regenerate \
                         the dataset"
                    )
                } else {
                    format!(
                        "prepared today has {} vertices, the stored garment {}: regenerate the \
                         dataset",
                        prep.rest.len(),
                        stored.rest.len()
                    )
                },
            });
        }
        let maps = GarmentMaps::new(&prep, surface, self.res);
        let rest = maps.layout().rest_tensor(&prep, self.encoding);
        let region = maps.layout().region();
        Ok(AnimGarment {
            prep,
            maps,
            rest,
            region,
            body: b,
        })
    }

    /// The sample of frame `frame` of `seq`, whose garment must be prepared
    /// ([`garment`](Self::garment)); `&self`, so a batch renders in parallel.
    pub fn sample(&self, seq: &Sequence, frame: usize) -> Result<AnimSample> {
        Ok(self.render_frame(seq, frame)?.sample)
    }

    /// [`sample`](Self::sample) with the previous frame's residual left as zeros, for a caller
    /// that puts its own there (training's pushforward), so the frame before is not posed and
    /// skinned for nothing.
    pub fn sample_without_previous(&self, seq: &Sequence, frame: usize) -> Result<AnimSample> {
        Ok(self.render(seq, frame, false)?.sample)
    }

    /// [`sample`](Self::sample) with the posed body and the skinned offsets it was made from.
    pub fn render_frame(&self, seq: &Sequence, frame: usize) -> Result<RenderedFrame> {
        self.render(seq, frame, true)
    }

    /// The frame's sample; with `previous` on, its last channels are the simulated residual
    /// of the frame before when `simulated_previous`, else zeros.
    fn render(
        &self,
        seq: &Sequence,
        frame: usize,
        simulated_previous: bool,
    ) -> Result<RenderedFrame> {
        let pose = seq.poses.get(frame).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "the sequence has {} frames, not {}",
                seq.poses.len(),
                frame + 1
            ))
        })?;
        let garment = self.prepared(seq.garment).ok_or_else(|| {
            Error::InvalidArgument(format!("garment {} is not prepared", seq.garment))
        })?;
        let (_, body, _) = &self.bodies[garment.body];
        let posed = body.pose(pose, SkinningMethod::Linear)?;
        let maps = self.raster.render_new(self.model, &posed);
        let layout = garment.maps.layout();
        let inputs = frame_inputs(
            self.model,
            body,
            &posed,
            &garment.prep,
            layout,
            &maps.normals,
        );
        let mut body_input = inputs.body;
        if self.positions {
            body_input.extend(position_channels(&maps, posed.root.rest_root));
        }
        if self.motion {
            body_input.extend(self.motion_maps(body, seq, frame, &posed)?);
        }
        if self.previous && simulated_previous {
            body_input.extend(self.previous_residual(seq, frame, garment)?);
        } else if self.previous {
            body_input.resize(body_input.len() + 3 * garment.region.len(), 0.0);
        }
        Ok(RenderedFrame {
            sample: AnimSample {
                rest: garment.rest.data.clone(),
                body: body_input,
                skinned: inputs.skinned_map,
                target: layout.map(&garment.prep, &seq.offsets[frame]),
                region: garment.region.clone(),
                loss_weights: if self.vertex_weights {
                    layout.vertex_footprint(&garment.prep)
                } else {
                    garment.region.clone()
                },
            },
            posed,
            skinned: inputs.skinned,
        })
    }

    /// The simulated garment's residual over its skinned shift map at `frame − 1`, in its
    /// region (zeros at the first frame, as the runtime starts from the skinned garment).
    fn previous_residual(
        &self,
        seq: &Sequence,
        frame: usize,
        garment: &AnimGarment,
    ) -> Result<Vec<f32>> {
        let n = 3 * garment.region.len();
        let Some(before) = frame.checked_sub(1) else {
            return Ok(vec![0.0; n]);
        };
        let (_, body, _) = &self.bodies[garment.body];
        let posed = body.pose(&seq.poses[before], SkinningMethod::Linear)?;
        let layout = garment.maps.layout();
        let skeleton = &posed.skeleton;
        let skinned = layout.values(
            self.model,
            &posed,
            &garment.prep,
            &garment.prep.skinned(body, skeleton),
        );
        let skinned_map = layout.map(&garment.prep, &skinned);
        let target = layout.map(&garment.prep, &seq.offsets[before]);
        Ok(masked_residual(&target, &skinned_map, &garment.region))
    }

    /// The body's motion maps at `frame`, from the stored poses its lags before it
    /// (clamped to the sequence's first frame, as the runtime's history is to its oldest).
    fn motion_maps(
        &self,
        body: &ShapedBody,
        seq: &Sequence,
        frame: usize,
        posed: &PosedBody,
    ) -> Result<Vec<f32>> {
        let mut earlier = Vec::with_capacity(self.motion_lags_s.len());
        for &lag in &self.motion_lags_s {
            let back = ((lag * seq.fps).round() as usize).max(1);
            let then = body.pose(
                &seq.poses[frame.saturating_sub(back)],
                SkinningMethod::Linear,
            )?;
            earlier.push(then.mesh_positions(self.model, MeshId::Body).to_vec());
        }
        let refs: Vec<&[Vec3]> = earlier.iter().map(Vec::as_slice).collect();
        let heading = posed.root.heading;
        Ok(self.raster.render_motion(
            posed.mesh_positions(self.model, MeshId::Body),
            &refs,
            &self.motion_lags_s,
            heading,
        ))
    }

    /// The body model samples are made on.
    pub fn body_model(&self) -> &'m BodyModel {
        self.model
    }

    /// Output frames a sequence of this dataset holds (its recipe's).
    pub fn frames(&self) -> usize {
        self.manifest.recipe["frames"].as_u64().unwrap_or(0) as usize
    }
}

/// What AnimNet reads of one garment on one posed body, beside its rest map: the body's
/// normal map and the garment skinned through its binding, as a shift map and per vertex.
#[derive(Debug, Clone)]
pub struct FrameInputs {
    /// Root-frame body normals, planar `[3, R, R]`.
    pub body: Vec<f32>,
    /// The skinned garment's map, planar `[3, R, R]`, [`SHIFT_SCALE_M`](crate::dataset::SHIFT_SCALE_M) units.
    pub skinned_map: Vec<f32>,
    /// The skinned garment's values per vertex (the dataset's convention), metres.
    pub skinned: Vec<Vec3>,
}

/// [`FrameInputs`] of `prep` (its maps laid out by `layout`) on `posed`, whose normal map is
/// `normals`.
pub fn frame_inputs(
    model: &BodyModel,
    body: &ShapedBody,
    posed: &PosedBody,
    prep: &PreparedGarment,
    layout: AnimLayout<'_>,
    normals: &[Vec3],
) -> FrameInputs {
    let skeleton = &posed.skeleton;
    let skinned = layout.values(model, posed, prep, &prep.skinned(body, skeleton));
    FrameInputs {
        body: planar(normals, 1.0),
        skinned_map: layout.map(prep, &skinned),
        skinned,
    }
}

/// `shifts − skinned` (`[3, R, R]` each) where `region` (`[R, R]`) is set, else 0: the residual
/// an autoregressive AnimNet reads of the frame before, from the simulation in training and
/// from its own output at run time.
pub fn masked_residual(shifts: &[f32], skinned: &[f32], region: &[f32]) -> Vec<f32> {
    let n = region.len();
    shifts
        .iter()
        .zip(skinned)
        .enumerate()
        .map(|(i, (s, k))| if region[i % n] > 0.0 { s - k } else { 0.0 })
        .collect()
}

/// Per-vertex values (the dataset's convention, see [`AnimLayout`]) from a network's map
/// `pred` (`[3, R, R]`). A residual network's vertices are their own skinned values plus its
/// correction read at their UVs (vertices under another layer keep their own geometry); a
/// plain network's are its map read at their UVs.
pub fn predicted_offsets(
    prep: &PreparedGarment,
    layout: AnimLayout<'_>,
    pred: &[f32],
    inputs: &FrameInputs,
    residual: bool,
) -> Vec<Vec3> {
    let read = layout.read(prep, pred);
    if !residual {
        return read;
    }
    let skinned_read = layout.read(prep, &inputs.skinned_map);
    read.iter()
        .zip(&skinned_read)
        .zip(&inputs.skinned)
        .map(|((p, m), o)| *p - *m + *o)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_masked_residual_is_zero_outside_the_region_in_every_channel() {
        let region = [1.0, 0.0];
        let shifts = [3.0, 3.0, 5.0, 5.0, 7.0, 7.0];
        let skinned = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
        assert_eq!(
            masked_residual(&shifts, &skinned, &region),
            vec![2.0, 0.0, 4.0, 0.0, 6.0, 0.0]
        );
    }

    #[test]
    fn unit_names_drop_the_shape_suffix() {
        assert_eq!(
            unit_name("style/upper_train_0001@shape3"),
            "style/upper_train_0001"
        );
        assert_eq!(
            unit_name("female_casualsuit01/upper@shape0"),
            "female_casualsuit01/upper"
        );
        assert_eq!(unit_name("plain"), "plain");
    }
}
