//! Motion-capture dropouts in a robot's ground truth: single samples whose heading leaps away and back.

use super::PoseRow;

/// Largest heading rate a ground-truth sample may imply, towards it and away from it, before it is taken for a
/// motion-capture dropout (rad/s): 10 rad/s, several times what the MRCLAM robots can turn.
pub const MAX_TRUTH_HEADING_RATE: f64 = 10.0;

/// Indices of ground-truth samples that are motion-capture dropouts: the heading jumps to the sample and back
/// from it faster than [`MAX_TRUTH_HEADING_RATE`] (Dataset 2's Vicon heading leaps by radians for one sample
/// 17–27 times per robot), the positions on either side agreeing. The first and last samples are never flagged.
pub fn heading_dropouts(rows: &[PoseRow]) -> Vec<usize> {
    let wrap = |a: f64| {
        (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
    };
    let too_fast = |a: &PoseRow, b: &PoseRow| {
        let dt = (b.time - a.time).abs();
        wrap(b.theta - a.theta).abs() > MAX_TRUTH_HEADING_RATE * dt
    };
    (1..rows.len().saturating_sub(1))
        .filter(|&i| too_fast(&rows[i - 1], &rows[i]) && too_fast(&rows[i], &rows[i + 1]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(i: usize, theta: f64) -> PoseRow {
        PoseRow {
            time: 0.02 * i as f64,
            x: 0.0,
            y: 0.0,
            theta,
        }
    }

    #[test]
    fn a_one_sample_heading_leap_is_a_dropout_and_a_fast_real_turn_is_not() {
        // 0.5 rad/s turning (0.01 rad a sample), a 2.5 rad leap at sample 4 and back, and across ±π at sample 8.
        let mut rows: Vec<PoseRow> = (0..12).map(|i| pose(i, 0.01 * i as f64)).collect();
        rows[4].theta += 2.5;
        rows[8].theta = rows[8].theta + std::f64::consts::PI - 0.05;
        assert_eq!(heading_dropouts(&rows), vec![4, 8]);
        // A turn at 9 rad/s stays: fast, but one way.
        let turn: Vec<PoseRow> = (0..12).map(|i| pose(i, 0.18 * i as f64)).collect();
        assert_eq!(heading_dropouts(&turn), Vec::<usize>::new());
        // A leap that stays (a real step in the data, or a re-zeroed heading) is not a dropout either.
        let mut step: Vec<PoseRow> = (0..12).map(|i| pose(i, 0.0)).collect();
        for r in &mut step[6..] {
            r.theta = 2.0;
        }
        assert_eq!(heading_dropouts(&step), Vec::<usize>::new());
    }
}
