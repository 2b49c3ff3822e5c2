//! Outline only pose B has: where the alignment walks a long stretch of B's outline while
//! staying on a few of A's samples (a bar B has and A lacks), those samples would be
//! matched to every point along the stretch, and the displacement regression would drag
//! A's outline out along it. Collapsed instead onto where the matched outline leaves and
//! resumes, as A's outline that B lacks already is, so the stretch stays B's own content
//! and the in-between fades it in.

use super::align::AlignedPoint;

/// An A sample matched to at least this many of B's (sampled at one spacing) sits on a
/// stretch of outline only B has; fewer are the alignment's ordinary slack (a part a little
/// longer in B).
pub(crate) const MOST_MATCHES_PER_SAMPLE: usize = 3;

/// How many A samples with fewer matches may sit inside one stretch of B-only outline (the
/// alignment turning the tip of a bar diagonally) without cutting it in two.
const GAP_SAMPLES: usize = 2;

/// `path` (ordered along A, every A sample at least once, B positions fractional) with each
/// run of A samples matched `most` or more times each (runs closer than [`GAP_SAMPLES`]
/// joined, the samples between included) reduced to one match per sample: the first half at
/// the B position just before the run, the second half at the one just after.
pub(crate) fn collapse_excess(path: &[AlignedPoint], most: usize) -> Vec<AlignedPoint> {
    // Groups of consecutive matches of one A sample: (first index in path, length).
    let mut groups: Vec<(usize, usize)> = Vec::new();
    for (k, p) in path.iter().enumerate() {
        match groups.last_mut() {
            Some((start, len)) if path[*start].a == p.a => *len += 1,
            _ => groups.push((k, 1)),
        }
    }
    let excess = |g: usize| groups[g].1 >= most;
    let mut out = Vec::with_capacity(path.len());
    let mut g = 0;
    while g < groups.len() {
        if !excess(g) {
            let (start, len) = groups[g];
            out.extend_from_slice(&path[start..start + len]);
            g += 1;
            continue;
        }
        let mut end = g + 1;
        while let Some(h) = (end..(end + GAP_SAMPLES + 1).min(groups.len())).find(|&h| excess(h)) {
            end = h + 1;
        }
        let before = if g > 0 {
            path[groups[g].0 - 1].b
        } else {
            path[0].b
        };
        let after = match groups.get(end) {
            Some(&(start, _)) => path[start].b,
            None => path[path.len() - 1].b,
        };
        let run = end - g;
        for (k, h) in (g..end).enumerate() {
            let b = if 2 * k < run { before } else { after };
            out.push(AlignedPoint {
                a: path[groups[h].0].a,
                b,
            });
        }
        g = end;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(pairs: &[(usize, f32)]) -> Vec<AlignedPoint> {
        pairs.iter().map(|&(a, b)| AlignedPoint { a, b }).collect()
    }

    #[test]
    fn a_long_stretch_of_b_collapses_onto_its_ends_and_slack_is_kept() {
        // Sample 1 has two matches (slack, kept); samples 3 and 4 walk B from 4 to 10.
        let p = path(&[
            (0, 0.0),
            (1, 1.0),
            (1, 2.0),
            (2, 3.0),
            (3, 4.0),
            (3, 5.0),
            (3, 6.0),
            (3, 7.0),
            (4, 8.0),
            (4, 9.0),
            (4, 10.0),
            (5, 11.0),
        ]);
        let got = collapse_excess(&p, 3);
        let want = path(&[
            (0, 0.0),
            (1, 1.0),
            (1, 2.0),
            (2, 3.0),
            (3, 3.0),
            (4, 11.0),
            (5, 11.0),
        ]);
        assert_eq!(got, want);
        // Nothing above the limit: unchanged.
        assert_eq!(collapse_excess(&p, 5), p);
        // A bar's tip turned on one sample (6) between two stretches is one stretch.
        let p = path(&[
            (0, 0.0),
            (1, 1.0),
            (1, 2.0),
            (1, 3.0),
            (2, 4.0),
            (3, 5.0),
            (3, 6.0),
            (3, 7.0),
            (4, 8.0),
        ]);
        let want = path(&[(0, 0.0), (1, 0.0), (2, 0.0), (3, 8.0), (4, 8.0)]);
        assert_eq!(collapse_excess(&p, 3), want);
    }
}
