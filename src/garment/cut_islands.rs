//! Islands a garment cut leaves. Cutting one connected surface at the waist by height leaves
//! strips of the far side's fabric on this side: the hem of a shirt that hangs over the
//! trousers' waistband falls below the cut and would go with the trousers as loose flaps, tied
//! to them by nothing but their tethers (the simulated hands carried them away). Such a strip
//! goes back to the garment it is sewn to.

/// Gives every small island of `tri_part` (triangles of one part connected through shared
/// vertices) that shares a vertex with another part's triangles to the part it shares the most
/// vertices with. An island is small when it holds under 5 % of its part's triangles. A separate
/// piece of the outfit (a belt, a button) shares no vertex with anything and stays where it is.
pub(crate) fn absorb_cut_islands(triangles: &[[u32; 3]], vertex_count: usize, tri_part: &mut [u8]) {
    let incident = incident_triangles(triangles, vertex_count);
    let (island_of, islands) = islands(triangles, tri_part, &incident);
    let mut part_size = std::collections::HashMap::<u8, usize>::new();
    for &p in tri_part.iter() {
        *part_size.entry(p).or_default() += 1;
    }
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); islands];
    for (t, &i) in island_of.iter().enumerate() {
        members[i].push(t);
    }
    let mut moves = Vec::new();
    for tris in &members {
        let part = tri_part[tris[0]];
        if tris.len() * 20 >= part_size[&part] {
            continue;
        }
        // Shared vertices with each other part, each vertex once.
        let mut touching = std::collections::BTreeMap::<u8, usize>::new();
        let mut seen = std::collections::HashSet::new();
        for &t in tris {
            for &v in &triangles[t] {
                if !seen.insert(v) {
                    continue;
                }
                let mut parts: Vec<u8> = incident[v as usize]
                    .iter()
                    .map(|&u| tri_part[u as usize])
                    .filter(|&p| p != part)
                    .collect();
                parts.sort_unstable();
                parts.dedup();
                for p in parts {
                    *touching.entry(p).or_default() += 1;
                }
            }
        }
        // The most shared vertices wins; the lower part breaks a tie.
        if let Some((&to, _)) = touching
            .iter()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
        {
            moves.push((tris, to));
        }
    }
    for (tris, to) in moves {
        for &t in tris {
            tri_part[t] = to;
        }
    }
}

/// Triangles at each vertex.
fn incident_triangles(triangles: &[[u32; 3]], vertex_count: usize) -> Vec<Vec<u32>> {
    let mut incident = vec![Vec::new(); vertex_count];
    for (t, tri) in triangles.iter().enumerate() {
        for &v in tri {
            incident[v as usize].push(t as u32);
        }
    }
    incident
}

/// An island index a triangle, and the island count: triangles of one part that share a
/// vertex are one island.
fn islands(triangles: &[[u32; 3]], tri_part: &[u8], incident: &[Vec<u32>]) -> (Vec<usize>, usize) {
    let mut island_of = vec![usize::MAX; triangles.len()];
    let mut count = 0;
    let mut stack = Vec::new();
    for start in 0..triangles.len() {
        if island_of[start] != usize::MAX {
            continue;
        }
        island_of[start] = count;
        stack.push(start);
        while let Some(t) = stack.pop() {
            for &v in &triangles[t] {
                for &u in &incident[v as usize] {
                    let u = u as usize;
                    if island_of[u] == usize::MAX && tri_part[u] == tri_part[t] {
                        island_of[u] = count;
                        stack.push(u);
                    }
                }
            }
        }
        count += 1;
    }
    (island_of, count)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A strip of `n` quads (2n triangles) along x: vertices 2i (bottom) and 2i+1 (top).
    fn strip(n: u32) -> Vec<[u32; 3]> {
        (0..n)
            .flat_map(|i| {
                let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
                [[a, c, b], [b, c, d]]
            })
            .collect()
    }

    #[test]
    fn a_small_strip_cut_off_goes_back_to_the_part_it_is_sewn_to() {
        // 200 quads of part 0, but for quads 10 and 11, given to part 1 by the cut, and a
        // large run of part 1 (quads 100..200).
        let tris = strip(200);
        let mut part: Vec<u8> = (0..tris.len())
            .map(|t| u8::from((20..24).contains(&t) || t >= 200))
            .collect();
        absorb_cut_islands(&tris, 402, &mut part);
        assert!(
            part[..200].iter().all(|&p| p == 0),
            "the strip rejoined part 0"
        );
        assert!(part[200..].iter().all(|&p| p == 1), "the large run stays");
    }

    #[test]
    fn a_separate_piece_and_a_whole_part_stay() {
        // A button (one quad) sharing no vertex with the strip, and part 2 on the strip's
        // first four quads: all of its part, so not small.
        let mut tris = strip(40);
        tris.extend([[100, 102, 101], [101, 102, 103]]);
        let mut part = vec![0u8; tris.len()];
        part[..8].fill(2);
        let before = part.clone();
        absorb_cut_islands(&tris, 104, &mut part);
        assert_eq!(part, before);
    }

    #[test]
    fn an_island_between_two_parts_joins_the_one_it_shares_most_with() {
        // Quads 0..20 part 0, quad 20 part 1 alone, quads 21..150 part 2, the rest part 1 (so
        // that the lone quad is small in its part). The lone quad shares two vertices with
        // each side: the tie goes to the lower part.
        let tris = strip(200);
        let mut part: Vec<u8> = (0..tris.len())
            .map(|t| match t / 2 {
                0..20 => 0,
                20 => 1,
                21..150 => 2,
                _ => 1,
            })
            .collect();
        absorb_cut_islands(&tris, 402, &mut part);
        assert_eq!((part[40], part[41]), (0, 0));
        assert!(part[300..].iter().all(|&p| p == 1));
    }
}
