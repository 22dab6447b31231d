//! Properties over random poses and commands.

use ekfslam_sim::{Pose2, arc_motion, wrap_angle};
use proptest::prelude::*;
use std::f64::consts::PI;

fn pose() -> impl Strategy<Value = Pose2> {
    (-10.0..10.0f64, -10.0..10.0f64, -PI..PI).prop_map(|(x, y, t)| Pose2::new(x, y, t))
}

/// 64 cases, unless `PROPTEST_CASES` asks for another number.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(64)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases()))]

    /// Two arcs of one (v, ω) make one arc: the closed form composes exactly, for any ω including ≈ 0.
    #[test]
    fn arcs_compose(p in pose(), v in -2.0..2.0f64, w in prop_oneof![-3.0..3.0f64, -1e-7..1e-7f64],
                    t1 in 0.0..2.0f64, t2 in 0.0..2.0f64) {
        let two = arc_motion(arc_motion(p, v, w, t1), v, w, t2);
        let one = arc_motion(p, v, w, t1 + t2);
        let scale = 1.0 + v.abs() * (t1 + t2);
        prop_assert!((two.x - one.x).abs() < 1e-12 * scale && (two.y - one.y).abs() < 1e-12 * scale);
        prop_assert!(wrap_angle(two.theta - one.theta).abs() < 1e-12);
        prop_assert!(one.theta > -PI && one.theta <= PI);
    }

    /// The distance travelled along the arc is |v| t; the chord never exceeds it.
    #[test]
    fn chord_is_no_longer_than_the_arc(p in pose(), v in -2.0..2.0f64, w in -3.0..3.0f64, t in 0.0..2.0f64) {
        let q = arc_motion(p, v, w, t);
        let chord = (q.x - p.x).hypot(q.y - p.y);
        prop_assert!(chord <= v.abs() * t * (1.0 + 1e-12) + 1e-15);
    }
}
