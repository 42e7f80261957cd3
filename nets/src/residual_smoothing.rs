//! Residual smoothing: the share of a garment's last AnimNet residual (over the skinned shift
//! map) kept each frame, by garment kind. AnimNet reads one frame at a time, so its correction
//! jitters a little from frame to frame; the runtime and the evaluation blend it with the last
//! frame's.

use deepcloth::garment::GarmentKind;

/// Checks a smoothing share for [`smooth_residual`]: it must lie in [0, 1) (1 would freeze the
/// residual at its first frame).
pub fn check_smoothing(keep: f32) -> deepcloth::Result<f32> {
    if (0.0..1.0).contains(&keep) {
        Ok(keep)
    } else {
        Err(deepcloth::Error::InvalidArgument(format!(
            "residual smoothing {keep}: the share of the last frame's residual kept is in [0, 1)"
        )))
    }
}

/// The share of a garment's last residual the runtime keeps each frame ([`smooth_residual`]),
/// by garment kind: a top's correction smooths at no cost in error, where a pair of trousers
/// or a skirt loses error at the same share (BENCHMARKS.md, "Residual smoothing by kind" and
/// "A skirt AnimNet on a skirt part of the data").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualSmoothing {
    /// A share for each kind, in [`GarmentKind::ALL`]'s order.
    shares: [f32; 4],
}

impl ResidualSmoothing {
    /// The runtime's default, chosen on the validation split of the AnimNet data for the
    /// shipped models: tops 0.7, trousers, jumpsuits and skirts 0.3 (the skirt model trained on
    /// the skirt part of the data jitters less than the first did, which wanted 0.7).
    pub const DEFAULT: ResidualSmoothing = ResidualSmoothing {
        shares: [0.7, 0.3, 0.3, 0.3],
    };

    /// The same share for every kind (0: no smoothing).
    pub fn uniform(keep: f32) -> Self {
        ResidualSmoothing { shares: [keep; 4] }
    }

    /// This smoothing with `kind`'s share set to `keep`.
    pub fn with(mut self, kind: GarmentKind, keep: f32) -> Self {
        self.shares[Self::slot(kind)] = keep;
        self
    }

    /// The share for a garment of `kind`.
    pub fn share(&self, kind: GarmentKind) -> f32 {
        self.shares[Self::slot(kind)]
    }

    fn slot(kind: GarmentKind) -> usize {
        GarmentKind::ALL
            .iter()
            .position(|&k| k == kind)
            .expect("every kind is in ALL")
    }

    /// Every share checked with [`check_smoothing`].
    pub fn checked(self) -> deepcloth::Result<Self> {
        for keep in self.shares {
            check_smoothing(keep)?;
        }
        Ok(self)
    }

    /// Parses `K` (one share for every kind) or `kind=K` pairs, comma-separated, over the
    /// default (`upper=0.5,skirt=0.6`); each share is checked.
    pub fn parse(text: &str) -> deepcloth::Result<Self> {
        let bad =
            |why: String| deepcloth::Error::InvalidArgument(format!("smoothing `{text}`: {why}"));
        let number = |v: &str| {
            v.trim()
                .parse::<f32>()
                .map_err(|_| bad(format!("cannot read `{}` as a share", v.trim())))
        };
        let text_t = text.trim();
        if !text_t.contains('=') {
            return Self::uniform(number(text_t)?).checked();
        }
        let mut out = Self::DEFAULT;
        for pair in text_t.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (kind, keep) = pair
                .split_once('=')
                .ok_or_else(|| bad(format!("`{pair}` is not kind=share")))?;
            out = out.with(GarmentKind::parse(kind.trim())?, number(keep)?);
        }
        out.checked()
    }
}

impl std::fmt::Display for ResidualSmoothing {
    /// `upper=0.7,lower=0.3,jumpsuit=0.3,skirt=0.3`: what [`ResidualSmoothing::parse`] reads.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pairs: Vec<String> = GarmentKind::ALL
            .iter()
            .map(|&k| format!("{}={}", k.name(), self.share(k)))
            .collect();
        f.write_str(&pairs.join(","))
    }
}

/// Smooths a predicted shift map over time, in place: its residual over the skinned shift map
/// becomes `(1 − keep)·residual + keep·previous`, where `previous` is the last frame's smoothed
/// residual (none on a garment's first frame). Returns this frame's smoothed residual, the
/// next frame's `previous`. `keep` 0 changes nothing.
///
/// Why: AnimNet sees one frame at a time, so its correction jitters from frame to frame a
/// little more than the simulation's motion does (temporal noise above skinning's); the
/// skinned part, which follows the body exactly, is left alone.
///
/// # Shapes
/// - pred, skinned, previous: `[3, R, R]`, flattened
pub fn smooth_residual(
    pred: &mut [f32],
    skinned: &[f32],
    previous: Option<&[f32]>,
    keep: f32,
) -> Vec<f32> {
    let mut residual: Vec<f32> = pred.iter().zip(skinned).map(|(p, s)| p - s).collect();
    if let Some(prev) = previous.filter(|p| p.len() == residual.len() && keep > 0.0) {
        for ((r, p), (out, s)) in residual
            .iter_mut()
            .zip(prev)
            .zip(pred.iter_mut().zip(skinned))
        {
            *r = (1.0 - keep) * *r + keep * p;
            *out = s + *r;
        }
    }
    residual
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smoothing_reads_one_share_or_kind_pairs_over_the_default_and_prints_what_it_reads() {
        let all = ResidualSmoothing::parse("0.5").unwrap();
        assert!(GarmentKind::ALL.iter().all(|&k| all.share(k) == 0.5));
        let some = ResidualSmoothing::parse("upper=0.2, skirt=0").unwrap();
        assert_eq!(some.share(GarmentKind::Upper), 0.2);
        assert_eq!(some.share(GarmentKind::Skirt), 0.0);
        assert_eq!(
            some.share(GarmentKind::Lower),
            ResidualSmoothing::DEFAULT.share(GarmentKind::Lower)
        );
        assert_eq!(ResidualSmoothing::parse(&some.to_string()).unwrap(), some);
        for bad in [
            "1",
            "x",
            "upper=1",
            "coat=0.2",
            "upper:0.2,lower=0.1",
            "upper=",
        ] {
            assert!(ResidualSmoothing::parse(bad).is_err(), "{bad} was read");
        }
    }

    #[test]
    fn smoothing_blends_the_residual_and_leaves_the_skinned_map() {
        let skinned = [1.0, 2.0];
        let mut first = [1.5, 2.0];
        let r0 = smooth_residual(&mut first, &skinned, None, 0.5);
        assert_eq!(
            (first, r0.clone()),
            ([1.5, 2.0], vec![0.5, 0.0]),
            "first frame as is"
        );
        let mut second = [1.0, 3.0];
        let r1 = smooth_residual(&mut second, &skinned, Some(&r0), 0.5);
        assert_eq!(r1, vec![0.25, 0.5]);
        assert_eq!(second, [1.25, 2.5]);
        let mut off = [1.0, 3.0];
        smooth_residual(&mut off, &skinned, Some(&r0), 0.0);
        assert_eq!(off, [1.0, 3.0], "keep 0 changes nothing");
    }
}
