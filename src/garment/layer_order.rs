//! Which of an outfit's garments lies outside which, measured on the geometry: where two
//! garments cover the same skin, the one further from it is outside. A shirt tucked into its
//! trousers is inside them; one worn over them is outside. Garments that share no skin keep
//! the order of their kinds (`GarmentKind::layer_rank`).

use crate::garment::{GarmentMapping, PreparedGarment};
use std::collections::HashMap;

/// Body triangles two garments must both cover before their distances decide their order:
/// fewer is a seam's worth of contact, not an overlap.
const MIN_SHARED_TRIANGLES: usize = 20;

/// Each garment's mean signed distance from the skin over every body triangle it covers.
fn distance_by_triangle(p: &PreparedGarment) -> HashMap<u32, f32> {
    let mut sums: HashMap<u32, (f32, u32)> = HashMap::new();
    if p.mapping == GarmentMapping::Body {
        for c in &p.correspondences {
            let e = sums.entry(c.triangle).or_default();
            e.0 += c.distance;
            e.1 += 1;
        }
    }
    sums.into_iter()
        .map(|(t, (s, n))| (t, s / n as f32))
        .collect()
}

/// Whether `a` lies outside `b` where they overlap: `Some(true)` if it is further from the
/// skin on most of the body triangles both cover, `None` if they share too few.
fn outside(a: &HashMap<u32, f32>, b: &HashMap<u32, f32>) -> Option<bool> {
    let (mut out, mut shared) = (0usize, 0usize);
    for (t, da) in a {
        if let Some(db) = b.get(t) {
            shared += 1;
            out += (da > db) as usize;
        }
    }
    (shared >= MIN_SHARED_TRIANGLES).then_some(out * 2 > shared)
}

/// Layer ranks of one body's garments, larger further out (0 innermost, one rank a garment):
/// the kinds' order, with every overlapping pair put in the order its distances say.
pub fn layer_ranks(preps: &[&PreparedGarment]) -> Vec<u8> {
    let distances: Vec<HashMap<u32, f32>> = preps.iter().map(|p| distance_by_triangle(p)).collect();
    let mut order: Vec<usize> = (0..preps.len()).collect();
    order.sort_by_key(|&i| (preps[i].garment.kind.layer_rank(), i));
    // Insertion by the measured pairs: a garment moves inwards past every garment it is
    // measured inside of (few garments a body: quadratic is nothing).
    for k in 1..order.len() {
        let mut j = k;
        while j > 0 && outside(&distances[order[j - 1]], &distances[order[j]]) == Some(true) {
            order.swap(j - 1, j);
            j -= 1;
        }
    }
    let mut ranks = vec![0u8; preps.len()];
    for (rank, &i) in order.iter().enumerate() {
        ranks[i] = rank.min(u8::MAX as usize) as u8;
    }
    ranks
}
