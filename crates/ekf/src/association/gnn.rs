//! Global nearest neighbour: the optimal assignment over the gated pairs, by Kuhn-Munkres (`pathfinding`).

use super::gating::IndividualTable;
use pathfinding::prelude::{Matrix, kuhn_munkres};

/// Minimises `sum over pairs of d^2 + pair_gate * (number of unpaired observations)` over assignments in which
/// each observation takes at most one landmark inside its pairing gate and each landmark at most one observation.
///
/// Leaving an observation unpaired costs the gate, so a pair is never worse than no pair on its own; a conflict
/// is settled by the total. The problem is the rectangular assignment with rows = the observations that have a
/// gated landmark, columns = their landmarks plus one "no landmark" column per row (only its own row may take it,
/// at the gate's cost); every other entry is forbidden. `kuhn_munkres` maximises integer weights, so the weights
/// are `-round(cost * scale)` with the gate scaled to 1e12 (a resolution of 1e-12 of the gate) and forbidden
/// entries far below any feasible total; the "no landmark" columns keep every row feasible.
pub(crate) fn global_nearest_neighbour(table: &IndividualTable) -> Vec<(usize, usize)> {
    let rows: Vec<usize> = (0..table.by_obs.len())
        .filter(|&obs| table.pairable(obs).next().is_some())
        .collect();
    if rows.is_empty() {
        return Vec::new();
    }
    let mut landmarks: Vec<usize> = rows
        .iter()
        .flat_map(|&obs| table.pairable(obs).map(|c| c.landmark))
        .collect();
    landmarks.sort_unstable();
    landmarks.dedup();

    const GATE_WEIGHT: f64 = 1e12;
    let scale = GATE_WEIGHT / table.pair_gate;
    // Below minus any feasible total (each row costs at most the gate) by a margin.
    let forbidden = -(GATE_WEIGHT as i64) * (rows.len() as i64 + 2);
    let columns = landmarks.len() + rows.len();
    let mut weights = Matrix::new(rows.len(), columns, forbidden);
    for (r, &obs) in rows.iter().enumerate() {
        for c in table.pairable(obs) {
            let col = landmarks.binary_search(&c.landmark).unwrap_or(usize::MAX);
            if col < landmarks.len() {
                weights[(r, col)] = -((c.d2 * scale).round() as i64);
            }
        }
        weights[(r, landmarks.len() + r)] = -(GATE_WEIGHT as i64);
    }
    let (_, assignment) = kuhn_munkres(&weights);
    let mut pairs: Vec<(usize, usize)> = rows
        .iter()
        .zip(assignment)
        .filter(|&(_, col)| col < landmarks.len())
        .filter(|&(&obs, col)| table.pairable(obs).any(|c| c.landmark == landmarks[col]))
        .map(|(&obs, col)| (obs, landmarks[col]))
        .collect();
    pairs.sort_unstable();
    pairs
}
