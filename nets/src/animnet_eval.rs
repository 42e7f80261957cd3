//! AnimNet's evaluation on a dataset's sequences against the simulation: vertex error (v2v,
//! root frame), the same for the garment skinned through its binding, the map's own ceiling
//! (the simulated shift map read back), temporal noise (how far per-vertex acceleration departs
//! from the simulation's), and the share of vertices inside the body before and after the
//! collision resolve.
//!
//! Vertices come from the network's map as the runtime takes them
//! ([`predicted_offsets`](deepcloth::dataset::predicted_offsets)).

use crate::animnet_model::AnimModel;
use crate::error::{NetError, Result};
use crate::pointnet_train::PointModel;
use crate::residual_smoothing::smooth_residual;
use deepcloth::body::MeshId;
use deepcloth::dataset::{
    AnimDataset, AnimInput, AnimLayout, AnimSample, FrameInputs, RenderedFrame, masked_residual,
    predicted_offsets,
};
use deepcloth::dataset::{PointSample, point_features, point_offsets};
use deepcloth::dataset::{Sequence, static_and_dynamic};
use deepcloth::sim::MeshCollider;
use deepcloth::sim::{DEFAULT_EPSILON_M, resolve_body_collisions};
use glam::Vec3;

/// Figures of one sequence (sums over its vertices and frames, to be pooled).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SequenceFigures {
    /// Per-vertex errors of the network, metres (every vertex of every frame).
    pub errors: Vec<f32>,
    /// Sum of the skinned garment's per-vertex errors, metres, and of the map ceiling's.
    pub skinned_sum: f64,
    /// Sum of the simulated map read back's errors (what a perfect network would leave).
    pub ceiling_sum: f64,
    /// Sums of |a − a_sim| per vertex and inner frame, metres per frame², network and skinned,
    /// each after the collision resolve, as the runtime shows them.
    pub noise_sum: (f64, f64),
    /// The same sums before the collision resolve (the deformers' own output).
    pub noise_raw_sum: (f64, f64),
    /// Vertex-frames the noise sums count.
    pub noise_count: usize,
    /// Vertices inside the body before and after the resolve (counts).
    pub inside: (usize, usize),
    /// Sum of the PointNet baseline's per-vertex errors, metres, and the vertices it counts
    /// (none when no baseline was given).
    pub pointnet: (f64, usize),
    /// By frame of the sequence: sums of the network's and the skinned garment's per-vertex
    /// errors (metres), and the vertices counted. Shows whether the error is set by where a
    /// frame sits in its sequence (the start-up from the rest pose, a drift) or by its pose.
    pub per_frame: Vec<(f64, f64, usize)>,
    /// The error split over each sequence (network, skinned; sums over vertex-frames, metres):
    /// the part every frame shares (the length of a vertex's mean error over the sequence) and
    /// the part that changes from frame to frame (its distance from that mean). A feed-forward
    /// network that misses the cloth's drape leaves the first; one that misses its swing, the
    /// second.
    pub static_sum: (f64, f64),
    /// See [`static_sum`](Self::static_sum).
    pub dynamic_sum: (f64, f64),
}

impl SequenceFigures {
    /// Pools `other` into `self`.
    pub fn add(&mut self, other: SequenceFigures) {
        self.errors.extend(other.errors);
        self.skinned_sum += other.skinned_sum;
        self.ceiling_sum += other.ceiling_sum;
        self.noise_sum.0 += other.noise_sum.0;
        self.noise_sum.1 += other.noise_sum.1;
        self.noise_raw_sum.0 += other.noise_raw_sum.0;
        self.noise_raw_sum.1 += other.noise_raw_sum.1;
        self.noise_count += other.noise_count;
        self.inside.0 += other.inside.0;
        self.inside.1 += other.inside.1;
        self.pointnet.0 += other.pointnet.0;
        self.pointnet.1 += other.pointnet.1;
        self.static_sum.0 += other.static_sum.0;
        self.static_sum.1 += other.static_sum.1;
        self.dynamic_sum.0 += other.dynamic_sum.0;
        self.dynamic_sum.1 += other.dynamic_sum.1;
        if self.per_frame.len() < other.per_frame.len() {
            self.per_frame.resize(other.per_frame.len(), (0.0, 0.0, 0));
        }
        for (a, b) in self.per_frame.iter_mut().zip(other.per_frame) {
            a.0 += b.0;
            a.1 += b.1;
            a.2 += b.2;
        }
    }

