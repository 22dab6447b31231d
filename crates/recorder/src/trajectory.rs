//! A growing trajectory without O(T²) data.
//!
//! Re-logging the whole path each step costs O(T²) over a run; logging only the newest point and widening the
//! view's visible time range would show the *robot* with its history too (0.36's Rust blueprint API has no
//! per-entity time range). So the path is cut into segments of at most [`SEGMENT_POINTS`] points, each its own
//! child entity `<base>/<k>`: every step re-logs only the open segment (O(K)), closed segments stay as they were
//! last logged. The total is O(T·K), and scrubbing back in time is exact — a segment first logged at step s does
//! not exist before s, and the open one shows its state at the cursor.

use crate::Real;

/// Points per segment: 1 kB of positions per step at most, about 40 entities for 5000 steps.
pub const SEGMENT_POINTS: usize = 128;

/// The open segment of one trajectory.
#[derive(Debug)]
pub struct Trajectory {
    base: &'static str,
    index: usize,
    /// The open segment's entity path (formatted once per segment, not per step).
    path: String,
    points: Vec<[f32; 2]>,
}

impl Trajectory {
    pub fn new(base: &'static str) -> Self {
        Self {
            base,
            index: 0,
            path: format!("{base}/0"),
            points: Vec::with_capacity(SEGMENT_POINTS),
        }
    }

    /// Appends a point; returns the path of the segment this closed, if it did (it gets no more rows).
    /// [`path`](Self::path) and [`points`](Self::points) are then the segment to log now.
    pub fn push(&mut self, point: [Real; 2]) -> Option<String> {
        let mut closed = None;
        if self.points.len() == SEGMENT_POINTS {
            // Start the next segment at the last point, so the drawn path has no gap.
            let last = self.points[SEGMENT_POINTS - 1];
            self.points.clear();
            self.points.push(last);
            self.index += 1;
            closed = Some(std::mem::replace(
                &mut self.path,
                format!("{}/{}", self.base, self.index),
            ));
        }
        self.points.push([point[0] as f32, point[1] as f32]);
        closed
    }

    /// The open segment's entity path.
    pub fn path(&self) -> &str {
        &self.path
    }

    /// The open segment's points.
    pub fn points(&self) -> &[[f32; 2]] {
        &self.points
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_are_bounded_and_continuous() {
        let mut t = Trajectory::new("world/trajectory/est");
        let mut segments: Vec<(String, Vec<[f32; 2]>)> = Vec::new();
        for i in 0..(2 * SEGMENT_POINTS + 10) {
            let closed = t.push([i as Real, 0.0]);
            let (path, points) = (t.path().to_owned(), t.points());
            // A closed segment is the one before the open one.
            if let Some(closed) = closed {
                assert_eq!(segments.last().map(|(p, _)| p), Some(&closed));
                assert_ne!(closed, path);
            }
            assert!(points.len() <= SEGMENT_POINTS);
            assert_eq!(points.last(), Some(&[i as f32, 0.0]));
            match segments.last_mut() {
                Some((last_path, last_points)) if *last_path == path => {
                    *last_points = points.to_vec()
                }
                _ => segments.push((path, points.to_vec())),
            }
        }
        let names: Vec<&str> = segments.iter().map(|(p, _)| p.as_str()).collect();
        assert_eq!(
            names,
            [
                "world/trajectory/est/0",
                "world/trajectory/est/1",
                "world/trajectory/est/2"
            ]
        );
        // Each segment starts where the previous one ended; together they hold every point once plus the joins.
        for pair in segments.windows(2) {
            assert_eq!(pair[0].1.last(), pair[1].1.first());
        }
        let total: usize = segments.iter().map(|(_, p)| p.len()).sum();
        assert_eq!(total, 2 * SEGMENT_POINTS + 10 + 2);
    }
}
