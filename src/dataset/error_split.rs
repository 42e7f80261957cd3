//! A sequence's per-vertex errors split into what its frames share (the drape missed) and what
//! changes from frame to frame (the swing missed).

use glam::Vec3;

/// Sums over vertex-frames of a sequence's per-vertex errors `errors` (a frame each) split in
/// two: `(Σ |ē_v|, Σ |e_vt − ē_v|)`, ē_v the vertex's mean error over the frames; each frame
/// counts the static part once, so both divide by the vertex-frames as the mean does.
pub fn static_and_dynamic(errors: &[Vec<Vec3>]) -> (f64, f64) {
    let Some(first) = errors.first() else {
        return (0.0, 0.0);
    };
    let frames = errors.len() as f32;
    let (mut fixed, mut moving) = (0f64, 0f64);
    for v in 0..first.len() {
        let mean = errors.iter().map(|e| e[v]).sum::<Vec3>() / frames;
        fixed += (mean.length() * frames) as f64;
        moving += errors
            .iter()
            .map(|e| e[v].distance(mean) as f64)
            .sum::<f64>();
    }
    (fixed, moving)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_error_splits_into_what_the_frames_share_and_what_they_do_not() {
        // One vertex: a constant error is all static; one that flips sign is all dynamic.
        let constant = vec![vec![Vec3::X * 2.0]; 3];
        assert_eq!(static_and_dynamic(&constant), (6.0, 0.0));
        let flipping = vec![vec![Vec3::Y], vec![-Vec3::Y]];
        assert_eq!(static_and_dynamic(&flipping), (0.0, 2.0));
        // Mean (1, 0, 0) shared; each frame ±(0, 1, 0) about it.
        let both = vec![
            vec![Vec3::new(1.0, 1.0, 0.0)],
            vec![Vec3::new(1.0, -1.0, 0.0)],
        ];
        let (f, m) = static_and_dynamic(&both);
        assert!((f - 2.0).abs() < 1e-6 && (m - 2.0).abs() < 1e-6);
        assert_eq!(static_and_dynamic(&[]), (0.0, 0.0));
    }
}
