//! Greedy graph colouring of constraints: constraints of one colour share no particle, so
//! they can be solved at the same time (in parallel) with the result of solving them one by
//! one. Colours are solved in a fixed order, so the result does not depend on the threads.

/// Colours constraints given the particles each touches; returns constraint indices a colour.
pub fn color_constraints<'a>(
    constraints: impl Iterator<Item = &'a [u32]>,
    particles: usize,
) -> Vec<Vec<u32>> {
    // For each particle, a bit set of the colours already used around it (64 is plenty for
    // cloth meshes; more spill into extra words).
    let mut used: Vec<Vec<u64>> = vec![Vec::new(); particles];
    let mut colors: Vec<Vec<u32>> = Vec::new();
    for (ci, ps) in constraints.enumerate() {
        let mut color = 0usize;
        loop {
            let (word, bit) = (color / 64, color % 64);
            if ps.iter().all(|&p| {
                used[p as usize]
                    .get(word)
                    .is_none_or(|w| w & (1 << bit) == 0)
            }) {
                break;
            }
            color += 1;
        }
        let (word, bit) = (color / 64, color % 64);
        for &p in ps {
            let u = &mut used[p as usize];
            if u.len() <= word {
                u.resize(word + 1, 0);
            }
            u[word] |= 1 << bit;
        }
        if colors.len() <= color {
            colors.resize(color + 1, Vec::new());
        }
        colors[color].push(ci as u32);
    }
    colors
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_colour_shares_a_particle() {
        let cons: Vec<[u32; 2]> = (0..50)
            .map(|i| [i, i + 1])
            .chain((0..40).map(|i| [i, i + 7]))
            .collect();
        let colors = color_constraints(cons.iter().map(|c| &c[..]), 60);
        assert_eq!(colors.iter().map(Vec::len).sum::<usize>(), cons.len());
        for c in &colors {
            let mut seen = std::collections::HashSet::new();
            for &ci in c {
                for p in cons[ci as usize] {
                    assert!(seen.insert(p), "particle {p} twice in a colour");
                }
            }
        }
        assert!(colors.len() <= 5, "{} colours", colors.len());
    }
}