    /// Mean errors by frame of the sequence, mm: (frame, network, skinned, vertices).
    pub fn by_frame(&self) -> Vec<(usize, f64, f64, usize)> {
        self.per_frame
            .iter()
            .enumerate()
            .map(|(f, &(net, skin, n))| {
                let n1 = n.max(1) as f64;
                (f, net / n1 * 1e3, skin / n1 * 1e3, n)
            })
            .collect()
    }

    /// The pooled figures as the eval command prints them.
    pub fn summary(&self) -> serde_json::Value {
        let n = self.errors.len().max(1) as f64;
        let mut e = self.errors.clone();
        e.sort_by(f32::total_cmp);
        let p95 = e.get(e.len() * 95 / 100).copied().unwrap_or(0.0);
        let mean = e.iter().map(|&x| x as f64).sum::<f64>() / n;
        let nc = self.noise_count.max(1) as f64;
        serde_json::json!({
            "animnet_mean_mm": mean * 1e3,
            "animnet_p95_mm": p95 as f64 * 1e3,
            "skinned_mean_mm": self.skinned_sum / n * 1e3,
            "map_ceiling_mm": self.ceiling_sum / n * 1e3,
            "temporal_noise_mm": self.noise_sum.0 / nc * 1e3,
            "skinned_temporal_noise_mm": self.noise_sum.1 / nc * 1e3,
            "temporal_noise_raw_mm": self.noise_raw_sum.0 / nc * 1e3,
            "skinned_temporal_noise_raw_mm": self.noise_raw_sum.1 / nc * 1e3,
            "penetration_before": self.inside.0 as f64 / n,
            "penetration_after": self.inside.1 as f64 / n,
            "animnet_static_mm": self.static_sum.0 / n * 1e3,
            "animnet_dynamic_mm": self.dynamic_sum.0 / n * 1e3,
            "skinned_static_mm": self.static_sum.1 / n * 1e3,
            "skinned_dynamic_mm": self.dynamic_sum.1 / n * 1e3,
            "pointnet_mean_mm": (self.pointnet.1 > 0)
                .then(|| self.pointnet.0 / self.pointnet.1 as f64 * 1e3),
        })
    }
}

/// Mean over vertices and inner frames of |a − a_sim|, a the second difference of positions.
fn acceleration_gap(a: &[Vec<Vec3>], sim: &[Vec<Vec3>]) -> (f64, usize) {
    let (mut sum, mut n) = (0f64, 0usize);
    for t in 1..a.len().saturating_sub(1) {
        for v in 0..a[t].len() {
            let acc = a[t + 1][v] - 2.0 * a[t][v] + a[t - 1][v];
            let acc_sim = sim[t + 1][v] - 2.0 * sim[t][v] + sim[t - 1][v];
            sum += acc.distance(acc_sim) as f64;
            n += 1;
        }
    }
    (sum, n)
}

/// An autoregressive model's shift maps over a sequence's frames `samples`, one frame after
/// another as the runtime meets them: each frame's previous-frame channels (the last three of
/// its body input, the simulation's in the data) become the network's own raw residual of the
/// frame before, before any smoothing; the first frame keeps its own.
fn roll_out<'a>(
    model: &AnimModel,
    samples: impl IntoIterator<Item = &'a mut AnimSample>,
) -> Result<Vec<Vec<f32>>> {
    let mut pred = Vec::new();
    let mut last: Option<Vec<f32>> = None;
    for s in samples {
        if let Some(residual) = &last {
            let at = s.body.len() - residual.len();
            s.body[at..].copy_from_slice(residual);
        }
        let p = model.predict(&[s.input()])?.pop().expect("one map a frame");
        last = Some(masked_residual(&p, &s.skinned, &s.region));
        pred.push(p);
    }
    Ok(pred)
}

