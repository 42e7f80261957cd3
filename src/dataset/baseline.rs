//! The game-engine baseline over a dataset: how far the garments skinned through their binding
//! are from the simulated ones, by garment kind and split, and how their stretch compares.
//! Every model is measured against the first figure on the test split.

use crate::dataset::{DatasetManifest, Split};
use crate::garment::GarmentKind;

/// The skinned garments' mean error over the simulated sequences of one kind in one split.
#[derive(Debug, Clone, PartialEq)]
pub struct SkinnedBaseline {
    /// Garment kind.
    pub kind: GarmentKind,
    /// Mean over the sequences of their mean vertex distance, metres.
    pub mean_error: f32,
    /// Sequences counted.
    pub sequences: usize,
}

impl DatasetManifest {
    /// [`SkinnedBaseline`] of each garment kind in `split` (sorted by kind), over the
    /// sequences that record it.
    pub fn skinned_baseline(&self, split: Split) -> Vec<SkinnedBaseline> {
        let mut by_kind: std::collections::BTreeMap<&str, (GarmentKind, f64, usize)> =
            Default::default();
        for s in self.sequences.iter().filter(|s| s.split == split) {
            let (Some(e), Some(g)) = (s.skinned_error, self.garments.get(s.garment)) else {
                continue;
            };
            // Sorted by name, as reports list them.
            let entry = by_kind.entry(g.kind.name()).or_insert((g.kind, 0.0, 0));
            entry.1 += e as f64;
            entry.2 += 1;
        }
        by_kind
            .into_iter()
            .map(|(_, (kind, sum, n))| SkinnedBaseline {
                kind,
                mean_error: (sum / n as f64) as f32,
                sequences: n,
            })
            .collect()
    }

    /// (sequences whose simulated garment stretches no more than it does skinned, sequences
    /// that record both).
    pub fn stretch_within_skinned(&self) -> (usize, usize) {
        let both: Vec<(f32, f32)> = self
            .sequences
            .iter()
            .filter_map(|s| Some((s.stretch?, s.skinned_stretch?)))
            .collect();
        (
            both.iter().filter(|(sim, skin)| sim <= skin).count(),
            both.len(),
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::body::MacroParams;
    use crate::dataset::{DatasetManifest, GarmentRecord, SequenceRecord, Split};
    use crate::garment::GarmentKind;

    fn record(
        garment: usize,
        split: Split,
        error: f32,
        stretch: f32,
        skinned: f32,
    ) -> SequenceRecord {
        SequenceRecord {
            index: 0,
            garment,
            motion: "01_03".into(),
            shape: MacroParams::default(),
            split,
            file: Some("x".into()),
            sha256: None,
            penetration: Some(0.0),
            stretch: Some(stretch),
            stretch_per_edge: None,
            layer_penetration: None,
            skinned_error: Some(error),
            skinned_stretch: Some(skinned),
            skipped: None,
        }
    }

    #[test]
    fn the_baseline_averages_each_kind_in_its_split() {
        let garment = |kind: GarmentKind| GarmentRecord {
            name: kind.name().into(),
            kind,
            file: String::new(),
            parameters: serde_json::Value::Null,
            sha256: String::new(),
        };
        let mut old = record(1, Split::Test, 9.0, 0.01, 0.02);
        old.skinned_error = None; // an older manifest's record: not counted
        let m = DatasetManifest {
            format_version: 1,
            recipe: serde_json::Value::Null,
            garments: vec![garment(GarmentKind::Upper), garment(GarmentKind::Lower)],
            sequences: vec![
                record(0, Split::Test, 0.02, 0.01, 0.03),
                record(0, Split::Test, 0.04, 0.04, 0.03),
                record(1, Split::Test, 0.01, 0.02, 0.05),
                record(1, Split::Train, 0.5, 0.02, 0.05),
                old,
            ],
        };
        let b = m.skinned_baseline(Split::Test);
        assert_eq!(b.len(), 2);
        assert_eq!((b[0].kind, b[0].sequences), (GarmentKind::Lower, 1));
        assert!((b[0].mean_error - 0.01).abs() < 1e-7);
        assert_eq!((b[1].kind, b[1].sequences), (GarmentKind::Upper, 2));
        assert!((b[1].mean_error - 0.03).abs() < 1e-7);
        assert_eq!(m.stretch_within_skinned(), (4, 5));
    }
}
