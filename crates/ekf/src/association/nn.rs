//! Greedy nearest neighbour.

use super::gating::IndividualTable;

/// Pairs the individually gated pair with the globally smallest `d^2` first, then the smallest among the
/// observations and landmarks still free, until none is left; each landmark and observation is used at most once.
/// Ties go to the lower observation, then the lower landmark index. O(P log P) for P gated pairs.
pub(crate) fn nearest_neighbour(table: &IndividualTable) -> Vec<(usize, usize)> {
    let mut gated: Vec<(usize, usize, f64)> = (0..table.by_obs.len())
        .flat_map(|obs| table.pairable(obs).map(move |c| (obs, c.landmark, c.d2)))
        .collect();
    gated.sort_by(|a, b| a.2.total_cmp(&b.2).then(a.0.cmp(&b.0)).then(a.1.cmp(&b.1)));
    let mut obs_used = vec![false; table.by_obs.len()];
    let mut landmark_used = std::collections::HashSet::new();
    let mut pairs = Vec::new();
    for (obs, landmark, _) in gated {
        if !obs_used[obs] && !landmark_used.contains(&landmark) {
            obs_used[obs] = true;
            landmark_used.insert(landmark);
            pairs.push((obs, landmark));
        }
    }
    pairs.sort_unstable();
    pairs
}