/// Evaluates `model` on sequence `seq` of `data` (its garment prepared on first use), and the
/// PointNet baseline `pointnet` beside it when given.
///
/// `keep` smooths the network's residual over the sequence's frames ([`smooth_residual`]; 0:
/// none), as the runtime does.
pub fn evaluate_sequence(
    model: &AnimModel,
    pointnet: Option<&PointModel>,
    data: &mut AnimDataset<'_>,
    seq: &Sequence,
    keep: f32,
) -> Result<SequenceFigures> {
    if let Some(why) = model.run.net.body_inputs_mismatch(data) {
        return Err(NetError::Input(why));
    }
    data.garment(seq.garment, &seq.shape)?;
    let frames = seq.poses.len();
    let mut rendered = {
        use rayon::prelude::*;
        let d = &*data;
        (0..frames)
            .into_par_iter()
            .map(|f| d.render_frame(seq, f).map_err(NetError::from))
            .collect::<Result<Vec<_>>>()?
    };
    let mut pred = if model.run.net.previous {
        roll_out(model, rendered.iter_mut().map(|r| &mut r.sample))?
    } else {
        let inputs: Vec<AnimInput<'_>> = rendered.iter().map(|r| r.sample.input()).collect();
        model.predict_sequence(&inputs)?
    };
    let mut previous: Option<Vec<f32>> = None;
    for (p, r) in pred.iter_mut().zip(&rendered) {
        previous = Some(smooth_residual(
            p,
            &r.sample.skinned,
            previous.as_deref(),
            keep,
        ));
    }
    let garment = data.prepared(seq.garment).expect("prepared above");
    let prep = &garment.prep;
    let layout = garment.maps.layout();
    let body_model = data.body_model();
    let tris = &body_model.mesh(MeshId::Body).triangles;
    let mut fig = SequenceFigures::default();
    if let Some(pn) = pointnet.filter(|_| matches!(layout, AnimLayout::Body(_))) {
        let all: Vec<u32> = (0..prep.rest.len() as u32).collect();
        let points: Vec<PointSample> = rendered
            .iter()
            .map(|r| point_features(body_model, &r.posed, prep, &r.skinned, &all))
            .collect();
        for (f, corr) in pn.predict(&points)?.iter().enumerate() {
            let offsets = point_offsets(&rendered[f].skinned, corr);
            for (o, t) in offsets.iter().zip(&seq.offsets[f]) {
                fig.pointnet.0 += o.distance(*t) as f64;
                fig.pointnet.1 += 1;
            }
        }
    }
    let (mut net_world, mut skin_world, mut sim_world) = (Vec::new(), Vec::new(), Vec::new());
    // The same before the collision resolve.
    let (mut net_raw, mut skin_raw_world) = (Vec::new(), Vec::new());
    let (mut net_errors, mut skin_errors) = (Vec::new(), Vec::new());
    for (f, frame) in rendered.into_iter().enumerate() {
        let RenderedFrame {
            sample,
            posed,
            skinned,
        } = frame;
        let inputs = FrameInputs {
            body: Vec::new(),
            skinned_map: sample.skinned,
            skinned,
        };
        let offsets = predicted_offsets(prep, layout, &pred[f], &inputs, model.run.net.residual);
        let truth = &seq.offsets[f];
        let ceiling = layout.read(prep, &sample.target);
        let mut this_frame = (0f64, 0f64, truth.len());
        for v in 0..truth.len() {
            let net = offsets[v].distance(truth[v]);
            fig.errors.push(net);
            this_frame.0 += net as f64;
            this_frame.1 += inputs.skinned[v].distance(truth[v]) as f64;
            fig.ceiling_sum += ceiling[v].distance(truth[v]) as f64;
        }
        fig.skinned_sum += this_frame.1;
        net_errors.push(offsets.iter().zip(truth).map(|(o, t)| *o - *t).collect());
        skin_errors.push(
            inputs
                .skinned
                .iter()
                .zip(truth)
                .map(|(o, t)| *o - *t)
                .collect::<Vec<_>>(),
        );
        fig.per_frame.push(this_frame);
        let raw = layout.world(body_model, &posed, prep, &offsets);
        let collider = MeshCollider::new(posed.mesh_positions(body_model, MeshId::Body), tris);
        let mut mine = raw.clone();
        let report = resolve_body_collisions(&mut mine, &collider, DEFAULT_EPSILON_M);
        let n = mine.len() as f32;
        fig.inside.0 += (report.inside_before * n).round() as usize;
        fig.inside.1 += (report.inside_after * n).round() as usize;
        // The skinned baseline goes through the same resolve, as the runtime's skinned
        // deformer does, so that both noises measure the pipeline's output.
        let skin_raw = layout.world(body_model, &posed, prep, &inputs.skinned);
        let mut skin = skin_raw.clone();
        resolve_body_collisions(&mut skin, &collider, DEFAULT_EPSILON_M);
        net_world.push(mine);
        net_raw.push(raw);
        skin_world.push(skin);
        skin_raw_world.push(skin_raw);
        sim_world.push(layout.world(body_model, &posed, prep, truth));
    }
    let (net_static, net_dynamic) = static_and_dynamic(&net_errors);
    let (skin_static, skin_dynamic) = static_and_dynamic(&skin_errors);
    fig.static_sum = (net_static, skin_static);
    fig.dynamic_sum = (net_dynamic, skin_dynamic);
    let (a, n) = acceleration_gap(&net_world, &sim_world);
    let (b, _) = acceleration_gap(&skin_world, &sim_world);
    fig.noise_sum = (a, b);
    fig.noise_raw_sum = (
        acceleration_gap(&net_raw, &sim_world).0,
        acceleration_gap(&skin_raw_world, &sim_world).0,
    );
    fig.noise_count = n;
    Ok(fig)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::animnet_model::test_support::*;

    #[test]
    fn pooled_figures_add_up_frame_by_frame() {
        let mut a = SequenceFigures {
            per_frame: vec![(0.002, 0.004, 2)],
            ..Default::default()
        };
        a.add(SequenceFigures {
            per_frame: vec![(0.004, 0.002, 2), (0.003, 0.006, 1)],
            ..Default::default()
        });
        let rows = a.by_frame();
        assert_eq!(rows.len(), 2);
        assert_eq!((rows[0].0, rows[0].3, rows[1].3), (0, 4, 1));
        assert!((rows[0].1 - 1.5).abs() < 1e-9 && (rows[0].2 - 1.5).abs() < 1e-9);
        assert!((rows[1].1 - 3.0).abs() < 1e-9 && (rows[1].2 - 6.0).abs() < 1e-9);
    }

    #[test]
    fn acceleration_gap_is_zero_for_a_copy_and_counts_inner_frames() {
        let a: Vec<Vec<Vec3>> = (0..4)
            .map(|t| vec![Vec3::splat((t * t) as f32); 2])
            .collect();
        assert_eq!(acceleration_gap(&a, &a), (0.0, 4));
        let mut b = a.clone();
        b[2][0].x += 1.0; // a bump: second differences change by 1 at t = 1 and -2 at t = 2
        let (sum, n) = acceleration_gap(&b, &a);
        assert_eq!(n, 4);
        assert!((sum - 3.0).abs() < 1e-9);
    }

    #[test]
    fn a_rollout_feeds_each_frame_the_networks_own_residual_of_the_frame_before() {
        let mut run = tiny_plain_run();
        run.net.previous = true;
        let model = fresh_model(&run);
        let texels = TINY_TEXELS;
        let fill = made_up_maps;
        // The left half of each map is the garment's region; the data's previous-frame
        // channels hold 9, which no rollout writes.
        let region: Vec<f32> = (0..texels).map(|t| ((t % 16) < 8) as u8 as f32).collect();
        let mut samples: Vec<AnimSample> = (0..4)
            .map(|k| {
                let mut body = fill(run.net.body_channels() - 3, 3 * k);
                body.extend(std::iter::repeat_n(9.0, 3 * texels));
                AnimSample {
                    rest: fill(2, k),
                    body,
                    skinned: fill(3, 5 * k),
                    target: vec![0.0; 3 * texels],
                    region: region.clone(),
                    loss_weights: region.clone(),
                }
            })
            .collect();
        let pred = roll_out(&model, samples.iter_mut()).unwrap();
        let tail = |s: &AnimSample| s.body[s.body.len() - 3 * texels..].to_vec();
        assert!(
            tail(&samples[0]).iter().all(|&v| v == 9.0),
            "the first frame keeps its own"
        );
        for f in 1..samples.len() {
            let fed = tail(&samples[f]);
            let before = &samples[f - 1];
            assert_eq!(
                fed,
                masked_residual(&pred[f - 1], &before.skinned, &before.region)
            );
            assert!(fed.iter().any(|&v| v != 0.0) && fed[8..16].iter().all(|&v| v == 0.0));
            // And the frame's map is the network's on exactly that input.
            assert_eq!(pred[f], model.predict(&[samples[f].input()]).unwrap()[0]);
        }
    }
}
