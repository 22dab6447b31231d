//! TUM trajectory files (`timestamp tx ty tz qx qy qz qw`, one pose a line), the format evo and the TUM RGB-D
//! tools read: `evo_ape tum truth.tum estimate.tum --align`. The plane is z = 0 and the heading θ is the rotation
//! about z, the unit quaternion (0, 0, sin θ/2, cos θ/2).

use crate::metrics::{StepRow, round_time};

/// One TUM line: time, position, heading as a quaternion (full precision, shortest round-trip decimals).
fn line(time: f64, [x, y, theta]: [f64; 3]) -> String {
    let (qz, qw) = (0.5 * theta).sin_cos();
    format!("{} {x} {y} 0 0 0 {qz} {qw}\n", round_time(time))
}

/// The estimated trajectory, one line per step (the prior first).
pub fn estimate(rows: &[StepRow]) -> String {
    rows.iter().map(|r| line(r.time, r.est_pose())).collect()
}

/// The true trajectory at the steps where it is known; `None` when it never is (a data set without it).
pub fn truth(rows: &[StepRow]) -> Option<String> {
    let text: String = rows
        .iter()
        .filter_map(|r| Some(line(r.time, r.true_pose()?)))
        .collect();
    (!text.is_empty()).then_some(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_heading_is_a_rotation_about_z_and_times_are_rounded() {
        let row = StepRow {
            time: 623.0 * 0.1,
            est_x: 1.5,
            est_y: -2.0,
            est_theta: std::f64::consts::FRAC_PI_2,
            ..StepRow::default()
        };
        let text = estimate(std::slice::from_ref(&row));
        let f: Vec<f64> = text
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        assert!(text.starts_with("62.3 1.5 -2 0 0 0 "), "{text}");
        assert_eq!(f.len(), 8);
        // (qz, qw) = (sin π/4, cos π/4), a unit quaternion whose yaw atan2(2 qw qz, 1 − 2 qz²) is θ.
        assert!((f[6] - 0.5f64.sqrt()).abs() < 1e-15 && (f[7] - 0.5f64.sqrt()).abs() < 1e-15);
        let yaw = (2.0 * f[7] * f[6]).atan2(1.0 - 2.0 * f[6] * f[6]);
        assert!((yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(truth(&[row]), None, "no truth, no file");
    }
}
